"""The value objects of a gear train, as a model file describes it.

A :class:`Train` is what :func:`gearsym.models.load_train` returns: plain,
frozen and validated. Every physical quantity is a :class:`Quantity`, which
pairs the symbol used in the derived equations with its value in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from gearsym.models.options import Options


@dataclass(frozen=True)
class Quantity:
    """A named physical quantity: the symbol of the equations and its SI value."""

    symbol: str
    value: float


@dataclass(frozen=True)
class Inertia:
    """A rigid rotating body with polar moment of inertia ``J`` [kg m^2]."""

    name: str
    J: Quantity


@dataclass(frozen=True)
class Shaft:
    """A torsional spring ``K`` [N m/rad] and damper ``C`` [N m s/rad] from ``a`` to ``b``.

    ``b is None`` is a support: a spring and damper from ``a`` to the ground
    (a planetary member held elastically). ``preload`` is a static twist
    ``phi0`` [rad] of the shaft: its spring is ``K (theta_a - theta_b - phi0)``,
    the locked-in torque of a closed loop.
    """

    name: str
    a: str
    b: str | None
    K: Quantity
    C: Quantity
    preload: Quantity | None = None


PHASE_LIMIT = 1e6
"""Largest phase (radians, in magnitude) of a gear train's stiffness, error or torque term. The generated code
adds it in doubles to the angle it shifts; beyond about 1e15 that angle is swallowed whole (a phase of 1e20
made the forcing a constant), and up to 1e6 the sum loses at most 1e-10 rad."""
PHASE_PROBLEM = (f"must be at most {PHASE_LIMIT:g} radians in magnitude: added in doubles to the angle it "
                 "shifts, a larger phase loses that angle; give it modulo 2 pi")


@dataclass(frozen=True)
class Harmonic:
    """One Fourier term ``amplitude * cos(order*phi + phase)`` (kind "cos") or ``sin`` (kind "sin").

    A stiffness or profile term without a phase in its file has ``phase = None``
    (no phase symbol); an error or torque term always has one (0 by default).
    """

    order: int
    kind: str
    amplitude: Quantity
    phase: Quantity | None = None


@dataclass(frozen=True)
class Stiffness:
    """Mesh stiffness.

    ``form == "harmonic"``: ``k(t) = mean*(1 + sum terms)`` with dimensionless
    term amplitudes. ``form == "pair_sum"``: one tooth pair's stiffness
    ``mean + sum terms`` [N/m] over its engagement, summed over the pairs in
    contact (models.md section 3).
    """

    form: str
    mean: Quantity
    terms: tuple[Harmonic, ...] = ()

    def sign_problem(self, contact_ratio: Quantity | None = None) -> str | None:
        """Why this stiffness is not positive over the whole mesh period (``None`` if it is).

        The minimum of ``k(t)/k_mean`` over one period, exact for one harmonic
        order and by dense sampling and refinement otherwise
        (:func:`gearsym.models.stiffness.stiffness_minimum`); a pair-summed
        stiffness needs its ``contact_ratio``.

        Examples
        --------
        >>> k = Stiffness("harmonic", Quantity("k_m", 1e8), (Harmonic(1, "sin", Quantity("kb1_m", 5.0)),))
        >>> k.sign_problem()
        'k(t) falls to -4 times its mean at mesh phase 4.71239 rad (0.75 of a mesh period); a mesh stiffness \
must stay positive over the whole period (smaller term amplitudes)'
        """
        import math

        from gearsym.models.stiffness import stiffness_minimum

        if self.form == "harmonic" and not self.terms:
            return None
        from gearsym.models.stiffness import phased_terms

        scale = self.mean.value if self.form == "pair_sum" else 1.0
        terms = phased_terms([(h.order, h.kind, h.amplitude.value / scale, h.phase.value if h.phase else None)
                              for h in self.terms])
        low, phase = stiffness_minimum(self.form, terms, contact_ratio.value if contact_ratio else None)
        if low > 0:
            return None
        what = "the pair-summed stiffness falls to" if self.form == "pair_sum" else "k(t) falls to"
        return (f"{what} {low:.6g} times its mean at mesh phase {phase:.6g} rad ({phase / (2 * math.pi):.6g} of a "
                "mesh period); a mesh stiffness must stay positive over the whole period (smaller term amplitudes)")


@dataclass(frozen=True)
class ErrorExcitation:
    """Transmission error ``e(t) = sum_r e_r cos(r*omega_e*t + phi_r)`` [m].

    ``ratio`` is ``omega_e/omega_m`` when ``frequency == "ratio"``.
    """

    frequency: str
    terms: tuple[Harmonic, ...]
    ratio: Quantity | None = None


@dataclass(frozen=True)
class Profile:
    """One tooth pair's profile deviation ``d(s) = mean + sum terms`` [m], pair-summed into D(t)."""

    mean: Quantity
    terms: tuple[Harmonic, ...]


