"""Basin maps: the attractor reached from each start, a legend naming each attractor and its period."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from gearsym.plot.figures import save, text  # noqa: E402
from gearsym.plot.style import styled, symbol  # noqa: E402

FIXED = {"chaotic": (0.25, 0.25, 0.25, 1.0), "divergent": (0.85, 0.85, 0.85, 1.0)}
MARKERS = "ov^sDP*X"


def plot_basins(basin_map, path: str | Path, *, title: str = "", size: tuple[float, float] | None = None,
                style: str = "paper") -> Path:
    """Draw ``basin_map`` (a :class:`~gearsym.analysis.basins.BasinMap`) and save it to ``path``.

    Each attractor has a colour; the stroboscopic points of each periodic
    attractor's shot orbit are marked, the shooting state itself filled.
    ``title``, ``size`` (inches) and ``style`` (``"paper"``, ``"screen"``): the figure options of
    :mod:`gearsym.plot.style`.
    """
    with styled(title=title, size=size, style=style) as look:
        xs, ys = basin_map.xs, basin_map.ys
        i, j = (basin_map.state_names.index(n) for n in basin_map.names)
        palette = plt.get_cmap("Pastel1")
        colours = [(1.0, 1.0, 1.0, 1.0)] + [FIXED.get(a.label) or palette(k % 9)
                                            for k, a in enumerate(basin_map.attractors)]
        codes = basin_map.index + 1   # -1 (not computed) -> 0, white
        fig, ax = plt.subplots(figsize=look.figsize((6.4, 4.6)))
        ax.imshow(codes, origin="lower", aspect="auto", extent=_extent(xs, ys), interpolation="nearest",
                  cmap=ListedColormap(colours), norm=BoundaryNorm(np.arange(len(colours) + 1) - 0.5, len(colours)))
        handles = []
        for k, a in enumerate(basin_map.attractors):
            period = f", period {a.period}T" if a.period else ""
            handles.append(Patch(facecolor=colours[k + 1], edgecolor="0.5", linewidth=0.5,
                                 label=f"{a.name}{period}: {a.cells} cells"))
            if a.cycle is not None:
                marker = MARKERS[k % len(MARKERS)]
                ax.plot(a.cycle[:, i], a.cycle[:, j], marker=marker, linestyle="none", color="black",
                        markerfacecolor="none", markersize=6)
                if a.shooting_state is not None:
                    ax.plot([a.shooting_state[i]], [a.shooting_state[j]], marker=marker, linestyle="none",
                            color="black", markersize=6, label=None)
        if np.any(basin_map.index < 0):
            handles.append(Patch(facecolor="white", edgecolor="0.5", linewidth=0.5, label="not computed"))
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0, frameon=False,
                  title="attractors (markers: shot orbit,\nfilled: shooting state)", title_fontsize=7)
        ax.set_xlabel(symbol(basin_map.names[0]))
        ax.set_ylabel(symbol(basin_map.names[1]))
        ax.set_xlim(*_extent(xs, ys)[:2])
        ax.set_ylim(*_extent(xs, ys)[2:])
        if title:
            ax.set_title(text(title))
        fig.tight_layout()
        return save(fig, path, look)


def _extent(xs, ys) -> tuple[float, float, float, float]:
    def edges(v):
        if len(v) == 1:
            return v[0] - 0.5, v[0] + 0.5
        half = (v[-1] - v[0]) / (len(v) - 1) / 2
        return float(v[0] - half), float(v[-1] + half)

    return (*edges(list(xs)), *edges(list(ys)))


__all__ = ["plot_basins"]
