"""Stability charts in the papers' style: loci as lines, codimension-2 points named, regions labelled (each label
inside its region, where it fits: :mod:`gearsym.plot.placement`).

A grazing locus is a teal dash-dotted line (the colour of the grazing marks of
resonance figures). In an impact-regime chart (regions with regimes) each
region is shaded by its strongest regime over the meshes and its label says
the regime of every mesh.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gearsym.plot.figures import save, text  # noqa: E402
from gearsym.plot.placement import place_region_labels  # noqa: E402
from gearsym.plot.style import REGIME_SHADES, styled, symbol  # noqa: E402

STYLES = {"fold": dict(color="black", linestyle="-", linewidth=1.2),
          "period-doubling": dict(color="black", linestyle="--", linewidth=1.2),
          "neimark-sacker": dict(color="black", linestyle=":", linewidth=1.5),
          "grazing": dict(color="teal", linestyle="-.", linewidth=1.2)}
"""Line style of each locus kind: fold solid, period doubling dashed, Neimark-Sacker dotted, grazing teal dash-dot."""
"""The shade of a region by its strongest impact regime."""
MARKERS = {"cusp": "^", "fold-flip": "s", "1:2 resonance": "D", "1:1 resonance": "o"}
WIDTH = {1: 1.2, 2: 0.9, 4: 0.7}


def _shade_regimes(ax, chart, shown: set) -> None:
    """Each cell in the shade of its strongest regime (its nearest start in its region; others stay white)."""
    import numpy as np
    from matplotlib.colors import ListedColormap

    from gearsym.analysis.chart_regimes import regime_cells
    from gearsym.analysis.gear_quantities import REGIMES

    codes = regime_cells(chart)
    if not (codes >= 0).any():
        return
    cells = np.where(codes >= 0, codes, np.nan).astype(float)
    (x0, x1), (y0, y1) = sorted(chart.x[1:]), sorted(chart.y[1:])
    ax.imshow(cells, origin="lower", extent=(x0, x1, y0, y1), aspect="auto", interpolation="nearest",
              cmap=ListedColormap([REGIME_SHADES[r] for r in REGIMES]), vmin=-0.5, vmax=len(REGIMES) - 0.5, zorder=0)
    for k, regime in enumerate(REGIMES):
        if (codes == k).any():   # an empty polygon: a swatch in the legend, drawn nowhere
            ax.fill([], [], facecolor=REGIME_SHADES[regime], edgecolor="0.6", linewidth=0.5, label=regime)
            shown.add(regime)


def _region_text(chart, r) -> str:
    """A region's label: its motion, and under it the regime of every mesh in an impact-regime chart."""
    from gearsym.analysis.chart_regimes import regime_text

    if not r.regimes:
        return r.label
    meshes = getattr(chart, "meshes", ()) or [f"mesh {k + 1}" for k in range(len(r.regimes))]
    return f"{r.label}\n{regime_text(meshes, r.regimes)}"


def plot_chart(chart, path: str | Path, *, title: str = "", size: tuple[float, float] | None = None,
               style: str = "paper") -> Path:
    """Draw ``chart`` (a :class:`~gearsym.analysis.chart.Chart`) and save it to ``path`` (.png, .svg, .pdf).

    ``title``, ``size`` (inches) and ``style`` (``"paper"``, ``"screen"``): the figure options of
    :mod:`gearsym.plot.style`.
    """
    with styled(title=title, size=size, style=style) as look:
        xname, x0, x1 = chart.x
        yname, y0, y1 = chart.y
        fig, ax = plt.subplots(figsize=look.figsize((6.4, 4.6)))
        shown: set = set()
        _shade_regimes(ax, chart, shown)
        for L in chart.loci:
            xy = L.xy
            style = dict(STYLES[L.kind])
            style["linewidth"] = WIDTH.get(L.multiple, 0.6) * style["linewidth"]
            if L.multiple > 1:
                style["color"] = "0.35"
            key = (L.kind, L.multiple)
            name = f"grazing ({L.multiple}T)" if L.kind == "grazing" else L.name
            ax.plot(xy[:, 0], xy[:, 1], label=None if key in shown else name, **style)
            shown.add(key)
            for p in L.codim2:
                marker = MARKERS.get(p.label, "x")
                name = f"{p.label}"
                ax.plot([p.x], [p.y], marker=marker, color="black", markersize=5, linestyle="none",
                        label=None if p.label in shown else name, markerfacecolor="white")
                shown.add(p.label)
                ax.annotate(name, (p.x, p.y), textcoords="offset points", xytext=(4, 4), fontsize=7)
        labels = [(r.id, ax.text(r.x, r.y, _region_text(chart, r), fontsize=8, ha="center", va="center", style="italic",
                                 bbox=dict(boxstyle="round,pad=0.2", facecolor="white", edgecolor="0.7",
                                           linewidth=0.5)))
                  for r in chart.regions]
        ax.set_xlim(min(x0, x1), max(x0, x1))
        ax.set_ylim(min(y0, y1), max(y0, y1))
        ax.set_xlabel(symbol(xname))
        ax.set_ylabel(symbol(yname))
        if shown:
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0, frameon=False)
        if not getattr(chart, "complete", True):
            title = f"{title} (partial: interrupted, no regions)" if title else "partial: interrupted, no regions"
        if title:
            ax.set_title(text(title))
        fig.tight_layout()
        place_region_labels(ax, labels, chart.region_map, (tuple(sorted((x0, x1))), tuple(sorted((y0, y1)))))
        return save(fig, path, look)


__all__ = ["plot_chart"]
