"""An output written by a second process while the command computes: the recording of a run
is written by a forked child that imports rerun (~0.5 s) on the other core while this
process loads the compiled engine and runs, then writes the file from the run it is sent.

Only where that is safe: on Linux, neither rerun nor numba loaded yet (their threads and
locks would not survive a fork), and no live viewer asked for. Anywhere else
(and if the child fails for any reason but bad output) the output is written here, as before.
"""

from __future__ import annotations

import os
import pickle
import sys
from collections.abc import Callable
from typing import Any

from atn_viz.errors import InputError


def can_fork() -> bool:
    """Whether a child may be forked now: on Linux (elsewhere numpy's BLAS, Accelerate on
    macOS, is not safe to use on both sides of a fork), with nothing loaded that a fork
    would break."""
    return (
        sys.platform.startswith("linux")
        and hasattr(os, "fork")
        and not any(m in sys.modules for m in ("rerun", "numba"))
    )


class Background:
    """A child process that runs ``prepare()`` at once, then ``write(obj)`` on the object
    :meth:`send` passes it (pickled through a pipe); :meth:`wait` returns when it is done
    and raises its :class:`InputError`, if any, here.

    Use :func:`start`, which returns ``None`` where a child cannot be forked.
    """

    def __init__(self, prepare: Callable[[], None], write: Callable[[Any], None]):
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        self.pid = os.fork()
        if self.pid == 0:  # the child: never returns
            os.close(self._to_child)
            os.close(self._from_child)
            _child(to_child_r, from_child_w, prepare, write)
        os.close(to_child_r)
        os.close(from_child_w)
        self._sent = False
        self._sender: Any = None

    def send(self, obj: Any) -> None:
        """Hand the child what it writes (through a thread: the child may still be
        preparing, and a pipe holds only so much)."""
        import threading

        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)

        def push() -> None:
            try:
                with os.fdopen(self._to_child, "wb") as pipe:
                    pipe.write(data)
            except OSError:  # the child went away: wait() says it did not write
                pass

        self._sender = threading.Thread(target=push, daemon=True)
        self._sender.start()
        self._sent = True

    def wait(self) -> bool:
        """Wait for the child; ``True`` when it wrote the output, ``False`` when it could not
        (then the caller writes it itself). Bad output is raised as here."""
        with os.fdopen(self._from_child, "rb") as pipe:
            data = pipe.read()
        os.waitpid(self.pid, 0)
        if self._sender is not None:
            self._sender.join()
        try:
            # (an anonymous pipe from this process's own fork: nothing else can write to it)
            status = pickle.loads(data) if data else ("failed",)  # nosec B301
        except Exception:  # a torn message: write it here
            status = ("failed",)
        if status[0] == "input":
            raise InputError(*status[1:])
        return status[0] == "ok"

    def cancel(self) -> None:
        """Let the child go without writing (the command stopped before :meth:`send`)."""
        if not self._sent:
            os.close(self._to_child)
            self._sent = True
        try:
            os.close(self._from_child)
        except OSError:
            pass
        os.waitpid(self.pid, 0)


def start(prepare: Callable[[], None], write: Callable[[Any], None]) -> Background | None:
    """A :class:`Background` writer, or ``None`` where forking is not safe here."""
    if not can_fork():
        return None
    try:
        return Background(prepare, write)
    except OSError:
        return None


def _child(
    inbox: int, outbox: int, prepare: Callable[[], None], write: Callable[[Any], None]
) -> None:
    """The child's whole life: prepare, wait for the object, write, report, exit."""
    status: tuple[Any, ...] = ("failed",)
    try:
        prepare()
        with os.fdopen(inbox, "rb") as pipe:
            data = pipe.read()
        if data:  # nothing sent: the command stopped first
            # (the parent's own anonymous pipe: nothing else can write to it)
            write(pickle.loads(data))  # nosec B301
            status = ("ok",)
        else:
            status = ("cancelled",)
    except InputError as exc:
        status = ("input", exc.message, exc.source, exc.key)
    except BaseException:  # anything else: the parent writes it itself
        status = ("failed",)
    try:
        with os.fdopen(outbox, "wb") as pipe:
            pickle.dump(status, pipe)
    finally:
        os._exit(0)
