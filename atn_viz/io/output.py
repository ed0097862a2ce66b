"""Writing output files safely: the one place every command and the editor write through.

A file is written under a temporary name beside its target and renamed into place, so a
failure never leaves a half file under the final name, and an existing file is replaced
only by a complete one. A symbolic link is followed (the link stays, its target is
replaced); a directory, a missing folder or one of the run's own input files is refused
with one line naming the path.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

from atn_viz.errors import InputError

T = TypeVar("T")


def output_target(path: Path, inputs: Iterable[Path] = (), key: str | None = None) -> Path:
    """Where writing ``path`` really writes (a link's target), checked before any work.

    Raises
    ------
    InputError
        ``path`` is a directory, its folder does not exist, or it is one of ``inputs``
        (writing there would destroy what the run reads).
    """
    path = Path(path)
    target = path.resolve() if path.is_symlink() else path
    if target.is_dir():
        raise InputError("is a directory; give a file name", str(path), key)
    if not target.parent.is_dir():
        raise InputError("folder does not exist", str(target.parent), key)
    for source in inputs:
        try:
            same = Path(source).exists() and target.exists() and target.samefile(source)
        except OSError:
            same = False
        if same:
            raise InputError(
                f"is also an input of this command ({source}); write somewhere else",
                str(path),
                key,
            )
    return target


def write_atomically(
    path: Path,
    write: Callable[[Path], T],
    *,
    inputs: Iterable[Path] = (),
    key: str | None = None,
) -> T:
    """Call ``write(tmp)`` with a temporary path beside ``path`` (same suffix, so writers
    that choose the format by it still can), then rename it to ``path``.

    Returns what ``write`` returns. Any failure removes the temporary file; an ``OSError``
    (full disk, no permission) becomes an :class:`InputError` naming ``path``.
    """
    target = output_target(path, inputs, key)
    tmp = target.with_name(f".{target.stem}.partial-{os.getpid()}{target.suffix}")
    try:
        result = write(tmp)
        os.replace(tmp, target)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", str(path), key) from None
    finally:
        tmp.unlink(missing_ok=True)
    return result


def write_text_atomically(path: Path, text: str, **kwargs: object) -> Path:
    """:func:`write_atomically` for a text file (UTF-8)."""
    write_atomically(path, lambda p: p.write_text(text, encoding="utf-8"), **kwargs)  # type: ignore[arg-type]
    return Path(path)
