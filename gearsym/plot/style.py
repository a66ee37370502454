"""The one figure style of gearsym: fonts, sizes, line widths, colours, axis labels as symbols, titles.

Every plot function draws inside :func:`styled` (one serif font family, the
same sizes and line widths in every figure type), labels its axes with
:func:`symbol` (``omega`` as ω, ``x_m_d`` as the rate of x_m), colours motion
labels with :func:`motion_colour` (one distinct colour per label, the
aperiodic motions included) and puts the model's title on top with
:func:`title_lines`. ``tests/analysis/test_figure_style.py`` checks every
figure type against it.
"""

from __future__ import annotations

import re
from contextlib import contextmanager
from typing import Iterator

STYLE = {
    "font.family": "serif", "font.serif": ["DejaVu Serif"], "mathtext.fontset": "dejavuserif",
    "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 8, "figure.titlesize": 10,
    "xtick.labelsize": 8, "ytick.labelsize": 8,
    "xtick.direction": "in", "ytick.direction": "in", "xtick.top": True, "ytick.right": True,
    "axes.linewidth": 0.8, "lines.linewidth": 1.0, "lines.markersize": 4, "savefig.dpi": 150,
    "legend.frameon": False, "figure.dpi": 100,
}
"""The papers' figures: one serif family (text and symbols), black on white, ticks inside, no grid clutter."""
FAMILY = "DejaVu Serif"
"""The font every text of a figure is set in."""

GREEK = ("alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "mu",
         "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi", "omega", "Gamma", "Delta",
         "Theta", "Lambda", "Xi", "Pi", "Sigma", "Phi", "Psi", "Omega")

MOTION_COLOURS = {
    "quasi-periodic": "#1b9e77", "chaotic": "#d95f02", "unresolved": "#7570b3", "divergent": "#e7298a",
    "failed": "#666666", "": "#ffffff",
}
"""The colours of the motions without a period, each its own hue (not three greys)."""
PERIODIC = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3", "#8c8c8c", "#ccb974",
            "#64b5cd")
"""The colours of period-1, period-2, period-4 ... in turn."""


@contextmanager
def styled() -> Iterator[None]:
    """Within the block, figures are drawn in :data:`STYLE`."""
    import matplotlib.pyplot as plt

    with plt.rc_context(STYLE):
        yield


def _part(word: str) -> str:
    return f"\\{word}" if word in GREEK else word


def symbol(name: str) -> str:
    r"""The axis label of a state or parameter name: a mathtext symbol for an identifier, text otherwise.

    A Greek name becomes its letter, the words after an underscore a
    subscript, and a trailing ``_d`` (gearsym's name of a rate) a dot.

    Examples
    --------
    >>> [symbol(n) for n in ("omega", "x_m_d", "zeta", "ks2", "F", "x", "amplitude A")]
    ['$\\omega$', '$\\dot{x}_{m}$', '$\\zeta$', '$ks2$', '$F$', '$x$', 'amplitude A']
    """
    name = str(name)
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name):
        return name.replace("$", r"\$")
    parts = name.split("_")
    dot = len(parts) > 1 and parts[-1] == "d"
    if dot:
        parts = parts[:-1]
    head = _part(parts[0])
    head = f"\\dot{{{head}}}" if dot else head
    sub = ",".join(_part(p) for p in parts[1:] if p)
    return f"${head}_{{{sub}}}$" if sub else f"${head}$"


def axis_label(name: str, unit: str = "") -> str:
    r"""The axis label of a quantity: its :func:`symbol` and, when given, its unit in parentheses.

    Examples
    --------
    >>> print(axis_label("t", "s"), axis_label("omega"))
    $t$ (s) $\omega$
    """
    return f"{symbol(name)} ({unit})" if unit else symbol(name)


def motion_colour(label: str, k: int) -> str:
    """The colour of motion ``label``, the ``k``-th periodic one drawn (distinct for every label)."""
    return MOTION_COLOURS.get(label) or PERIODIC[k % len(PERIODIC)]


def title_lines(title: str, *more: str) -> str:
    """The model's title (text, never mathtext) and any further lines, for ``set_title`` or ``suptitle``."""
    return "\n".join([str(title).replace("$", r"\$")] * bool(title) + [m for m in more if m])


__all__ = ["FAMILY", "MOTION_COLOURS", "STYLE", "motion_colour", "styled", "symbol", "title_lines"]
