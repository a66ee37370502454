"""The one way gearsym writes to a terminal: :func:`say`.

Every line gearsym shows a person — results, summaries, ``wrote X``,
progress, warnings and errors — is written by :func:`say`, which passes each
line through :func:`gearsym.errors.printable`. Text that came from a user or a
file (a model file's path, an output path, a label read back from a table) can
then neither split a line nor drive the terminal with an escape sequence. The
only control characters gearsym writes itself are the line ends and, for a
progress line redrawn in place, the carriage return and erase-line sequence of
``redraw=True``.

``tests/cli/test_printing.py`` parses the package and refuses any other
``print`` call or write to standard output or standard error.
"""

from __future__ import annotations

import sys
from typing import TextIO

from gearsym.errors import printable

ERASE_LINE = "\r\x1b[K"
"""Back to the start of the line and erase it: what ``redraw=True`` writes first."""


def say(text: object = "", *, err: bool = False, stream: TextIO | None = None, end: str = "\n",
        redraw: bool = False) -> None:
    r"""Write ``text`` and ``end``, each line of ``text`` made printable, and flush.

    Parameters
    ----------
    text : object
        What to write; ``str(text)`` is split at ``\n`` and each line is
        passed through :func:`~gearsym.errors.printable` (a ``\r``, a tab or an
        escape character is shown as ``\r``, ``\t``, ``\x1b``).
    err : bool
        Standard error instead of standard output.
    stream : text stream, optional
        Where to write instead (a progress line's own stream); overrides
        ``err``.
    end : str
        Written after the text: ``"\n"`` (the default) or ``""``. Nothing
        else, so ``end`` cannot carry unprintable text either.
    redraw : bool
        Start with :data:`ERASE_LINE`: the line replaces the one drawn before
        on a terminal (a progress line updated in place).

    Raises
    ------
    OSError
        From the stream (a closed pipe, a full disk); the caller decides
        whether that ends the command.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> say("wrote out/\x1b[2Jfig.png\nsecond line", stream=out)
    >>> print(out.getvalue(), end="")
    wrote out/\x1b[2Jfig.png
    second line
    """
    if end not in ("\n", ""):
        raise ValueError(f"end must be '\\n' or '', not {end!r}")
    target = stream if stream is not None else (sys.stderr if err else sys.stdout)
    body = "\n".join(printable(line) for line in str(text).split("\n"))
    target.write((ERASE_LINE if redraw else "") + body + end)
    target.flush()


__all__ = ["ERASE_LINE", "line_problem", "say", "shown"]


def shown(value: object, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters for a message."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def line_problem(text: object, *, limit: int) -> str | None:
    """Why ``text`` cannot be shown as one line of a terminal or a figure, or ``None`` if it can: a string of
    printable characters (no control characters, which could rewrite a terminal), at most ``limit`` long."""
    if not isinstance(text, str):
        return f"must be a string, not {shown(text)}"
    if len(text) > limit:
        return f"is {len(text)} characters long; at most {limit} are allowed"
    bad = sorted({f"U+{ord(c):04X}" for c in text if not c.isprintable()})
    if bad:
        return f"must be one line of printable characters (found {', '.join(bad[:5])})"
    return None
