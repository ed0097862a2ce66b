"""Writing output files safely: the one place every command and the editor write through.

A file is written under a temporary name beside its target and renamed into place, so a
failure never leaves a half file under the final name, and an existing file is replaced
only by a complete one. A symbolic link is followed (the link stays, its target is
replaced); a device (``/dev/null``) or a named pipe with a reader is written through, never
replaced; a directory, a missing folder, a folder that cannot hold files, a pipe nobody
reads, or one of the run's own input files is refused with one line naming the path.
"""

from __future__ import annotations

import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

from atn_viz.errors import InputError

T = TypeVar("T")

#: named pipes checked for a reader, held open until written: closing the probe would end
#: the reader's input before the output comes
_PIPES: dict[Path, int] = {}


def output_target(path: Path, inputs: Iterable[Path] = (), key: str | None = None) -> Path:
    """Where writing ``path`` really writes (a link's target), checked before any work.

    Raises
    ------
    InputError
        ``path`` is a directory, a block device, a socket or a named pipe nobody reads; its
        folder does not exist or cannot hold files (``/proc``, read-only, a name too long
        for the file system); or it is one of ``inputs`` (writing there would destroy what
        the run reads).
    """
    path = Path(path)
    try:
        target = path.resolve() if path.is_symlink() else path
        mode = _mode(target)
        if mode is not None and stat.S_ISDIR(mode):
            raise InputError("is a directory; give a file name", str(path), key)
        if not target.parent.is_dir():
            raise InputError("folder does not exist", str(target.parent), key)
        if mode is not None and not stat.S_ISREG(mode):
            _check_special(target, mode, str(path), key)
        for source in inputs:
            if _same_file(target, Path(source)):
                raise InputError(
                    f"is also an input of this command ({source}); write somewhere else",
                    str(path),
                    key,
                )
        if mode is None or stat.S_ISREG(mode):
            _probe_folder(target)
    except OSError as exc:  # a name too long, a folder that holds no files, no permission
        raise InputError(f"cannot write: {exc.strerror or exc}", str(path), key) from None
    return target


def output_folder(folder: Path, key: str | None = None) -> Path:
    """A folder outputs go into, made if missing and checked that it can hold files.

    Raises
    ------
    InputError
        It cannot be made (a file is in the way, a name too long) or holds no files
        (``/proc``, read-only).
    """
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _probe_folder(folder / "probe")
    except FileExistsError:
        raise InputError("is a file; give a folder", str(folder), key) from None
    except OSError as exc:
        raise InputError(f"cannot write here: {exc.strerror or exc}", str(folder), key) from None
    return folder


def _mode(path: Path) -> int | None:
    """``st_mode`` of what ``path`` names, ``None`` if nothing is there yet."""
    try:
        return os.stat(path).st_mode
    except FileNotFoundError:
        return None


def _check_special(target: Path, mode: int, source: str, key: str | None) -> None:
    """A character device is written through; a named pipe only when someone reads it."""
    if stat.S_ISCHR(mode):
        return
    if stat.S_ISFIFO(mode):
        if target in _PIPES:
            return
        try:  # a writer's open blocks until a reader comes: ask without waiting
            _PIPES[target] = os.open(target, os.O_WRONLY | os.O_NONBLOCK)
        except OSError as exc:
            if exc.errno == errno.ENXIO:
                raise InputError("is a named pipe that nothing reads", source, key) from None
            raise
        return
    raise InputError("not a regular file (a block device or socket); give a file name", source, key)


def _same_file(target: Path, source: Path) -> bool:
    try:
        return source.exists() and target.exists() and target.samefile(source)
    except OSError:
        return False


def _temporary(target: Path) -> Path:
    """The temporary name beside ``target`` (its suffix kept, so writers that choose the
    format by it still can; the stem cut so the name stays within the file system's)."""
    return target.with_name(f".{target.stem[:100]}.partial-{os.getpid()}{target.suffix}")


def _probe_folder(target: Path) -> None:
    """Create and remove the temporary file: the folder can hold it, under that name."""
    tmp = _temporary(target)
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    tmp.unlink()


def write_atomically(
    path: Path,
    write: Callable[[Path], T],
    *,
    inputs: Iterable[Path] = (),
    key: str | None = None,
) -> T:
    """Call ``write(tmp)`` with a temporary path beside ``path`` (same suffix, so writers
    that choose the format by it still can), then rename it to ``path``; a device or a
    named pipe gets the complete file's bytes written through it instead.

    Returns what ``write`` returns. Any failure removes the temporary file; an ``OSError``
    (full disk, no permission) becomes an :class:`InputError` naming ``path``.
    """
    target = output_target(path, inputs, key)
    try:
        mode = _mode(target)
        if mode is not None and not stat.S_ISREG(mode):
            return _write_through(target, write)
        tmp = _temporary(target)
        try:
            result = write(tmp)
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", str(path), key) from None
    return result


def _write_through(target: Path, write: Callable[[Path], T]) -> T:
    """Write into a temporary folder, then copy the bytes into the device or pipe."""
    with tempfile.TemporaryDirectory(prefix="atn-viz-") as folder:
        tmp = Path(folder) / f"out{target.suffix[:20]}"
        result = write(tmp)
        fd = _PIPES.pop(target, None)
        if fd is not None:  # the pipe's reader waits on this end: write blocking from now
            os.set_blocking(fd, True)
        with tmp.open("rb") as src, open(target if fd is None else fd, "wb") as dst:
            shutil.copyfileobj(src, dst)
    return result


def write_text_atomically(path: Path, text: str, **kwargs: object) -> Path:
    """:func:`write_atomically` for a text file (UTF-8)."""
    write_atomically(path, lambda p: p.write_text(text, encoding="utf-8"), **kwargs)  # type: ignore[arg-type]
    return Path(path)
