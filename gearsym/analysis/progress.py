"""Progress of long analyses: a tqdm bar on standard error, drawn only on a terminal.

Points done, the rate and the ETA, through tqdm. Nothing is drawn unless
asked for, nor when standard error is a file or a pipe.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from typing import Iterator


class _Silent:
    """The bar when nothing is drawn: the same calls, doing nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def set_description_str(self, text: str) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass


def drawn(enabled: bool, stream=None) -> bool:
    """Whether a bar is drawn: asked for, and standard error (or ``stream``) is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return bool(enabled) and stream.isatty()
    except (AttributeError, ValueError):
        return False


@contextmanager
def progress_bar(total: int, *, enabled: bool, desc: str = "", unit: str = "point") -> Iterator:
    """A tqdm bar of ``total`` items on standard error if :func:`drawn`, else a silent stand-in."""
    if not drawn(enabled):
        yield _Silent()
        return
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True, leave=False)
    try:
        yield bar
    finally:
        bar.close()
