"""What every figure shares: the papers' plain style, and atomic saving as PNG, SVG or PDF."""

from __future__ import annotations

import io
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gearsym.errors import OutputError  # noqa: E402
from gearsym.io.atomic import write_bytes  # noqa: E402

FORMATS = ("png", "svg", "pdf")

# The papers' figures: serif text, black on white, ticks inside, no grid clutter.
PAPER_STYLE = {
    "font.family": "serif", "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 8,
    "xtick.direction": "in", "ytick.direction": "in", "xtick.top": True, "ytick.right": True,
    "axes.linewidth": 0.8, "lines.linewidth": 1.0, "savefig.dpi": 150, "mathtext.fontset": "dejavuserif",
}


def figure_format(path: str | Path) -> str:
    """The format of ``path`` by its suffix; :class:`OutputError` for anything but .png, .svg, .pdf."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise OutputError(f"'{path}': a figure must end in .png, .svg or .pdf")
    return fmt


@contextmanager
def paper_style() -> Iterator[None]:
    with plt.rc_context(PAPER_STYLE):
        yield


def text(value: str) -> str:
    """A model title or name as plain text in a figure (never mathtext)."""
    return str(value).replace("$", r"\$")


def save(fig, path: str | Path) -> Path:
    """Render ``fig`` in memory and write it to ``path`` atomically; the figure is closed."""
    path = Path(path)
    fmt = figure_format(path)
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format=fmt)
    finally:
        plt.close(fig)
    return write_bytes(path, buffer.getvalue())


def phase_axes(state_names, coordinate: int) -> tuple[int, int]:
    """The state plotted against ``coordinate`` in a phase portrait: the next state (its rate in the
    ``[q, q']`` order of gear models), or the one before for the last state."""
    other = coordinate + 1 if coordinate + 1 < len(state_names) else coordinate - 1
    return coordinate, max(other, 0)
