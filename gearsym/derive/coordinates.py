"""Which relative coordinates a train keeps, and how the others follow from them.

Every shaft and every mesh defines a relative coordinate, a linear form in
the absolute angles: a mesh ``sum coefficient*theta`` (``ra theta_a -
rb theta_b`` for a pair), a shaft ``theta_up - theta_down`` (a support, a
shaft to the ground, ``theta_a``). A train of ``n`` inertias that turns as
one rigid mechanism has ``n - 1`` independent ones. In an open chain (a tree)
every element's coordinate is independent. A closed loop, or a planetary
set, has more elements than that: some coordinates are linear combinations
of others.

**The rule.** The coordinates are taken in order, mesh coordinates first,
then shafts, each group in train order (drive to load), and a coordinate is
kept when it is linearly independent of those kept before it. The test is a
rank test on the exact map from the absolute angles: every coefficient at
the model file's values as an exact rational number (each double is a
rational), so no rounding decides it. A dependent coordinate is then written
as an exact combination of the kept ones, solved symbolically and checked
identically (every column, after ``cancel``): the mesh deflections that the
switching surfaces and the backlash law need come from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from gearsym.derive import symbols as S
from gearsym.derive.catalogue import Catalogue
from gearsym.errors import DerivationError


@dataclass(frozen=True)
class ElementRow:
    """The relative coordinate of one element: ``sum form[inertia] * theta_inertia``."""

    kind: str  # "mesh" or "shaft"
    element: str
    form: dict[str, sp.Expr]
    text: str

    @property
    def name(self) -> str:
        return f"x_{self.element}" if self.kind == "mesh" else f"Theta_{self.element}"


@dataclass(frozen=True)
class CoordinatePlan:
    """The coordinates of a train: all rows, the kept ones, the dependent ones with their combinations.

    ``combinations[i]`` gives dependent row ``i`` as ``{kept row index: coefficient}``.
    ``tree`` is true when every row is kept (an open chain).
    """

    rows: tuple[ElementRow, ...]
    kept: tuple[int, ...]
    combinations: dict[int, dict[int, sp.Expr]]
    tree: bool

    @property
    def dependent(self) -> tuple[int, ...]:
        return tuple(i for i in range(len(self.rows)) if i not in self.kept)


def element_rows(cat: Catalogue) -> list[ElementRow]:
    """Every element's coordinate as a linear form in the angles, meshes first, then shafts, in train order."""
    train = cat.train
    index = {i.name: k for k, i in enumerate(train.inertias)}
    rows = []
    for m in train.meshes:
        ms = cat.meshes[m.name]
        if m.kind == "pair":
            rb = ms.rb if isinstance(ms.rb, sp.Symbol) else f"({ms.rb})"
            text = f"mesh {m.name}: {ms.ra}*theta_{m.a} - {rb}*theta_{m.b}"
        else:
            text = f"mesh {m.name}: {sp.Add(*[c * sp.Symbol(f'theta_{n}') for n, c in ms.deflection])}"
        rows.append(ElementRow("mesh", m.name, dict(ms.deflection), text))
    for s in train.shafts:
        if s.b is None:
            rows.append(ElementRow("shaft", s.name, {s.a: sp.S.One}, f"support {s.name}: theta_{s.a}"))
            continue
        up, down = sorted((s.a, s.b), key=index.get)
        rows.append(ElementRow("shaft", s.name, {up: sp.S.One, down: -sp.S.One},
                               f"shaft {s.name}: theta_{up} - theta_{down}"))
    return rows


def _exact(expr: sp.Expr, values: dict[sp.Symbol, Fraction]) -> Fraction:
    value = sp.sympify(expr).xreplace({k: sp.Rational(v.numerator, v.denominator) for k, v in values.items()})
    if not value.is_Rational:
        raise DerivationError(f"the coefficient {expr} of a coordinate is not a rational number at the file's values")
    return Fraction(int(value.p), int(value.q))


