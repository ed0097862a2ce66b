"""Strict reading of TOML tables: every key is typed, checked and accounted for.

A :class:`Fields` wraps one table; each ``take_*`` call consumes a key and
:meth:`Fields.done` rejects whatever is left, so a typo fails loudly.
"""

from __future__ import annotations

import math
import re
import stat
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from atn_viz import limits
from atn_viz.errors import InputError

_MISSING: Any = object()


def read_input_text(path: Path, what: str = "TOML file") -> str:
    """The text of an input file, read safely: a regular file, at most
    :data:`~atn_viz.limits.MAX_FILE_BYTES`, UTF-8 (a byte-order mark is dropped)."""
    source = str(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise InputError("file not found", source) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source) from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"is a directory, expected a {what}", source)
    if not stat.S_ISREG(st.st_mode):  # a FIFO, a device (/dev/zero), a socket
        raise InputError(f"not a regular file, expected a {what}", source)
    if st.st_size > limits.MAX_FILE_BYTES:
        raise InputError(
            f"{st.st_size / 2**20:.1f} MiB is larger than a {what} may be "
            f"({limits.MAX_FILE_BYTES // 2**20} MiB)",
            source,
        )
    try:
        with path.open("rb") as f:
            raw = f.read(limits.MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source) from None
    if len(raw) > limits.MAX_FILE_BYTES:  # grew while we looked
        raise InputError(f"larger than a {what} may be", source)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"not UTF-8 text, expected a {what}", source) from None


def file_problem(path: Path) -> str | None:
    """Why ``path`` is no input file (``None``: a regular file is there): ``"not found"``
    (missing, a folder, a path through a file) or the system's reason (a name too long)."""
    try:
        return None if stat.S_ISREG(path.stat().st_mode) else "not found"
    except (FileNotFoundError, NotADirectoryError):
        return "not found"
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, turning every failure into an :class:`InputError`."""
    return parse_toml(read_input_text(path), str(path))


#: a dotted key of more parts than this is refused before parsing (tomllib takes time and
#: memory growing with the square of the parts: 20,000 take 8 s and 1.6 GB); keys here have 3
MAX_KEY_PARTS = 64
_PART = r"""(?>[A-Za-z0-9_-]+|"[^"\n]*"|'[^'\n]*')"""
#: a run of dotted parts, begun at a word's start only and never backtracked: linear time
_DOTTED = re.compile(rf"(?<![A-Za-z0-9_-])(?>{_PART}[ \t]*\.[ \t]*)+{_PART}")


def _too_deep(text: str) -> bool:
    """A dotted key (or anything shaped like one) of more than :data:`MAX_KEY_PARTS` parts;
    one pass over the text, each run read once."""
    return any(m.group().count(".") >= MAX_KEY_PARTS for m in _DOTTED.finditer(text))


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """Parse TOML text from ``source``, turning every failure into an :class:`InputError`."""
    if _too_deep(text):
        raise InputError(
            f"not valid TOML here (a dotted key of more than {MAX_KEY_PARTS} parts)", source
        )
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML ({exc})", source) from None
    except RecursionError:
        raise InputError("not valid TOML (arrays or tables nested too deeply)", source) from None
    except ValueError:  # Python refuses integers of more than 4300 digits
        raise InputError("not valid TOML (an integer with thousands of digits)", source) from None


