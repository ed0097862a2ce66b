"""The one error type for bad input: a file, a key path and what was expected.

The command line catches it at the top and prints it as one line, exit status 2.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: malformed file, unknown key, impossible geometry.

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    source : str, optional
        The file (or other origin) the input came from.
    key : str, optional
        The key path inside the file, e.g. ``segments[2].radius_m`` or ``pi[3]``.
    """

    def __init__(self, message: str, source: str | None = None, key: str | None = None):
        self.message = message
        self.source = source
        self.key = key
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """``source: key: message`` on one line, whatever characters the parts hold."""
        parts = [p for p in (self.source, self.key) if p]
        head = ": ".join(parts)
        return printable(f"{head}: {self.message}" if head else self.message)

    def located(self, source: str | None = None, key_prefix: str | None = None) -> InputError:
        """A copy with the source filled in (if missing) and the key prefixed."""
        key = self.key
        if key_prefix and not (key and (key == key_prefix or key.startswith(key_prefix + "."))):
            key = f"{key_prefix}.{key}" if key else key_prefix
        return InputError(self.message, self.source or source, key)


def printable(text: str) -> str:
    """``text`` with control characters and line breaks escaped (``\\n``, ``\\x1b``), so a
    message stays one line and cannot drive the terminal; other characters stay as they are."""
    if text.isprintable():
        return text
    return "".join(
        c if c.isprintable() or c == " " else c.encode("unicode_escape").decode("ascii")
        for c in text
    )
