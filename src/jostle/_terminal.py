"""Text bound for a terminal: control characters escaped, so a name cannot drive the terminal.

A task file names its states, actions and readings freely; a name holding ``ESC ] 0 ;`` would
set the terminal's title, ``ESC [ 2 J`` clear it, and a right-to-left override reorder what
follows.  Everything the CLI prints as text passes through :func:`escape` (by an
:class:`EscapingWriter` around stdout and stderr), which writes such characters in their Python
escape form (``\\x1b``, ``\\u202e``) and leaves newlines and tabs alone.
"""

from __future__ import annotations

import re
from typing import Any, TextIO

__all__ = ["EscapingWriter", "escape", "escape_name"]

# C0 controls but tab and newline, DEL, C1 controls, and the Unicode bidirectional controls
_UNSAFE = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def _sub(m: re.Match[str]) -> str:
    c = ord(m.group())
    return f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}"


def escape(text: str) -> str:
    """``text`` with every terminal control character in its escape form (``\\x1b``).

    Newlines and tabs are kept (they lay out tables); carriage returns are escaped (one could
    overwrite a line already printed).

    Examples
    --------
    >>> escape("s\\x1b]0;owned\\x07")
    's\\\\x1b]0;owned\\\\x07'
    >>> escape("a\\tb\\n")
    'a\\tb\\n'
    """
    return _UNSAFE.sub(_sub, text)


def escape_name(name: object) -> str:
    """A name (state, action, reading) as safe one-line text: controls, newlines and tabs escaped."""
    text = str(name)
    return escape(text).replace("\n", "\\n").replace("\t", "\\t")


class EscapingWriter:
    """A text stream that escapes control characters before writing to ``stream``.

    Everything else (``flush``, ``isatty``, ``fileno``, ``encoding``) is the wrapped stream's.
    """

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        """Write ``text`` escaped; returns the length of ``text`` (as a stream's write does)."""
        self._stream.write(escape(text))
        return len(text)

    def writelines(self, lines: Any) -> None:
        """Write each line escaped."""
        for line in lines:
            self.write(line)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)
