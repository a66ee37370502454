"""The physical symbols of a train and their values, gathered once.

:func:`catalogue` walks a :class:`~gearsym.models.train.Train` and gives
each quantity its sympy symbol (with the right sign assumption) and SI
value. Every derivation stage looks symbols up here, so the same name
always means the same symbol.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from gearsym.derive import symbols as S
from gearsym.models.train import Harmonic, Mesh, Quantity, Train


@dataclass
class MeshSymbols:
    """Symbols of one mesh."""

    mesh: Mesh
    ra: sp.Symbol
    rb: sp.Symbol
    k: sp.Symbol
    c: sp.Symbol
    b: sp.Symbol
    stiffness_terms: list[tuple[Harmonic, sp.Symbol]]
    error_terms: list[tuple[Harmonic, sp.Symbol, sp.Symbol]]
    error_ratio: sp.Symbol | None
    profile_mean: sp.Symbol | None
    profile_terms: list[tuple[Harmonic, sp.Symbol]]
    eps: sp.Symbol | None
    frequency_ratio: sp.Symbol | None


@dataclass
class Catalogue:
    """Every physical symbol of a train, with its value."""

    train: Train
    J: dict[str, sp.Symbol]
    K: dict[str, sp.Symbol]
    C: dict[str, sp.Symbol]
    meshes: dict[str, MeshSymbols]
    torque: sp.Symbol | None
    power: sp.Symbol | None
    fluctuation: list[tuple[Harmonic, sp.Symbol, sp.Symbol]]
    fluctuation_ratio: sp.Symbol | None
    omega_m: sp.Symbol
    values: dict[sp.Symbol, float] = field(default_factory=dict)

    @property
    def reference(self) -> MeshSymbols:
        """The first mesh in train order: it sets the scales."""
        return self.meshes[self.train.meshes[0].name]

    def radius(self, gear: str) -> sp.Symbol:
        mesh, side = self.train.gears[gear]
        ms = self.meshes[mesh.name]
        return ms.ra if side == "a" else ms.rb


def catalogue(train: Train) -> Catalogue:
    """Build the :class:`Catalogue` of ``train``."""
    values: dict[sp.Symbol, float] = {}

    def sym(q: Quantity | None, kind: str = "real") -> sp.Symbol | None:
        if q is None:
            return None
        s = S.of(q, kind)
        values[s] = q.value
        return s

    J = {i.name: sym(i.J, "positive") for i in train.inertias}
    K = {s.name: sym(s.K, "positive") for s in train.shafts}
    C = {s.name: sym(s.C, "nonnegative") for s in train.shafts}
    meshes = {}
    for m in train.meshes:
        meshes[m.name] = MeshSymbols(
            mesh=m,
            ra=sym(m.ra, "positive"),
            rb=sym(m.rb, "positive"),
            k=sym(m.stiffness.mean, "positive"),
            c=sym(m.damping, "nonnegative"),
            b=sym(m.backlash, "nonnegative"),
            stiffness_terms=[(t, sym(t.amplitude)) for t in m.stiffness.terms],
            error_terms=[(t, sym(t.amplitude), sym(t.phase)) for t in (m.error.terms if m.error else ())],
            error_ratio=sym(m.error.ratio, "positive") if m.error else None,
            profile_mean=sym(m.profile.mean) if m.profile else None,
            profile_terms=[(t, sym(t.amplitude)) for t in (m.profile.terms if m.profile else ())],
            eps=sym(m.contact_ratio, "positive"),
            frequency_ratio=sym(m.frequency_ratio, "positive"),
        )
    d = train.drive
    return Catalogue(
        train=train,
        J=J,
        K=K,
        C=C,
        meshes=meshes,
        torque=sym(d.torque, "positive"),
        power=sym(d.power, "positive"),
        fluctuation=[(t, sym(t.amplitude), sym(t.phase)) for t in d.fluctuation],
        fluctuation_ratio=sym(d.fluctuation_ratio, "positive"),
        omega_m=sym(train.mesh_frequency, "positive"),
        values=values,
    )
