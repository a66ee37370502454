"""The building blocks of :func:`gearsym.codegen.kernel.build_kernel`'s stages (:mod:`gearsym.codegen.kernel_stages`).

Common subexpressions (:func:`_cse`), the naming of parameter-only subexpressions as derived constants
(:class:`_Hoister`, the one stateful piece: it numbers ``_k0, _k1, ...`` in the order it meets them), the
harmonic tables of ``excite`` (:func:`_harmonics`, :func:`_excite_block`), the time terms of a model written as
equations (:func:`_time_terms`) and the small rewrites of the statements (:func:`_inline_products`,
:func:`_needed_by`, :func:`_used`).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import sympy as sp

from gearsym.codegen.kernel import HARMONIC_BUDGET, HARMONIC_TABLE, Harmonics


def _cse(exprs, prefix):
    """The temporaries ``(name, expression)`` of ``exprs``, named ``<prefix>0, ...``, and ``exprs`` over them."""
    temps, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols(prefix, real=True),
                            optimizations="basic", order="none")
    return [(str(s), e) for s, e in temps], reduced


def _is_monomial(expr: sp.Expr) -> bool:
    """A number times a product of symbols to positive whole powers: cheap and readable, left in place."""
    for factor in sp.Mul.make_args(expr):
        if factor.is_Number or factor.is_Symbol:
            continue
        if factor.is_Pow and factor.base.is_Symbol and factor.exp.is_Integer and factor.exp > 0:
            continue
        return False
    return True


class _Hoister:
    """Replace the largest parameter-only subexpressions that are not monomials by named constants."""

    def __init__(self, constants: set[sp.Symbol]):
        self.constants = constants
        self.table: dict[sp.Expr, sp.Symbol] = {}

    def constant_only(self, expr) -> bool:
        free = expr.free_symbols if isinstance(expr, sp.Expr) else None
        return bool(free) and free <= self.constants

    def name(self, expr: sp.Expr) -> sp.Expr:
        coeff, rest = expr.as_coeff_Mul()
        if coeff.is_Number and coeff < 0:
            return -self.name(-expr)
        if _is_monomial(expr) or expr.is_Number:
            return expr
        if expr not in self.table:
            self.table[expr] = sp.Symbol(f"_k{len(self.table)}", real=True)
        return self.table[expr]

    def __call__(self, expr):
        expr = sp.sympify(expr)
        if expr.is_Atom:
            return expr
        if self.constant_only(expr):
            return self.name(expr)
        if isinstance(expr, (sp.Mul, sp.Add)):
            inner = [a for a in expr.args if self.constant_only(a)]
            outer = [self(a) for a in expr.args if not self.constant_only(a)]
            if inner:
                outer.append(self.name(expr.func(*inner)))
            return expr.func(*outer)
        return expr.func(*[self(a) for a in expr.args])

    def derived(self) -> list[tuple[sp.Symbol, sp.Expr]]:
        return [(s, e) for e, s in self.table.items()]


def _multiple(arg: sp.Expr) -> tuple[int, sp.Expr]:
    """``arg = n * angle`` with ``n`` the greatest common whole factor of its terms (``1`` if none)."""
    terms = sp.Add.make_args(sp.expand(arg))
    coeffs = [t.as_coeff_Mul()[0] for t in terms]
    if not all(c.is_Integer for c in coeffs):
        return 1, arg
    n = abs(int(sp.igcd(*[int(c) for c in coeffs]))) if len(coeffs) > 1 else abs(int(coeffs[0]))
    if n <= 1:
        return 1, arg
    return n, sp.expand(arg / n)


def _harmonics(exprs: list[sp.Expr]) -> tuple[list[sp.Expr], list[Harmonics]]:
    """Replace ``cos(n x)``, ``sin(n x)`` (whole ``n`` up to :data:`HARMONIC_TABLE`, some ``n >= 2``) by their
    angle-addition symbols, while the tables fit in :data:`HARMONIC_BUDGET`; anything else stays a direct call."""
    orders: dict[sp.Expr, set[int]] = defaultdict(set)
    for expr in exprs:
        for node in sorted(sp.sympify(expr).atoms(sp.sin, sp.cos), key=sp.default_sort_key):
            n, angle = _multiple(node.args[0])
            if n <= HARMONIC_TABLE:
                orders[angle].add(n)
    groups, entries = {}, 0
    for angle, ns in orders.items():
        if max(ns) >= 2 and entries + max(ns) + 1 <= HARMONIC_BUDGET:
            groups[angle] = Harmonics(len(groups), angle, max(ns))
            entries += max(ns) + 1
    if not groups:
        return exprs, []

    def swap(node):
        n, angle = _multiple(node.args[0])
        group = groups.get(angle)
        if group is None or n > group.top:
            return node
        return group.cos(n) if isinstance(node, sp.cos) else group.sin(n)

    out = [sp.sympify(e).replace(lambda x: isinstance(x, (sp.sin, sp.cos)), swap) for e in exprs]
    return out, list(groups.values())


def _used(exprs, names: set[str]) -> set[str]:
    """The names among ``names`` that ``exprs`` use."""
    used = set()
    for e in exprs:
        used |= {s.name for s in sp.sympify(e).free_symbols if s.name in names}
    return used


@dataclass(frozen=True)
class ExciteCode:
    """The statements of ``excite``: the harmonics' angles, the harmonics, the temporaries and the outputs."""

    angles: list[tuple[str, sp.Expr]]
    harmonics: list[Harmonics]
    statements: list[tuple[str, sp.Expr]]
    out: list[sp.Expr]


