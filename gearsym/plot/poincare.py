"""Poincaré maps: the section points in the plane of a coordinate and its rate, the largest exponent in the title.

:func:`exponent_text` is also the command's text line, so matplotlib is imported only to draw.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from gearsym.analysis.poincare import PoincareResult


def exponent_text(lyap) -> str:
    """``lambda1 = ... +- ... per period (... per unit time)``, as the title line of a map."""
    if lyap is None:
        return ""

    def error(value: float) -> str:   # a run of one interval has no error estimate (its blocks need two)
        return f" ± {value:.4f}" if math.isfinite(value) else ""

    bare = "" if math.isfinite(lyap.error[0]) else \
        f"; no error estimate: the points span {lyap.duration:g} {lyap.unit}, ask for more points"
    if lyap.exponents_per_period is not None:
        return (f"$\\lambda_1$ = {lyap.exponents_per_period[0]:.4f}{error(lyap.error_per_period[0])} per period "
                f"({lyap.exponents_per_time[0]:.4f} per unit time{bare})")
    return f"$\\lambda_1$ = {lyap.exponents_per_time[0]:.4f}{error(lyap.error[0])} per unit time{bare}"


def free_axes(points, pair: tuple[int, int]) -> tuple[int, int]:
    """``pair`` of states to draw, with any state the section fixes (constant over the points, as a plane or a
    switching surface such as ``x = b`` fixes one) replaced by the next one it leaves free.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[1.0, 0.5, 3.0], [1.0, -0.2, 2.0], [1.0, 0.1, 2.5]])   # x fixed at 1 by the surface
    >>> free_axes(P, (0, 1))
    (1, 2)
    >>> free_axes(P[:, :2], (0, 1))   # nothing left to swap in: as asked
    (0, 1)
    """
    import numpy as np

    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or len(P) < 2:
        return pair
    scale = np.maximum(1.0, np.nanmax(np.abs(P), axis=0))
    fixed = [bool(np.nanmax(P[:, k]) - np.nanmin(P[:, k]) <= 1e-9 * scale[k]) for k in range(P.shape[1])]
    free = [k for k in range(P.shape[1]) if not fixed[k]]
    chosen = [k for k in pair if not fixed[k]]
    for k in free:
        if len(chosen) == 2:
            break
        if k not in chosen:
            chosen.append(k)
    return (chosen[0], chosen[1]) if len(chosen) == 2 else pair


def plot_poincare(result: PoincareResult, path: str | Path, *, coordinate: int = 0, title: str = "",
                  subtitle: str = "", size: tuple[float, float] | None = None, style: str = "paper") -> Path:
    """Scatter the section points (state ``coordinate`` against the next state, or the states the section leaves
    free: :func:`free_axes`) and save to ``path``.

    ``title``, ``size`` (inches) and ``style`` (``"paper"``, ``"screen"``): the figure options of
    :mod:`gearsym.plot.style`.
    """
    from gearsym.plot.figures import phase_axes, plt, save, text   # matplotlib: only for a figure
    from gearsym.plot.style import styled, symbol

    with styled(title=title, size=size, style=style) as look:
        i, j = free_axes(result.points, phase_axes(result.state_names, coordinate))
        fig, ax = plt.subplots(figsize=look.figsize((5.5, 4.6)))
        ax.plot(result.points[:, i], result.points[:, j], "o", ls="", ms=1.2, color="black", rasterized=True)
        ax.set_xlabel(symbol(result.state_names[i]))
        ax.set_ylabel(symbol(result.state_names[j]))
        lines = [text(title)] if title else []
        lines += [text(subtitle)] if subtitle else []
        lines += [f"{len(result.points)} points, section {text(str(result.section))}"]
        lines += [exponent_text(result.lyapunov)] if result.lyapunov is not None else []
        ax.set_title("\n".join(lines))
        fig.tight_layout()
        return save(fig, path, look)
