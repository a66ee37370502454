"""Stage 1: Lagrange's equations of a train in absolute angles.

``T = sum J theta'^2 / 2``; shafts add ``V = K (theta_a - theta_b)^2 / 2`` and
``R = C (theta_a' - theta_b')^2 / 2``; a mesh adds ``V = k(t) Phi(delta)``
with ``Phi' = f`` and ``R = c g(delta) delta'^2 / 2``, where
``delta = ra theta_a - rb theta_b - E(t)``. The drive torque acts on the
drive inertia and the balancing load torque ``i T_Dm`` on the load inertia.
Lagrange's equations with dissipation,
``d/dt dT/dq' - dT/dq + dV/dq + dR/dq' = Q``, are formed by plain
differentiation and solved for the accelerations.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.physics.mechanics import dynamicsymbols

from gearsym.derive import symbols as S
from gearsym.derive.blocks import Excitation, MeshLaw, mesh_functions
from gearsym.derive.catalogue import Catalogue, catalogue
from gearsym.derive.excitations import TimeEvents, find, physical_excitations
from gearsym.models.train import Train


@dataclass(frozen=True)
class LagrangeEquations:
    """Equations of motion in absolute angles ``theta_i`` (physical units).

    ``accelerations[i]`` is ``theta_i''`` as a function of the angles, the
    rates, the excitation symbols and the parameters.
    """

    train: Train
    catalogue: Catalogue
    angles: tuple[sp.Symbol, ...]
    rates: tuple[sp.Symbol, ...]
    accelerations: tuple[sp.Expr, ...]
    kinetic: sp.Expr
    potential: sp.Expr
    dissipation: sp.Expr
    forces: tuple[sp.Expr, ...]
    laws: tuple[MeshLaw, ...]
    excitations: tuple[Excitation, ...]
    events: tuple[TimeEvents, ...]
    mean_torque: sp.Expr
    ratio: sp.Expr


def mean_drive_torque(cat: Catalogue) -> sp.Expr:
    """``T_Dm``: the given torque, or ``P z_a / omega_m`` under constant power."""
    if cat.train.options.loading == "constant_power":
        return cat.power * cat.train.meshes[0].teeth_a / cat.omega_m
    return cat.torque


def overall_ratio(cat: Catalogue) -> sp.Expr:
    """``i``: the product of ``rb/ra`` over the meshes between drive and load."""
    train = cat.train
    neighbours: dict[str, list[tuple[str, str | None]]] = {i.name: [] for i in train.inertias}
    for s in train.shafts:
        neighbours[s.a].append((s.b, None))
        neighbours[s.b].append((s.a, None))
    for m in train.meshes:
        neighbours[m.a].append((m.b, m.name))
        neighbours[m.b].append((m.a, m.name))
    stack = [(train.drive.inertia, None, ())]
    while stack:
        node, parent, path = stack.pop()
        if node == train.load:
            ratio = sp.S.One
            for mesh in path:
                ms = cat.meshes[mesh]
                ratio *= ms.rb / ms.ra
            return ratio
        for nxt, mesh in neighbours[node]:
            if nxt != parent:
                stack.append((nxt, node, path + ((mesh,) if mesh else ())))
    raise AssertionError("load not reachable; the loader checks connectivity")


def lagrange(train: Train) -> LagrangeEquations:
    """Form and solve Lagrange's equations of ``train`` in absolute angles.

    Examples
    --------
    >>> from gearsym.models import load_train
    >>> eq = lagrange(load_train("neither_shaft"))
    >>> [str(a) for a in eq.angles]
    ['theta_g1', 'theta_g2']
    """
    cat = catalogue(train)
    t = dynamicsymbols._t  # the time of the angle functions; excitations are plain symbols here
    excitations, events = physical_excitations(cat, train.options.profile_harmonics)
    q = {i.name: dynamicsymbols(f"theta_{i.name}") for i in train.inertias}
    qd = {n: v.diff(t) for n, v in q.items()}

    kinetic = sum(sp.Rational(1, 2) * cat.J[n] * qd[n] ** 2 for n in q)
    potential, dissipation = sp.S.Zero, sp.S.Zero
    for s in train.shafts:
        potential += sp.Rational(1, 2) * cat.K[s.name] * (q[s.a] - q[s.b]) ** 2
        dissipation += sp.Rational(1, 2) * cat.C[s.name] * (qd[s.a] - qd[s.b]) ** 2

    laws = []
    opts = train.options
    for m in train.meshes:
        ms = cat.meshes[m.name]
        Phi, f, g = mesh_functions(m.name)
        err, derr = find(excitations, "error", m.name), find(excitations, "error_rate", m.name)
        shape = find(excitations, "stiffness", m.name)
        delta = ms.ra * q[m.a] - ms.rb * q[m.b] - (err.symbol if err else 0)
        delta_rate = ms.ra * qd[m.a] - ms.rb * qd[m.b] - (derr.symbol if derr else 0)
        stiffness = ms.k * (shape.symbol if shape else 1)
        potential += stiffness * Phi(delta)
        dissipation += sp.Rational(1, 2) * ms.c * g(delta) * delta_rate**2
        laws.append(MeshLaw(m.name, delta, f, g, ms.b, opts.backlash_origin, opts.mesh_damping))

    torque = find(excitations, "torque", None)
    mean = mean_drive_torque(cat)
    ratio = overall_ratio(cat)
    forces = {n: sp.S.Zero for n in q}
    forces[train.drive.inertia] += mean + (torque.symbol if torque else 0)
    forces[train.load] -= ratio * mean

    names = list(q)
    accels = [qd[n].diff(t) for n in names]
    eoms = [
        sp.diff(sp.diff(kinetic, qd[n]), t) - sp.diff(kinetic, q[n]) + sp.diff(potential, q[n])
        + sp.diff(dissipation, qd[n]) - forces[n]
        for n in names
    ]
    mass, rhs = sp.linear_eq_to_matrix(eoms, accels)
    solution = mass.LUsolve(rhs)

    angles = {n: S.real(f"theta_{n}") for n in names}
    rates = {n: S.real(f"theta_{n}_d") for n in names}
    plain = {qd[n]: rates[n] for n in names} | {q[n]: angles[n] for n in names}

    def flat(expr):
        return sp.sympify(expr).subs(plain)

    return LagrangeEquations(
        train=train,
        catalogue=cat,
        angles=tuple(angles[n] for n in names),
        rates=tuple(rates[n] for n in names),
        accelerations=tuple(flat(e) for e in solution),
        kinetic=flat(kinetic),
        potential=flat(potential),
        dissipation=flat(dissipation),
        forces=tuple(flat(forces[n]) for n in names),
        laws=tuple(law.mapped(flat) for law in laws),
        excitations=tuple(excitations),
        events=tuple(events),
        mean_torque=mean,
        ratio=ratio,
    )
