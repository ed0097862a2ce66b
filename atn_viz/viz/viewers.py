"""Live rerun viewers for the commands that record: rerun's own flags, and streams that
outlive a viewer that goes away.

The flags are rerun's (``rr.script_add_args``: ``--headless``, ``--connect``, ``--url``,
``--serve``, ``--save``, ``--stdout``) plus ``--spawn``. ``rr.script_setup`` is not used to
act on them: it spawns a native viewer when no flag is given (a command on a server must
never start a GUI) and takes one destination where a run may go to several (a file and a
viewer). So each live destination gets a recording stream of its own, sharing one
recording id: a viewer that disconnects fails only its own stream, and the run and the
file go on (docs/formats.md, "Live viewers").
"""

from __future__ import annotations

import argparse
import contextlib
import os
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from atn_viz.errors import InputError

APPLICATION_ID = "atn-viz"
#: how long a closing stream may take to hand its data to a viewer
FLUSH_TIMEOUT_S = 5.0
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"


def add_viewer_args(parser: argparse.ArgumentParser) -> None:
    """rerun's standard flags (the options and destinations of ``rr.script_add_args``,
    declared here so that parsing a command does not import rerun) and ``--spawn``."""
    group = parser.add_argument_group("rerun viewers (nothing opens unless asked)")
    group.add_argument("--headless", action="store_true", help="accepted; nothing opens anyway")
    group.add_argument("--connect", action="store_true", help="connect to a running viewer")
    group.add_argument(
        "--serve", action="store_true", help="serve rerun's web viewer on 127.0.0.1 and print it"
    )
    group.add_argument("--url", type=str, default=None, help="connect to this rerun URL")
    group.add_argument("--save", type=str, default=None, help="save the recording to F.rrd")
    group.add_argument(
        "--stdout", action="store_true", help="the recording to standard output (`| rerun -`)"
    )
    group.add_argument("--spawn", action="store_true", help="open rerun's native viewer")


@dataclass
class Destinations:
    """Where a command's recording goes besides its ``.rrd`` file."""

    file: Path | None = None
    connect: str | None = None
    serve: bool = False
    stdout: bool = False
    spawn: bool = False

    @property
    def live(self) -> bool:
        return bool(self.connect or self.serve or self.stdout or self.spawn)