MESH_KINDS = ("pair", "sun_planet", "ring_planet")


@dataclass(frozen=True)
class Mesh:
    """A gear pair: gear ``a`` (drive side, base radius ``ra``) against gear ``b`` (``rb``).

    ``kind`` is ``"pair"`` for a mesh of a model file's ``[meshes]``: each gear's
    angle is measured in its own sense of rotation, so the deflection is
    ``ra theta_a - rb theta_b``. The meshes of a ``[[planetary]]`` block are
    ``"sun_planet"`` (``a`` the sun, ``b`` a planet) and ``"ring_planet"``
    (``a`` the ring, ``b`` a planet): every member of the block turns in one
    common sense and the deflection is measured in the carrier's frame
    (:meth:`deflection_terms`). A fixed member is ``None`` (no angle).
    ``internal`` marks a pair whose gear ``b`` is an internal (ring) gear, so
    ``a`` and ``b`` turn the same way (the sense check of closed loops).
    ``gate`` overrides the ``mesh_damping`` option for this mesh. ``delay`` is
    the fraction of a mesh period by which every excitation of this mesh lags
    (a planetary's mesh phasing); ``family`` names the template of a planetary
    block's meshes, whose shared quantities get one group, ``block`` the block,
    and ``overrides`` the keys this mesh sets for itself.
    """

    name: str
    a: str
    b: str
    ra: Quantity
    rb: Quantity
    stiffness: Stiffness
    damping: Quantity
    backlash: Quantity
    error: ErrorExcitation | None = None
    profile: Profile | None = None
    contact_ratio: Quantity | None = None
    frequency_ratio: Quantity | None = None
    teeth_a: int | None = None
    teeth_b: int | None = None
    kind: str = "pair"
    carrier: str | None = None
    internal: bool = False
    gate: str | None = None
    delay: Fraction = Fraction(0)
    family: str | None = None
    block: str | None = None
    overrides: frozenset = frozenset()

    @property
    def members(self) -> tuple[str, ...]:
        """The inertias whose angles enter the deflection (fixed members left out)."""
        return tuple(n for n in (self.a, self.b, self.carrier) if n is not None)

    def deflection_terms(self, ra, rb) -> list[tuple[str, Any]]:
        """``[(inertia, coefficient)]`` of the deflection ``sum coefficient*theta`` (before the error).

        ``ra`` and ``rb`` may be numbers or symbols. A pair: ``ra theta_a - rb theta_b``.
        A sun-planet mesh: ``ra (theta_a - theta_c) + rb (theta_b - theta_c)``; a
        ring-planet mesh: ``ra (theta_a - theta_c) - rb (theta_b - theta_c)`` (Lin &
        Parker 1999's ``u_s + u_n - u_c cos(alpha_s)`` and ``u_r - u_n - u_c cos(alpha_r)``
        with ``u = r theta`` and the involute ``r_c cos(alpha) = ra +- rb``).
        """
        if self.kind == "pair":
            out = [(self.a, ra), (self.b, -rb)]
        elif self.kind == "sun_planet":
            out = [(self.a, ra), (self.b, rb), (self.carrier, -(ra + rb))]
        else:
            out = [(self.a, ra), (self.b, -rb), (self.carrier, -(ra - rb))]
        return [(n, c) for n, c in out if n is not None]


@dataclass(frozen=True)
class Drive:
    """Drive torque on ``inertia``: a mean part (``torque`` or ``power``) and a fluctuation.

    The fluctuation is ``sum_r T_pr cos(r*omega_p*t + phi_pr)`` with
    ``omega_p = rho_p*omega_m``. ``torque`` and ``power`` both ``None``: no
    mean drive torque (the file's ``torque = 0``, a closed loop whose losses
    are not modelled).
    """

    inertia: str
    torque: Quantity | None
    power: Quantity | None
    fluctuation: tuple[Harmonic, ...] = ()
    fluctuation_ratio: Quantity | None = None


@dataclass(frozen=True)
class Load:
    """A load inertia and its share of the drive's mean power (1 for a single load)."""

    inertia: str
    share: Quantity | None = None


