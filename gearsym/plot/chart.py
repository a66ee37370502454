"""Stability charts in the papers' style: loci as lines, codimension-2 points named, regions labelled (each label
inside its region, where it fits: :mod:`gearsym.plot.placement`)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gearsym.plot.figures import save, text  # noqa: E402
from gearsym.plot.placement import place_region_labels  # noqa: E402
from gearsym.plot.style import styled, symbol  # noqa: E402

STYLES = {"fold": dict(color="black", linestyle="-", linewidth=1.2),
          "period-doubling": dict(color="black", linestyle="--", linewidth=1.2),
          "neimark-sacker": dict(color="black", linestyle=":", linewidth=1.5)}
"""Line style of each locus kind: fold solid, period doubling dashed, Neimark-Sacker dotted."""
MARKERS = {"cusp": "^", "fold-flip": "s", "1:2 resonance": "D", "1:1 resonance": "o"}
WIDTH = {1: 1.2, 2: 0.9, 4: 0.7}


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
        for L in chart.loci:
            xy = L.xy
            style = dict(STYLES[L.kind])
            style["linewidth"] = WIDTH.get(L.multiple, 0.6) * style["linewidth"]
            if L.multiple > 1:
                style["color"] = "0.35"
            key = (L.kind, L.multiple)
            ax.plot(xy[:, 0], xy[:, 1], label=None if key in shown else L.name, **style)
            shown.add(key)
            for p in L.codim2:
                marker = MARKERS.get(p.label, "x")
                name = f"{p.label}"
                ax.plot([p.x], [p.y], marker=marker, color="black", markersize=5, linestyle="none",
                        label=None if p.label in shown else name, markerfacecolor="white")
                shown.add(p.label)
                ax.annotate(name, (p.x, p.y), textcoords="offset points", xytext=(4, 4), fontsize=7)
        labels = [(r.id, ax.text(r.x, r.y, r.label, fontsize=8, ha="center", va="center", style="italic",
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
