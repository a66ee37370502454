"""The reproduction's composite figures, drawn from tables read back: curve families, intervals, spectrum maps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gearsym.plot.figures import plt, save, text
from gearsym.plot.resonance import stability_runs
from gearsym.plot.style import styled, symbol
from gearsym.reproduce.framework import NONPERIODIC

FAMILY_STYLES = ("-", ":", "-.", "--")


def plot_family(curves, labels, path: str | Path, *, title: str = "", size: tuple[float, float] | None = None,
                style: str = "paper") -> Path:
    """Resonance curves overlaid, one line style per curve (Aihara's Fig. 10): black stable, red unstable."""
    with styled(title=title, size=size, style=style) as look:
        fig, ax = plt.subplots(figsize=look.figsize((7, 4.5)))
        handles = []
        for style, curve, label in zip(FAMILY_STYLES, curves, labels):
            for br in curve.branches:
                for colour, run in stability_runs(br.points):
                    ax.plot([p.value for p in run], [p.amplitude for p in run], style, color=colour,
                            lw=1.2 if br.multiple == 1 else 0.8)
            handles.append(plt.Line2D([], [], color="black", ls=style, label=label))
        handles += [plt.Line2D([], [], color="red", label="unstable")]
        ax.legend(handles=handles, loc="best", frameon=False)
        ax.set_xlabel(symbol("omega"))
        ax.set_ylabel("amplitude A (thin: 1/2 subharmonic)")
        if title:
            ax.set_title(text(title))
        fig.tight_layout()
        return save(fig, path, look)


def runs(points, test) -> list[tuple[float, float]]:
    """``[(first, last), ...]`` values of the maximal runs of consecutive points for which ``test(point)``.

    Examples
    --------
    >>> from types import SimpleNamespace as P
    >>> pts = [P(value=v, label=l) for v, l in [(0.1, "a"), (0.2, "b"), (0.3, "b"), (0.4, "a"), (0.5, "b")]]
    >>> runs(pts, lambda p: p.label == "b")
    [(0.2, 0.3), (0.5, 0.5)]
    """
    out: list[list[float]] = []
    previous = False
    for p in points:
        hit = bool(test(p))
        if hit and previous:
            out[-1][1] = p.value
        elif hit:
            out.append([p.value, p.value])
        previous = hit
    return [(a, b) for a, b in out]


def plot_intervals(sweeps, zetas, path: str | Path, *, paper=None, title: str = "",
                   size: tuple[float, float] | None = None, style: str = "paper") -> Path:
    """Huang's Fig. 12: for each zeta, the frequency intervals without a period (ours), and the paper's if given.

    ``paper``: ``{zeta: [(lo, hi), ...]}`` of the paper's unstable or chaotic intervals (drawn grey, above ours).
    """
    with styled(title=title, size=size, style=style) as look:
        fig, ax = plt.subplots(figsize=look.figsize((7, 3.6)))
        for zeta, sweep in zip(zetas, sweeps):
            up = sweep.sweep("up") or sweep.points
            for a, b in runs(up, lambda p: p.label in NONPERIODIC):
                ax.plot([a, b if b > a else a + 0.004], [zeta, zeta], "-", color="black", lw=5,
                        solid_capstyle="butt")
            multi = lambda p: p.label.startswith("period-") and p.label != "period-1"
            for a, b in runs(up, multi):
                ax.plot([a, b if b > a else a + 0.004], [zeta - 0.005, zeta - 0.005], "-", color="tab:blue", lw=2,
                        solid_capstyle="butt")
            for a, b in (paper or {}).get(zeta, []):
                ax.plot([a, b], [zeta + 0.006, zeta + 0.006], "-", color="0.6", lw=3, solid_capstyle="butt")
        handles = [plt.Line2D([], [], color="black", lw=5, label="gearsym: no period (chaotic, quasi-periodic, "
                                                                   "unresolved)")]
        handles.append(plt.Line2D([], [], color="tab:blue", lw=2, label="gearsym: period 2 or more"))
        if paper:
            handles.append(plt.Line2D([], [], color="0.6", lw=3, label="Huang & Xiong: unstable or chaotic"))
        ax.legend(handles=handles, loc="upper left", frameon=False, fontsize=7)
        ax.set_xlabel(symbol("omega") + r" (compared with the paper's $\Omega_k$)")
        ax.set_ylabel(symbol("zeta"))
        ax.set_yticks(list(zetas))
        ax.set_ylim(min(zetas) - 0.015, max(zetas) + 0.03)
        if title:
            ax.set_title(text(title))
        fig.tight_layout()
        return save(fig, path, look)


def plot_spectra(spectra, path: str | Path, *, title: str = "", size: tuple[float, float] | None = None,
                 style: str = "paper") -> Path:
    """Response amplitude (half peak-to-peak) against the parameter, and the amplitude spectrum as a map below."""
    with styled(title=title, size=size, style=style) as look:
        fig, (ax, bx) = plt.subplots(2, 1, figsize=look.figsize((7, 5.4)), sharex=True,
                                     gridspec_kw={"height_ratios": [1, 1.4]})
        param = spectra.job.get("param", "omega")
        ax.plot(spectra.values, spectra.amplitude, "-", color="black", lw=1)
        ax.set_ylabel("response amplitude\n(half peak-to-peak)")
        if len(spectra.frequency) and np.isfinite(spectra.spectrum).any():
            level = np.log10(np.where(np.isfinite(spectra.spectrum), spectra.spectrum, np.nan) + 1e-6)
            step = float(np.diff(spectra.values).mean()) if len(spectra.values) > 1 else 1.0
            df = float(np.diff(spectra.frequency).mean()) if len(spectra.frequency) > 1 else 1.0
            extent = (spectra.values[0] - step / 2, spectra.values[-1] + step / 2,
                      spectra.frequency[0] - df / 2, spectra.frequency[-1] + df / 2)
            shown = bx.imshow(level.T, origin="lower", aspect="auto", extent=extent, cmap="viridis", vmin=-4,
                              vmax=max(float(np.nanmax(level)), -3.0))
            fig.colorbar(shown, ax=bx, label=r"$\log_{10}$ amplitude")
        bx.set_ylabel("response frequency / mesh frequency")
        bx.set_xlabel(symbol(param))
        if title:
            ax.set_title(text(title))
        fig.tight_layout()
        return save(fig, path, look)