@dataclass(frozen=True)
class Loop:
    """One closed loop of the train: the element that closes it and the loop's meshes.

    Around a loop the gear ratios multiply to one: ``prod (ra_m/rb_m)**sign_m = 1``
    over ``meshes`` (``(mesh, sign)``). The derivation imposes it exactly by
    writing the base radius ``rb`` of ``dependent`` (a mesh of the loop, or
    ``None`` for a loop of shafts only) through the others.
    """

    chord: str
    elements: tuple[str, ...]
    meshes: tuple[tuple[str, int], ...]
    dependent: str | None


@dataclass(frozen=True)
class Planetary:
    """What a ``[[planetary]]`` block expanded into, kept for reports and checks."""

    name: str
    members: tuple[tuple[str, str], ...]   # (role, inertia name) of the sun, ring, carrier; a fixed one is absent
    held: str                              # the role held still: the fixed member or the supported one
    support: str | None                    # the support shaft's name, if the held member is on a spring
    input: str
    output: str
    planets: tuple[str, ...]
    angles: tuple[Fraction, ...]           # degrees, exact from their decimals
    teeth: tuple[int, int, int]            # sun, ring, planet
    radii: tuple[tuple[str, float], ...]   # base radii of sun, ring, planet and the carrier radius
    phases: tuple[tuple[str, Fraction], ...] = ()   # mesh -> fraction of a mesh period

    def member(self, role: str) -> str | None:
        return dict(self.members).get(role)


@dataclass(frozen=True)
class Train:
    """A validated gear train: inertias joined by shafts and meshes, with torques.

    Elements are stored in train order, from the drive to the load. The
    load torque ``T_L = i * T_Dm`` (``i`` the overall ratio) acts on
    ``load``, so steady operation balances the mean load.
    """

    name: str
    title: str
    inertias: tuple[Inertia, ...]
    shafts: tuple[Shaft, ...]
    meshes: tuple[Mesh, ...]
    drive: Drive
    loads: tuple[Load, ...]
    mesh_frequency: Quantity
    options: Options
    names: tuple[tuple[str, str], ...] = ()
    source: str = ""
    content_hash: str = field(default="", compare=False)
    loops: tuple[Loop, ...] = ()
    planetaries: tuple[Planetary, ...] = ()
    rpm_of: str = ""
    """``operating.rpm_of``: the member whose shaft speed a frequency in rpm is of (empty: not named)."""
    rpm_ratio: float | None = None
    """That member's speed per unit of the first mesh's frequency (rad/s per rad/s), from the teeth."""

    def inertia(self, name: str) -> Inertia:
        return next(i for i in self.inertias if i.name == name)

    @property
    def load(self) -> str | None:
        """The first load inertia (``None`` for a train with no load, such as a back-to-back rig)."""
        return self.loads[0].inertia if self.loads else None

    @property
    def gears(self) -> dict[str, tuple[Mesh, str]]:
        """Map each gear inertia to its first mesh in train order and its side (``"a"`` or ``"b"``).

        A gear in several meshes (an idler, a compound gear, a planet) is mapped
        to the first of them; its radius there is the one that scales its shafts.
        """
        out: dict[str, tuple[Mesh, str]] = {}
        for mesh in self.meshes:
            for side, gear in (("a", mesh.a), ("b", mesh.b)):
                if gear is not None:
                    out.setdefault(gear, (mesh, side))
        return out

    @property
    def forced(self) -> bool:
        """Whether the equations depend on time, read from the file alone (no derivation).

        A train is forced when a mesh has a time-varying stiffness (harmonic
        terms, or the pair-summed form), a transmission error with terms or
        a profile deviation, or when the drive torque fluctuates: exactly the
        excitations the derivation makes (:mod:`gearsym.derive.excitations`),
        so this is ``DerivedModel.period is not None`` known before deriving.
        """
        for mesh in self.meshes:
            st = mesh.stiffness
            if st.form == "pair_sum" or st.terms:
                return True
            if (mesh.error is not None and mesh.error.terms) or mesh.profile is not None:
                return True
        return bool(self.drive.fluctuation)

    def unforced_problem(self) -> str | None:
        """Why a periodic analysis cannot run on this train (``None`` when it is :attr:`forced`)."""
        if self.forced:
            return None
        return (f"{self.name} has no forcing period: its mesh stiffness is constant and it has no transmission "
                "error, profile deviation or torque fluctuation, so its equations do not depend on time; "
                "periodic solutions need a forced model (simulate it instead)")

    def radius(self, gear: str) -> Quantity:
        mesh, side = self.gears[gear]
        return mesh.ra if side == "a" else mesh.rb
