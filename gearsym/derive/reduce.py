"""Stage 2: rigid-body reduction to relative coordinates.

A free train has a zero-frequency rotation mode. The reduced coordinates are
one per mesh, ``x = ra theta_a - rb theta_b``, and one per shaft,
``Theta = theta_upstream - theta_downstream``. Their accelerations follow
exactly by differentiating the definitions and substituting the
accelerations of stage 1; every angle is then written as the drive angle
plus relative coordinates, and the drive angle must cancel. No torque
balance is assumed for that: if an absolute angle survived, the reduction
would fail loudly.
"""

from __future__ import annotations

import sympy as sp
from sympy.core.function import AppliedUndef

from gearsym.derive import symbols as S
from gearsym.derive.equations import Coordinate, SecondOrder
from gearsym.derive.lagrange import LagrangeEquations
from gearsym.errors import DerivationError


def tidy(expr: sp.Expr) -> sp.Expr:
    """Expand, including inside the placeholder functions, so equal terms meet and cancel."""
    expr = expr.replace(lambda e: isinstance(e, AppliedUndef), lambda e: e.func(*[sp.expand(a) for a in e.args]))
    return sp.expand(expr)


def reduce_rigid_body(lag: LagrangeEquations) -> SecondOrder:
    """Rewrite the equations of ``lag`` in relative coordinates, drive to load.

    Examples
    --------
    >>> from gearsym.models import load_train
    >>> from gearsym.derive.lagrange import lagrange
    >>> red = reduce_rigid_body(lagrange(load_train("one_shaft")))
    >>> [str(c.symbol) for c in red.coordinates]
    ['x_m', 'Theta_s2']
    """
    train, cat = lag.train, lag.catalogue
    index = {i.name: k for k, i in enumerate(train.inertias)}
    theta = dict(zip(index, lag.angles))
    theta_d = dict(zip(index, lag.rates))

    coords: list[Coordinate] = []
    definitions: list[sp.Expr] = []
    for m in train.meshes:
        ms = cat.meshes[m.name]
        x, xd = S.coordinate(f"x_{m.name}")
        coords.append(Coordinate(x, xd, "mesh", m.name,
                                 f"mesh {m.name}: {ms.ra}*theta_{m.a} - {ms.rb}*theta_{m.b}"))
        definitions.append(ms.ra * theta[m.a] - ms.rb * theta[m.b])
    for s in train.shafts:
        up, down = sorted((s.a, s.b), key=index.get)
        th, thd = S.coordinate(f"Theta_{s.name}")
        coords.append(Coordinate(th, thd, "shaft", s.name, f"shaft {s.name}: theta_{up} - theta_{down}"))
        definitions.append(theta[up] - theta[down])

    # Every angle as the drive angle plus relative coordinates, walking the tree.
    drive = train.drive.inertia
    angle_of = {drive: theta[drive]}
    pending = list(zip(coords, definitions))
    while pending:
        progress = []
        for coord, definition in pending:
            unknown = [n for n in index if definition.has(theta[n]) and n not in angle_of]
            if len(unknown) == 1:
                target = theta[unknown[0]]
                known = definition.subs({theta[n]: angle_of[n] for n in angle_of})
                angle_of[unknown[0]] = sp.solve(sp.Eq(known, coord.symbol), target)[0]
                progress.append((coord, definition))
        if not progress:
            raise DerivationError("cannot express every angle through relative coordinates")
        pending = [p for p in pending if p not in progress]

    positions = {theta[n]: angle_of[n] for n in index}
    rate_map = {c.symbol: c.rate for c in coords} | {theta[drive]: theta_d[drive]}
    velocities = {theta_d[n]: angle_of[n].subs(rate_map, simultaneous=True) for n in index}
    accel = dict(zip(lag.angles, lag.accelerations))

    accelerations = []
    for coord, definition in zip(coords, definitions):
        expr = sum(definition.coeff(a) * accel[a] for a in lag.angles)
        expr = tidy(expr.subs(velocities, simultaneous=True).subs(positions, simultaneous=True))
        if expr.has(theta[drive]) or expr.has(theta_d[drive]):
            raise DerivationError(
                f"the reduced equation of {coord.symbol} still holds the absolute drive angle; "
                "the train is not reducible to relative coordinates"
            )
        accelerations.append(expr)

    laws = tuple(law.mapped(lambda e: tidy(e.subs(positions, simultaneous=True))) for law in lag.laws)
    return SecondOrder(
        name=train.name,
        time=S.TIME,
        coordinates=tuple(coords),
        accelerations=tuple(accelerations),
        laws=laws,
        excitations=lag.excitations,
        events=lag.events,
        dimensional=True,
    )