def destinations(
    args: argparse.Namespace, rrd: Path | None = None, rrd_key: str = "--rrd"
) -> Destinations:
    """The destinations the flags ask for; ``--save F`` is the same as the command's own
    file option ``rrd_key`` (``--rrd F``, or ``compare``'s ``--out F``)."""
    save = getattr(args, "save", None)
    if save is not None and rrd is not None and Path(save) != Path(rrd):
        raise InputError(
            f"--save {save} and {rrd_key} {rrd} name different files; give one", key="--save"
        )
    file = Path(save) if save is not None else rrd
    connect = None
    if getattr(args, "connect", False) or getattr(args, "url", None):
        connect = args.url or DEFAULT_URL
        if not connect.startswith(("rerun://", "rerun+http://", "rerun+https://")):
            raise InputError(
                f"expected a rerun URL (rerun+http://HOST:PORT/proxy), got {connect!r}",
                key="--url",
            )
    stdout = bool(getattr(args, "stdout", False))
    if stdout and getattr(args, "json", False):
        raise InputError(
            "--stdout carries the recording; it cannot carry --json too", key="--stdout"
        )
    if stdout and sys.stdout.isatty():
        raise InputError("--stdout writes binary data: pipe it into `rerun -`", key="--stdout")
    return Destinations(file, connect, bool(getattr(args, "serve", False)), stdout, args.spawn)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class LiveViewers:
    """One recording stream per live destination; a failing one is dropped with a note.

    The blueprint goes with the data (``send_blueprint``), once the caller knows it.
    ``log(fn)`` calls ``fn(stream)`` on every live stream; :meth:`close` hands the data over
    (bounded by :data:`FLUSH_TIMEOUT_S`) and, for ``--serve``, keeps serving until Ctrl-C.
    """

    where: Destinations
    name: str
    recording_id: str = field(default_factory=lambda: str(uuid.uuid4()))
    note: Callable[[str], None] = field(default=lambda m: print(m, file=sys.stderr))
    streams: list[tuple[str, Any]] = field(default_factory=list)
    server: subprocess.Popen[bytes] | None = None
    web_url: str | None = None
    ports: tuple[int, ...] = ()

    def open(self) -> LiveViewers:
        import rerun as rr

        w = self.where
        targets: list[tuple[str, Callable[[Any], None]]] = []
        if w.connect:
            targets.append((w.connect, lambda r: r.connect_grpc(w.connect)))
        if w.serve:
            url = self._start_server()
            targets.append((url, lambda r: r.connect_grpc(url)))
        if w.spawn:
            targets.append(("the native viewer", lambda r: r.spawn()))
        if w.stdout:
            targets.append(("stdout", self._attach_stdout))
        for label, attach in targets:
            rec = rr.RecordingStream(APPLICATION_ID, recording_id=self.recording_id)
            try:
                attach(rec)
                rec.send_recording_name(self.name)
            except Exception as exc:  # no viewer there: the run goes on without it
                self.note(f"atn-viz: note: cannot reach {label} ({_reason(exc)}); going on")
                continue
            self.streams.append((label, rec))
        return self

    def _attach_stdout(self, rec: Any) -> None:
        """The stream goes to a temporary file that a thread copies to stdout as it grows:
        a reader that closes the pipe then stops only the copying (rerun's own stdout sink
        blocks when its reader goes away)."""
        import tempfile

        fd, name = tempfile.mkstemp(prefix="atn-viz-stream-", suffix=".rrd")
        os.close(fd)
        rec.save(name)
        self.pump = _Pump(Path(name), self.note)
        self.pump.start()

    pump: _Pump | None = None

    def _start_server(self) -> str:
        """rerun's gRPC server and web viewer on 127.0.0.1 only (the SDK's own binds 0.0.0.0)."""
        import shutil

        exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
        grpc_port, web_port = free_port(), free_port()
        cmd = [exe, "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc_port)]
        cmd += ["--web-viewer-port", str(web_port), "--hide-welcome-screen"]
        try:
            # its own session: ``rerun`` may be a launcher whose child is the server, and
            # stopping the group stops both
            self.server = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        except OSError as exc:
            raise InputError(
                f"cannot start rerun's server ({exc.strerror})", key="--serve"
            ) from None
        _wait_for_port(grpc_port, 20.0)
        self.ports = (grpc_port, web_port)
        url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        self.web_url = f"http://127.0.0.1:{web_port}/?url={url}"
        self.note(f"atn-viz: serving the recording at {self.web_url}")
        return url

    @property
    def active(self) -> bool:
        return bool(self.streams)

    def log(self, fn: Callable[[Any], None]) -> None:
        for label, rec in list(self.streams):
            try:
                fn(rec)
            except Exception as exc:  # the viewer went away: drop its stream, keep running
                self._drop(label, rec, exc)

    def _drop(self, label: str, rec: Any, exc: BaseException) -> None:
        self.note(f"atn-viz: note: {label} went away ({_reason(exc)}); the run goes on")
        self.streams = [(lab, r) for lab, r in self.streams if r is not rec]
        with contextlib.suppress(Exception):
            rec.disconnect()

    def close(self, wait_for_ctrl_c: bool = True) -> None:
        for label, rec in list(self.streams):
            try:
                rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
            except Exception as exc:
                self._drop(label, rec, exc)
                continue
            with contextlib.suppress(Exception):
                rec.disconnect()
        self.streams = []
        if self.pump is not None:
            self.pump.finish()
        if self.server is not None:
            try:
                if wait_for_ctrl_c and sys.stdin is not None and sys.stderr.isatty():
                    self.note("atn-viz: the viewer keeps the run; Ctrl-C stops serving")
                    while self.server.poll() is None:
                        time.sleep(0.5)
            except KeyboardInterrupt:
                pass
            finally:
                _stop_group(self.server)
                for port in self.ports:  # the server itself may outlive its launcher briefly
                    _wait_closed(port, 5.0)


class _Pump(threading.Thread):
    """Copies a growing file to standard output until told to finish (or the pipe closes)."""

    def __init__(self, path: Path, note: Callable[[str], None]):
        super().__init__(daemon=True, name="atn-viz-stdout")
        self.path, self.note = path, note
        self.done = threading.Event()
        self.broken = False

    def run(self) -> None:
        out = (
            sys.__stdout__ or sys.stdout
        ).buffer  # the process's, even while print goes to stderr
        with self.path.open("rb") as f:
            while True:
                finishing = self.done.is_set()
                data = f.read(1 << 20)
                if data and not self.broken:
                    try:
                        out.write(data)
                        out.flush()
                    except (BrokenPipeError, OSError):
                        self.broken = True
                        self.note("atn-viz: note: the reader of stdout went away; the run goes on")
                        os.dup2(os.open(os.devnull, os.O_WRONLY), out.fileno())
                if not data:
                    if finishing:
                        return
                    time.sleep(0.05)

    def finish(self) -> None:
        self.done.set()
        self.join(timeout=60)
        self.path.unlink(missing_ok=True)


def _stop_group(proc: subprocess.Popen[bytes]) -> None:
    """End a server and everything it started (its own process group)."""
    import signal

    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=5)
            return
        except subprocess.TimeoutExpired:
            continue


def _wait_closed(port: int, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) != 0:
                return
        time.sleep(0.05)


def _wait_for_port(port: int, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise InputError(f"rerun's server did not listen on 127.0.0.1:{port}", key="--serve")


def _reason(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return text[:120]