def coordinate_plan(cat: Catalogue) -> CoordinatePlan:
    """Choose the independent coordinates of ``cat.train`` by the rule of this module."""
    rows = element_rows(cat)
    names = [i.name for i in cat.train.inertias]
    # an open chain of pair meshes and shafts between two inertias; a planetary set's meshes (their carrier, a held
    # member) and a support are never one, even with one planet, where the rows are as many as a chain's
    chain = all(m.kind == "pair" for m in cat.train.meshes) and all(s.b is not None for s in cat.train.shafts)
    if chain and len(rows) == len(names) - 1:
        return CoordinatePlan(tuple(rows), tuple(range(len(rows))), {}, True)
    values = {k: Fraction(v) for k, v in cat.values.items()}
    basis: list[tuple[str, dict[str, Fraction]]] = []   # (pivot inertia, reduced row)
    kept, pivots = [], []
    for i, row in enumerate(rows):
        vec = {n: _exact(c, values) for n, c in row.form.items()}
        vec = {n: c for n, c in vec.items() if c != 0}
        for pivot, b in basis:
            if vec.get(pivot):
                factor = vec[pivot] / b[pivot]
                for n, c in b.items():
                    vec[n] = vec.get(n, Fraction(0)) - factor * c
                vec = {n: c for n, c in vec.items() if c != 0}
        if vec:
            pivot = min(vec, key=names.index)
            basis.append((pivot, vec))
            kept.append(i)
            pivots.append(pivot)
    if len(kept) != len(names) - 1:
        raise DerivationError(f"the train has {len(names) - len(kept)} independent rigid rotations, not one; "
                              "it cannot be reduced to relative coordinates")
    combinations = {}
    K = sp.Matrix([[rows[k].form.get(p, 0) for p in pivots] for k in kept])
    for i in range(len(rows)):
        if i in kept:
            continue
        target = sp.Matrix([rows[i].form.get(p, 0) for p in pivots])
        c = [sp.cancel(x) for x in K.T.LUsolve(target)]
        for n in names:
            residue = sp.cancel(sum(ck * rows[k].form.get(n, 0) for ck, k in zip(c, kept)) - rows[i].form.get(n, 0))
            if residue != 0:
                raise DerivationError(f"the coordinate of {rows[i].element} is not an exact combination of the "
                                      f"kept ones (residue {residue} at theta_{n})")
        combinations[i] = {k: ck for k, ck in zip(kept, c) if ck != 0}
    return CoordinatePlan(tuple(rows), tuple(kept), combinations, False)


def angle_forms(cat: Catalogue, plan: CoordinatePlan) -> dict[str, dict[sp.Symbol, sp.Expr]]:
    """Every angle as a linear form in the drive angle and the kept coordinates (``theta = u theta_D + P q``).

    The kept coordinates and the drive angle determine every angle: the
    square system of the kept rows in the other angles is solved
    symbolically, each coefficient simplified by ``cancel``. The coefficient
    of the drive angle is the speed of that inertia in the rigid rotation.
    """
    names = [i.name for i in cat.train.inertias]
    drive = cat.train.drive.inertia
    theta = {n: S.real(f"theta_{n}") for n in names}
    others = [n for n in names if n != drive]
    kept = [plan.rows[k] for k in plan.kept]
    q = [S.coordinate(row.name)[0] for row in kept]
    A = sp.Matrix([[row.form.get(n, 0) for n in others] for row in kept])
    rhs = sp.Matrix([qk - row.form.get(drive, 0) * theta[drive] for qk, row in zip(q, kept)])
    try:
        solution = A.LUsolve(rhs)
    except ValueError:      # singular: the drive is held still in the rigid rotation (the loader refuses that)
        raise DerivationError(f"the drive inertia {drive!r} does not turn in the train's rigid rotation") from None
    out = {drive: {theta[drive]: sp.S.One}}
    for n, expr in zip(others, solution):
        expr = sp.expand(expr)
        form = {}
        for sym in [theta[drive], *q]:
            coeff = sp.cancel(expr.coeff(sym))
            if coeff != 0:
                form[sym] = coeff
        out[n] = form
    return out


def load_ratios(cat: Catalogue, plan: CoordinatePlan) -> dict[str, sp.Expr]:
    """``i_j = omega_drive / omega_load_j`` for every load, from the rigid rotation (non-tree trains)."""
    forms = angle_forms(cat, plan)
    drive = S.real(f"theta_{cat.train.drive.inertia}")
    return {ld.inertia: sp.cancel(1 / forms[ld.inertia][drive]) for ld in cat.train.loads}
