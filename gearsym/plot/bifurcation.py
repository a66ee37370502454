"""Bifurcation diagrams: the stroboscopic samples against the parameter, the up and down sweeps in two colours.

A second panel below shows the largest Lyapunov exponent per forcing period
of every point, so the chaotic bands (positive) stand out from the periodic
windows. Divergent and failed points are marked along the bottom edge.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gearsym.analysis.classify import FAILURES
from gearsym.plot.figures import plt, save, text
from gearsym.plot.style import styled, symbol

if TYPE_CHECKING:  # pragma: no cover
    from gearsym.analysis.sweep import SweepTable

COLOURS = {"up": "black", "down": "tab:red", "fixed": "black"}
NAMES = {"up": "sweep up", "down": "sweep down", "fixed": "fixed start"}


def plot_bifurcation(table: SweepTable, path: str | Path, *, coordinate: int = 0, title: str = "",
                     lyapunov_panel: bool = True, ylim: tuple[float, float] | None = None,
                     xlabel: str | None = None, size: tuple[float, float] | None = None,
                     style: str = "paper") -> Path:
    """Draw ``table`` (state ``coordinate`` of the samples against the parameter) and save it to ``path``.

    ``ylim``: the vertical range of the diagram; samples outside it are not drawn, and the axis label says so.
    ``xlabel``: the horizontal axis label (default the symbol of the parameter). ``title``, ``size`` (inches)
    and ``style`` (``"paper"``, ``"screen"``): the figure options of :mod:`gearsym.plot.style`.
    """
    with styled(title=title, size=size, style=style) as look:   # the options checked before the data is read
        xlabel = symbol(table.param) if xlabel is None else xlabel
        sweeps = [s for s in ("up", "down", "fixed") if table.sweep(s)]
        if lyapunov_panel:
            fig, (ax, bx) = plt.subplots(2, 1, figsize=look.figsize((7, 5.2)), sharex=True,
                                         gridspec_kw={"height_ratios": [3, 1]})
        else:
            fig, ax = plt.subplots(figsize=look.figsize((7, 4)))
            bx = None
        for name in sweeps:
            pts = table.sweep(name)
            xs = [p.value for p in pts for _ in p.samples]
            ys = [float(s[coordinate]) for p in pts for s in p.samples]
            size = 1.0 if name != "down" else 0.6
            ax.plot(xs, ys, ls="", marker="o", ms=size, color=COLOURS[name], alpha=0.8 if len(sweeps) > 1 else 1,
                    label=NAMES[name], rasterized=True)
            bad = [p.value for p in pts if p.label in FAILURES]
            if bad:
                ax.plot(bad, [0.0] * len(bad), "x", color=COLOURS[name], ms=3, transform=ax.get_xaxis_transform(),
                        clip_on=False, label=f"divergent or failed ({NAMES[name]})")
            if bx is not None:
                lam = np.array([p.lambda1_per_period for p in pts])
                bx.plot([p.value for p in pts], lam, "-", color=COLOURS[name], lw=0.7)
        if bx is not None:
            bx.axhline(0.0, color="grey", lw=0.5)
            bx.set_ylabel(r"$\lambda_1$ per period")
            bx.set_xlabel(xlabel)
            fig.align_ylabels([ax, bx])
        else:
            ax.set_xlabel(xlabel)
        ax.set_ylabel(f"{symbol(table.state_names[coordinate])} at phase 0")
        if ylim is not None:
            ax.set_ylim(*ylim)
            outside = sum(1 for p in table.points for s in p.samples if not ylim[0] <= s[coordinate] <= ylim[1])
            if outside:
                ax.set_ylabel(f"{symbol(table.state_names[coordinate])} at phase 0 ({outside} samples beyond the range)")
        if len(sweeps) > 1 or any(p.label in FAILURES for p in table.points):
            ax.legend(loc="best", markerscale=6, frameon=False)
        if title:
            ax.set_title(text(title))
        fig.tight_layout()
        fig.subplots_adjust(left=max(fig.subplotpars.left, 0.11))
        return save(fig, path, look)
