"""Parameter planes: a heat map of the quantity beside a categorical map of the motion labels."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from gearsym.plot.figures import figure_format, save  # noqa: E402
from gearsym.plot.style import REGIME_SHADES, motion_colour, styled, symbol, title_lines  # noqa: E402

APERIODIC = ("quasi-periodic", "chaotic", "unresolved")
QUANTITY_LABELS = {"period": "period (forcing periods)", "lambda1": "largest Lyapunov exponent λ1",
                   "dynamic_factor": "dynamic factor $K_v$ (largest of the meshes)",
                   "contact_loss": "contact-loss fraction (largest of the meshes)",
                   "regime": "impact regime (0 no-impact, 1 single-sided, 2 double-sided)"}


def _label_order(labels: set[str]) -> list[str]:
    """period-1, period-2, ... by number, then the motions without a period, then failures alphabetically."""
    periodic = sorted((lab for lab in labels if lab.startswith("period-") and lab[7:].isdigit()), key=lambda s: int(s[7:]))
    other = [lab for lab in APERIODIC if lab in labels]
    rest = sorted(labels - set(periodic) - set(other) - {""})
    return periodic + other + rest + ([""] if "" in labels else [])


def plot_plane(xs: Sequence[float], ys: Sequence[float], values: np.ndarray, labels: Sequence[Sequence[str]],
               path: str | Path, *, xparam: str, yparam: str, quantity: str, title: str = "",
               xlabel: str | None = None, ylabel: str | None = None, value_unit: str = "",
               size: tuple[float, float] | None = None, style: str = "paper") -> Path:
    """Draw the plane and save it to ``path`` (PNG, SVG or PDF by suffix), atomically.

    ``values`` has shape ``(len(ys), len(xs))`` (``nan`` where there is no
    value); ``labels[iy][ix]`` is the motion label (``""`` for a point not
    computed). ``xlabel``, ``ylabel``: the axis labels (default the
    parameters' symbols); ``value_unit``: the unit of the values, shown in the
    colour bar's label. ``title``, ``size`` (inches) and ``style`` (``"paper"``,
    ``"screen"``): the figure options of :mod:`gearsym.plot.style`.
    """
    path = Path(path)
    figure_format(path)   # before drawing: a bad suffix costs nothing
    labels_of = (symbol(xparam) if xlabel is None else xlabel, symbol(yparam) if ylabel is None else ylabel,
                 QUANTITY_LABELS.get(quantity, quantity) + (f" ({value_unit})" if value_unit else ""))
    with styled(title=title, size=size, style=style) as look:
        return _draw(xs, ys, values, labels, path, axes=labels_of, quantity=quantity, title=title, look=look)


def _draw(xs, ys, values, labels, path, *, axes, quantity, title, look) -> Path:
    from matplotlib.colors import TwoSlopeNorm

    values = np.asarray(values, dtype=float)
    extent = _extent(xs, ys)
    fig, (left, right) = plt.subplots(1, 2, figsize=look.figsize((11, 4.6)))
    finite = values[np.isfinite(values)]
    norm = None
    if quantity == "lambda1":   # a diverging map centred on 0: chaos (positive) against periodic (negative)
        reach = float(np.max(np.abs(finite))) if finite.size and np.max(np.abs(finite)) > 0 else 1.0
        norm = TwoSlopeNorm(vcenter=0.0, vmin=-reach, vmax=reach)
    cmap = plt.get_cmap("RdBu_r" if quantity == "lambda1" else "viridis").with_extremes(bad="lightgray")
    if quantity == "regime":   # three fixed colours, the same in every map: 0 no-impact, 1 single-, 2 double-sided
        from gearsym.analysis.gear_quantities import REGIMES

        cmap = ListedColormap([REGIME_SHADES[r] for r in REGIMES]).with_extremes(bad="lightgray")
        norm = BoundaryNorm(np.arange(len(REGIMES) + 1) - 0.5, len(REGIMES))
    shown = left.imshow(np.ma.masked_invalid(values), origin="lower", aspect="auto", extent=extent, cmap=cmap,
                        interpolation="nearest", norm=norm)
    bar = fig.colorbar(shown, ax=left, label=axes[2])
    if quantity == "regime":
        bar.set_ticks(range(len(REGIMES)), labels=list(REGIMES))
    left.set_title(axes[2] + " (gray: none)")

    order = _label_order({lab for row in labels for lab in row})
    codes = np.array([[order.index(lab) for lab in row] for row in labels], dtype=float)
    colours = [motion_colour(lab, k) for k, lab in enumerate(order)]
    right.imshow(codes, origin="lower", aspect="auto", extent=extent, interpolation="nearest",
                 cmap=ListedColormap(colours), norm=BoundaryNorm(np.arange(len(order) + 1) - 0.5, len(order)))
    right.legend(handles=[Patch(color=c, label=lab or "not computed") for c, lab in zip(colours, order)],
                 loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    right.set_title("motion")
    for ax in (left, right):
        ax.set_xlabel(axes[0])
        ax.set_ylabel(axes[1])
    if title:
        fig.suptitle(title_lines(title))  # a model title is text, never mathtext
    fig.tight_layout()
    return save(fig, path, look)


def _extent(xs: Sequence[float], ys: Sequence[float]) -> tuple[float, float, float, float]:
    """Cell edges around the grid points (half a spacing beyond each end; a lone point gets a unit cell)."""
    def edges(v: Sequence[float]) -> tuple[float, float]:
        if len(v) == 1:
            return v[0] - 0.5, v[0] + 0.5
        half = (v[-1] - v[0]) / (len(v) - 1) / 2
        return v[0] - half, v[-1] + half

    return (*edges(list(xs)), *edges(list(ys)))