class Fields:
    """One TOML table being read strictly.

    Parameters
    ----------
    data : dict
        The parsed table.
    source : str
        The file it came from, for error messages.
    prefix : str
        Key path of this table inside the file (``""`` at the top).
    """

    def __init__(self, data: Any, source: str, prefix: str = ""):
        if not isinstance(data, dict):
            raise InputError(f"expected a table, got {_kind(data)}", source, prefix or None)
        self.data = data
        self.source = source
        self.prefix = prefix
        self._used: set[str] = set()

    # -- plumbing -----------------------------------------------------------------
    def path(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str | None, message: str) -> InputError:
        return InputError(message, self.source, self.path(key) if key else (self.prefix or None))

    def has(self, key: str) -> bool:
        return key in self.data

    def _raw(self, key: str, default: Any) -> Any:
        self._used.add(key)
        if key not in self.data:
            if default is _MISSING:
                raise self.error(key, "missing (required)")
            return default
        return self.data[key]

    def done(self) -> None:
        """Reject keys that no ``take_*`` call consumed."""
        extra = [k for k in self.data if k not in self._used]
        if extra:
            raise self.error(extra[0], "unknown key" + _suggest(extra[0], self._used))

    # -- typed getters --------------------------------------------------------------
    def take_float(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
    ) -> float:
        value = self._raw(key, default)
        if value is None and default is None:
            return None  # type: ignore[return-value]
        return self._check_number(key, value, positive, nonnegative, minimum, maximum)

    def _check_number(
        self,
        key: str,
        value: Any,
        positive: bool = False,
        nonnegative: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"expected a number, got {_kind(value)}")
        try:
            x = float(value)
        except OverflowError:  # an integer beyond any float
            x = math.inf
        if not math.isfinite(x):
            raise self.error(key, f"expected a finite number, got {_kind(value)}")
        if abs(x) > limits.MAX_MAGNITUDE:
            raise self.error(key, f"{_fmt(x)} is beyond any value here (±{limits.MAX_MAGNITUDE:g})")
        if positive and x <= 0:
            raise self.error(key, f"must be > 0, got {_fmt(x)}")
        if nonnegative and x < 0:
            raise self.error(key, f"must be ≥ 0, got {_fmt(x)}")
        if minimum is not None and x < minimum:
            raise self.error(key, f"must be ≥ {_fmt(minimum)}, got {_fmt(x)}")
        if maximum is not None and x > maximum:
            raise self.error(key, f"must be ≤ {_fmt(maximum)}, got {_fmt(x)}")
        return x

    def take_bool(self, key: str, default: Any = _MISSING) -> bool:
        value = self._raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {_kind(value)}")
        return value

    def take_str(self, key: str, default: Any = _MISSING, choices: Sequence[str] = ()) -> str:
        value = self._raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {_kind(value)}")
        if choices and value not in choices:
            options = ", ".join(f'"{c}"' for c in choices)
            raise self.error(key, f"expected one of {options}, got {_short(value)}")
        return value

    def take_vector(
        self, key: str, length: int, default: Any = _MISSING, *, bound: float | None = None
    ) -> tuple[float, ...]:
        """A list of ``length`` numbers, each within ``±bound`` if given."""
        if key not in self.data and default is not _MISSING:
            self._used.add(key)
            return tuple(default)
        value = self._raw(key, default)
        if not isinstance(value, list) or len(value) != length:
            raise self.error(key, f"expected a list of {length} numbers, got {_kind(value)}")
        lo = None if bound is None else -bound
        return tuple(
            self._check_number(f"{key}[{i}]", v, minimum=lo, maximum=bound)
            for i, v in enumerate(value)
        )

    def take_table(self, key: str, required: bool = False) -> Fields | None:
        value = self._raw(key, _MISSING if required else None)
        if value is None:
            return None
        if not isinstance(value, dict):
            raise self.error(key, f"expected a table [{self.path(key)}], got {_kind(value)}")
        return Fields(value, self.source, self.path(key))

    def take_tables(self, key: str) -> list[Fields]:
        value = self._raw(key, [])
        if not isinstance(value, list):
            raise self.error(key, f"expected an array of tables [[{key}]], got {_kind(value)}")
        if len(value) > limits.MAX_ROWS:
            raise self.error(key, f"{len(value)} rows is more than {limits.MAX_ROWS} allowed")
        return [Fields(v, self.source, f"{self.path(key)}[{i}]") for i, v in enumerate(value)]


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, int) and abs(value) > 10**15:
        return f"an integer of {len(str(abs(value)))} digits"
    if isinstance(value, int | float):
        return f"number {value}"
    if isinstance(value, str):
        return f"string {_short(value)}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _short(text: str, width: int = 40) -> str:
    """A string as shown in a message: quoted, cut to ``width`` characters (control
    characters are escaped when the message is printed, :meth:`InputError.one_line`)."""
    return '"' + (text if len(text) <= width else text[: width - 1] + "…") + '"'


def _fmt(x: float) -> str:
    return f"{x:g}"


def _suggest(key: str, known: set[str]) -> str:
    import difflib

    close = difflib.get_close_matches(key, sorted(known), n=1)
    return f' (did you mean "{close[0]}"?)' if close else ""
