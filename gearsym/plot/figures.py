"""What every figure shares: atomic saving as PNG, SVG or PDF (the style is gearsym/plot/style.py's)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gearsym.errors import OutputError  # noqa: E402
from gearsym.io.atomic import write_bytes  # noqa: E402

FORMATS = ("png", "svg", "pdf")


def figure_format(path: str | Path) -> str:
    """The format of ``path`` by its suffix; :class:`OutputError` for anything but .png, .svg, .pdf."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise OutputError(f"'{path}': a figure must end in .png, .svg or .pdf")
    return fmt


def text(value: str) -> str:
    """A model title or name as plain text in a figure (never mathtext)."""
    return str(value).replace("$", r"\$")


def save(fig, path: str | Path, look=None) -> Path:
    """Render ``fig`` in memory and write it to ``path`` atomically; the figure is closed.

    The canvas is the tight bounding box of everything drawn (``bbox_inches="tight"``), so no title, label or
    legend outside the axes is clipped. With a size given (``look``, a :class:`gearsym.plot.style.Look` with a
    ``size``) the canvas is the figure itself, that size exactly, unless something drawn reaches beyond it: then
    it grows to hold it rather than clip it.
    """
    path = Path(path)
    fmt = figure_format(path)
    buffer = io.BytesIO()
    bbox = "tight" if look is None or look.size is None or not _fits(fig) else None
    try:
        fig.savefig(buffer, format=fmt, bbox_inches=bbox, pad_inches=0.05)
    finally:
        plt.close(fig)
    return write_bytes(path, buffer.getvalue())


def _fits(fig) -> bool:
    """Everything drawn on ``fig`` lies within its canvas."""
    fig.canvas.draw()
    drawn = fig.get_tightbbox(fig.canvas.get_renderer())
    width, height = fig.get_size_inches()
    return drawn.x0 >= -1e-6 and drawn.y0 >= -1e-6 and drawn.x1 <= width + 1e-6 and drawn.y1 <= height + 1e-6


def phase_axes(state_names, coordinate: int) -> tuple[int, int]:
    """The state plotted against ``coordinate`` in a phase portrait: the next state (its rate in the
    ``[q, q']`` order of gear models), or the one before for the last state."""
    other = coordinate + 1 if coordinate + 1 < len(state_names) else coordinate - 1
    return coordinate, max(other, 0)
