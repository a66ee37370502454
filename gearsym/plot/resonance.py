"""Resonance curves in the papers' style: black stable, red unstable, one line per branch, every fold,
period-doubling, Neimark-Sacker and branch point marked."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gearsym.plot.figures import figure_format, save  # noqa: E402
from gearsym.plot.style import styled, symbol, title_lines  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from gearsym.analysis.continuation import Branch

STYLES = {1: "-", 2: "--", 4: ":", 8: "-."}
MARKERS = {"period-doubling": ("period doubling", dict(marker="o", mfc="white", mec="blue", ms=6)),
           "fold": ("fold", dict(marker="s", mfc="white", mec="green", ms=5)),
           "neimark-sacker": ("Neimark-Sacker", dict(marker="D", mfc="white", mec="purple", ms=5)),
           "branch point": ("branch point", dict(marker="^", mfc="white", mec="darkorange", ms=6))}
"""The marker of each labelled point: its legend name and its style."""
GRAZING_MARKER = dict(marker="v", mfc="white", mec="teal", ms=6)
"""The marker of a grazing point (label ``grazing <surface>``)."""


def stability_runs(points) -> list[tuple[str, list]]:
    """The points cut into runs drawn as one polyline each: black where both ends of a segment are stable, red
    otherwise. Consecutive runs share their end point, so the curve is unbroken and a dashed style shows.

    Examples
    --------
    >>> from types import SimpleNamespace as P
    >>> pts = [P(stable=s) for s in (True, True, False, False, True)]
    >>> [(c, len(r)) for c, r in stability_runs(pts)]
    [('black', 2), ('red', 4)]
    """
    runs: list[tuple[str, list]] = []
    for a, b in zip(points, points[1:]):
        colour = "black" if (a.stable and b.stable) else "red"
        if runs and runs[-1][0] == colour:
            runs[-1][1].append(b)
        else:
            runs.append((colour, [a, b]))
    return runs


def plot_resonance(branches: list[Branch], path: str | Path, *, param: str = "omega", title: str = "",
                   ylabel: str = "amplitude A", xlabel: str | None = None, size: tuple[float, float] | None = None,
                   style: str = "paper") -> Path:
    """Draw ``branches`` and save to ``path`` (PNG, SVG or PDF by suffix), atomically.

    ``xlabel``: the horizontal axis label (default the symbol of ``param``).

    The figure is rendered in memory and written with
    :func:`gearsym.io.atomic.write_bytes`, so a previous figure survives a
    failed write. ``title``, ``size`` (inches) and ``style`` (``"paper"``, ``"screen"``): the figure options of
    :mod:`gearsym.plot.style`.
    """
    path = Path(path)
    figure_format(path)   # before drawing: a bad suffix costs nothing
    with styled(title=title, size=size, style=style) as look:
        return _draw(branches, path, param=param, title=title, ylabel=ylabel, xlabel=xlabel, look=look)


def _draw(branches, path: Path, *, param: str, title: str, ylabel: str, xlabel: str | None, look) -> Path:
    fig, ax = plt.subplots(figsize=look.figsize((7, 4.5)))
    for br in branches:
        pts = br.points
        style = STYLES.get(br.multiple, "-")
        for colour, run in stability_runs(pts):
            ax.plot([p.value for p in run], [p.amplitude for p in run], style, color=colour, lw=1.2)
        for p in pts:
            if p.label in MARKERS:
                ax.plot(p.value, p.amplitude, ls="", zorder=5, **MARKERS[p.label][1])
            elif p.label.startswith("grazing "):
                ax.plot(p.value, p.amplitude, ls="", zorder=5, **GRAZING_MARKER)
    stabilities = {colour for br in branches for colour, _ in stability_runs(br.points)}
    handles = [plt.Line2D([], [], color=c, label=name) for c, name in (("black", "stable"), ("red", "unstable"))
               if c in stabilities]
    for m in sorted({br.multiple for br in branches}):
        handles.append(plt.Line2D([], [], color="gray", ls=STYLES.get(m, "-"), label="main (1T)" if m == 1 else f"1/{m} subharmonic ({m}T)"))
    shown = {p.label for br in branches for p in br.points}
    handles += [plt.Line2D([], [], ls="", label=name, **style) for label, (name, style) in MARKERS.items()
                if label in shown]
    if any(label.startswith("grazing ") for label in shown):
        handles.append(plt.Line2D([], [], ls="", label="grazing", **GRAZING_MARKER))
    ax.legend(handles=handles, loc="best")
    ax.set_xlabel(symbol(param) if xlabel is None else xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title_lines(title))  # a model title is text, never mathtext
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, path, look)
