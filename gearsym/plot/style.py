"""The one figure style of gearsym: fonts, sizes, line widths, colours, axis labels as symbols, titles.

Every plot function takes the keyword-only figure options ``title``, ``size``
(width and height in inches, :data:`MIN_SIZE` to :data:`MAX_SIZE`) and
``style`` (``"paper"`` or ``"screen"``, :data:`STYLES`) and draws inside
:func:`styled`, which checks the three at once (one
:class:`~gearsym.errors.FigureOptionError` listing every problem, before anything
is drawn or written) and yields the :class:`Look` that sizes the figure. The
command line's ``--title``, ``--size`` and ``--style`` (declared once in
:mod:`gearsym.cli.options`) check their values with the same functions.

Within the block there is one serif font family and the same sizes and line
widths in every figure type. Each plot function labels its axes with
:func:`symbol` (``omega`` as ω, ``x_m_d`` as the rate of x_m), colours motion
labels with :func:`motion_colour` (one distinct colour per label, the
aperiodic motions included) and puts the model's title on top with
:func:`title_lines`. ``tests/analysis/test_figure_style.py`` checks every
figure type against it.
"""

from __future__ import annotations

import math
import re
from contextlib import contextmanager
from dataclasses import dataclass
from numbers import Real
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
SCREEN = {**STYLE, "font.size": 11, "axes.titlesize": 11, "axes.labelsize": 11, "legend.fontsize": 10,
          "figure.titlesize": 12, "xtick.labelsize": 10, "ytick.labelsize": 10, "axes.linewidth": 1.0,
          "lines.linewidth": 1.4, "lines.markersize": 5, "savefig.dpi": 100}
"""For a monitor: the same family, larger type and lines, one pixel per dot at 100 dots per inch."""
STYLES = {"paper": STYLE, "screen": SCREEN}
"""The styles by name (``style=`` of every plot function, ``--style`` of every command that draws)."""
SCALE = {"paper": 1.0, "screen": 1.25}
"""How much larger than its paper size a figure type is drawn in each style, unless a size is given."""
MIN_SIZE, MAX_SIZE = 1.0, 20.0
"""Bounds of a figure's width and height in inches (at 150 dots per inch at most 3000 pixels a side)."""
TITLE_MAX = 400
"""Characters of a figure's title at most (a model's title, at most 200, and the values it was drawn at)."""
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


@dataclass(frozen=True)
class Look:
    """The checked figure options of one figure: its style's name and its size in inches (``None``: the figure
    type's own size, scaled for the style by :data:`SCALE`)."""

    style: str = "paper"
    size: tuple[float, float] | None = None

    def figsize(self, default: tuple[float, float]) -> tuple[float, float]:
        """The figure's ``(width, height)``: the size given, else ``default`` (the figure type's paper size)
        scaled for the style.

        Examples
        --------
        >>> Look("screen").figsize((6.4, 4.0)), Look("paper", (3.3, 2.5)).figsize((6.4, 4.0))
        ((8.0, 5.0), (3.3, 2.5))
        """
        if self.size is not None:
            return self.size
        return default[0] * SCALE[self.style], default[1] * SCALE[self.style]


REGIME_SHADES = {"no-impact": "#d9ecd0", "single-sided": "#fbe3b8", "double-sided": "#f4bcbc"}
"""The shade of each impact regime, the same in every chart and map."""


def size_problems(size: object) -> list[str]:
    """Why ``size`` cannot be a figure's ``(width, height)`` in inches (none: ``[]``; ``None`` is the figure
    type's own size): two finite numbers, each in [:data:`MIN_SIZE`, :data:`MAX_SIZE`].

    Examples
    --------
    >>> size_problems((3.3, 2.5)), size_problems((0, float("inf")))
    ([], ['width must be a number of inches in [1, 20], not 0', 'height must be a finite number of inches, not inf'])
    """
    if size is None:
        return []
    if isinstance(size, (str, bytes)) or not hasattr(size, "__len__") or len(size) != 2:
        return [f"size must be (width, height) in inches, not {str(size)[:60]!r}"]
    return [p for p in (length_problem(which, value) for which, value in zip(("width", "height"), size)) if p]


def length_problem(which: str, value: object) -> str | None:
    """Why ``value`` cannot be a figure's ``which`` (width or height) in inches, or ``None``."""
    if isinstance(value, bool) or not isinstance(value, Real):
        return f"{which} must be a number of inches, not {str(value)[:60]!r}"
    if not math.isfinite(value):
        return f"{which} must be a finite number of inches, not {value}"
    if not MIN_SIZE <= value <= MAX_SIZE:
        return f"{which} must be a number of inches in [{MIN_SIZE:g}, {MAX_SIZE:g}], not {value:g}"
    return None


def title_problem(title: object) -> str | None:
    """Why ``title`` cannot be a figure's title, or ``None`` if it can: one line of printable text, at most
    :data:`TITLE_MAX` characters (the rule of a model's title: :func:`gearsym.io.terminal.line_problem`)."""
    from gearsym.io.terminal import line_problem

    return line_problem(title, limit=TITLE_MAX)


def style_problem(style: object) -> str | None:
    """Why ``style`` is not the name of a style (:data:`STYLES`), or ``None``."""
    if isinstance(style, str) and style in STYLES:
        return None
    return f"style must be {' or '.join(repr(k) for k in STYLES)}, not {str(style)[:60]!r}"


def look(*, title: object = "", size: object = None, style: object = "paper") -> Look:
    """The :class:`Look` of a figure, its options checked all at once: :class:`~gearsym.errors.FigureOptionError`
    listing every problem."""
    from gearsym.errors import FigureOptionError

    problems = [f"title {p}" for p in [title_problem(title)] if p] + size_problems(size)
    problems += [p for p in [style_problem(style)] if p]
    if problems:
        raise FigureOptionError(problems)
    return Look(style, None if size is None else (float(size[0]), float(size[1])))


@contextmanager
def styled(*, title: object = "", size: object = None, style: object = "paper") -> Iterator[Look]:
    """Within the block, figures are drawn in the style ``style`` (:data:`STYLES`); yields the :class:`Look`
    that sizes them. The options are checked first (:func:`look`), before anything is drawn."""
    chosen = look(title=title, size=size, style=style)
    import matplotlib.pyplot as plt

    with plt.rc_context(STYLES[chosen.style]):
        yield chosen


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


__all__ = ["FAMILY", "Look", "MAX_SIZE", "MIN_SIZE", "MOTION_COLOURS", "STYLE", "STYLES", "length_problem", "look",
           "motion_colour", "size_problems", "style_problem", "styled", "symbol", "title_lines", "title_problem"]