def _excite_block(defs: list[sp.Expr], hoist: _Hoister) -> ExciteCode:
    """The statements of ``excite`` for the excitation definitions ``defs``: the harmonics' angles, the
    harmonics, the temporaries and the outputs."""
    ex_defs, harmonics = _harmonics(defs)
    ex_defs = [hoist(e) for e in ex_defs]
    excite_angles: list[tuple[str, sp.Expr]] = []
    if harmonics:
        excite_angles, angles = _cse([hoist(h.angle) for h in harmonics], "_a")
        harmonics = [Harmonics(h.index, angle, h.top) for h, angle in zip(harmonics, angles)]
    excite, ex_out = _inline_products(*_cse(ex_defs, "_v"))
    return ExciteCode(excite_angles, harmonics, excite, ex_out)


def _time_terms(exprs, t: sp.Symbol, late: set) -> tuple[list[sp.Expr], list[tuple[sp.Symbol, sp.Expr]]]:
    """Name the largest subexpressions of ``exprs`` that depend on ``t`` but on none of ``late`` (the states and
    the sides) ``_x0, _x1, ...``: the time terms of a model written as equations, so that the integrators can
    tabulate them like a gear train's excitations. Returns the new expressions and ``(symbol, definition)``.

    Examples
    --------
    >>> t, x, F, w = sp.symbols("t x F w", real=True)
    >>> new, terms = _time_terms([-x + F * sp.cos(w * t) + 2 * x * sp.sin(t)], t, {x})
    >>> new, terms
    ([_x0 + _x1*x - x], [(_x0, F*cos(t*w)), (_x1, 2*sin(t))])
    """
    named: dict[sp.Expr, sp.Symbol] = {}

    def name(e):
        if e not in named:
            named[e] = sp.Symbol(f"_x{len(named)}", real=True)
        return named[e]

    def walk(e):
        if not e.args:
            return e
        free = e.free_symbols
        if t not in free:
            return e
        if isinstance(e, sp.Expr) and not free & late and not isinstance(e, sp.Symbol):
            return name(e)
        if isinstance(e, (sp.Add, sp.Mul)):   # the time-only terms (factors) together, as one
            pure = [a for a in e.args if not a.free_symbols & late]
            if len(pure) > 1 and any(t in a.free_symbols for a in pure):
                return e.func(name(e.func(*pure)), *[walk(a) for a in e.args if a.free_symbols & late])
        return e.func(*[walk(a) for a in e.args])

    out = [walk(sp.sympify(e)) for e in exprs]
    return out, [(symbol, definition) for definition, symbol in named.items()]


def _inline_products(temps, outputs):
    """Put back the temporaries that are only a product of two names or numbers: they read better inline."""
    keep, table = [], {}
    for name, expr in temps:
        expr = expr.xreplace(table)
        if isinstance(expr, sp.Mul) and len(expr.args) <= 2 and all(a.is_Atom for a in expr.args):
            table[sp.Symbol(name, real=True)] = expr
        else:
            keep.append((name, expr))
    return keep, [sp.sympify(o).xreplace(table) for o in outputs]


def _needed_by(temps, outputs) -> set[str]:
    """Names of the temporaries that ``outputs`` depend on, directly or not."""
    definition = {name: expr for name, expr in temps}
    needed: set[str] = set()
    stack = [s.name for o in outputs for s in sp.sympify(o).free_symbols]
    while stack:
        name = stack.pop()
        if name in definition and name not in needed:
            needed.add(name)
            stack += [s.name for s in definition[name].free_symbols]
    return needed
