"""The dimensionless groups of a train: what each one is, and what it replaces.

The first mesh in train order is the reference. It sets the scales

* mass ``m_e = I_a I_b / (I_a r_b^2 + I_b r_a^2)``;
* stiffness ``k`` (its mean stiffness) and radius ``r_a`` (its drive gear);
* length ``L`` (option ``length_scale``);
* time ``1/omega_ref`` with ``omega_ref = sqrt(k/(c1 m_e))`` (option ``time_scale``).

Each :class:`Group` is defined in physical symbols and eliminates exactly
one physical symbol; its ``solution`` gives that symbol back in groups and
scales. Substituting every solution into the reduced equations must leave
only groups: that is the nondimensionalisation (:mod:`gearsym.derive.nondim`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import sympy as sp

from gearsym.derive import symbols as S
from gearsym.derive.catalogue import Catalogue, MeshSymbols
from gearsym.errors import ModelFileError

MASS = S.positive("m_e")
LENGTH = S.positive("L_ref")
OMEGA = S.positive("omega_ref")
C1 = S.positive("c1")


@dataclass(frozen=True)
class Group:
    """One dimensionless group.

    ``definition`` uses physical symbols and the scale symbols ``m_e``,
    ``L_ref``, ``omega_ref`` and ``c1``; ``solution`` is the eliminated
    physical symbol in groups and scales.
    """

    symbol: sp.Symbol
    definition: sp.Expr
    eliminates: sp.Symbol
    solution: sp.Expr
    text: str
    domain: str  # "positive", "nonnegative", "unit" (0 < v < 1) or "real"
    default_name: str


@dataclass(frozen=True)
class Scales:
    """Reference scales: physical definitions and their forms in groups."""

    c1_physical: sp.Expr
    c1: sp.Expr
    mass_physical: sp.Expr
    length_physical: sp.Expr
    radius: sp.Symbol
    stiffness: sp.Symbol
    length_text: str
    time_text: str
    shaft_gears: tuple[tuple[str, str], ...] = ()

    def shaft_radius_gear(self, shaft: str) -> str:
        """The gear whose radius turns the twist of ``shaft`` into a line-of-action length."""
        return dict(self.shaft_gears)[shaft]

    @property
    def omega(self) -> sp.Expr:
        """``omega_ref`` in the kept symbols: ``sqrt(k/(c1 m_e))``."""
        return sp.sqrt(self.stiffness / (self.c1 * MASS))

    def physical(self) -> dict[sp.Symbol, sp.Expr]:
        """Scale symbols in physical symbols (for the physical-to-dimensionless map)."""
        return {
            C1: self.c1_physical,
            MASS: self.mass_physical,
            LENGTH: self.length_physical,
            OMEGA: sp.sqrt(self.stiffness / (self.c1_physical * self.mass_physical)),
        }


def effective_mass(ms: MeshSymbols, J: dict[str, sp.Symbol]) -> sp.Expr:
    Ia, Ib = J[ms.mesh.a], J[ms.mesh.b]
    return Ia * Ib / (Ia * ms.rb**2 + Ib * ms.ra**2)


class _Builder:
    def __init__(self, cat: Catalogue, renames: dict[str, str]):
        self.cat = cat
        self.renames = dict(renames)
        self.used: set[str] = set()
        self.groups: list[Group] = []
        self.eliminations: dict[sp.Symbol, sp.Expr] = {}

    def add(self, default: str, definition, eliminates, solution, text, domain="real"):
        name = self.renames.get(default, default)
        self.used.add(default)
        kind = {"positive": S.positive, "unit": S.positive, "nonnegative": S.nonnegative}.get(domain, S.real)
        symbol = kind(name)
        sol = solution(symbol) if callable(solution) else solution
        self.groups.append(Group(symbol, definition, eliminates, sol, text, domain, default))
        self.eliminations[eliminates] = sol
        return symbol

    def identity(self, default: str, physical: sp.Symbol, text: str, domain="real"):
        return self.add(default, physical, physical, lambda g: g, text, domain)


def build_groups(cat: Catalogue) -> tuple[tuple[Group, ...], Scales, dict[sp.Symbol, sp.Expr]]:
    """Define every dimensionless group of ``cat.train``.

    Returns the groups, the scales, and the elimination map (every
    eliminated physical symbol to its solution, including the ones no group
    names, such as the second gear inertia).
    """
    train, opts = cat.train, cat.train.options
    B = _Builder(cat, dict(train.names))
    ref = cat.reference
    R, K = ref.ra, ref.k
    W = OMEGA

    # ---- time scale and the reference mesh
    # Some solutions refer to groups defined just below (mu, eps, mu_<mesh>); their symbols are
    # made here with the same name and assumption that B.add gives them, so they are the same symbol.
    mu_sym = S.positive(B.renames.get("mu", "mu"))
    if opts.time_scale == "mesh":
        c1_phys = c1 = sp.S.One
    elif opts.time_scale == "paper":
        c1_phys = c1 = sp.Rational(1, 2)
    elif opts.time_scale == "gear":
        c1_phys = cat.J[ref.mesh.a] / (R**2 * effective_mass(ref, cat.J))
        c1 = 1 / mu_sym
    else:
        c1_phys = c1 = sp.nsimplify(opts.time_scale)

    eps_def = ref.eps if opts.frequency_definition == "paper" else None
    freq_def = cat.omega_m / W if eps_def is None else cat.omega_m / (eps_def**2 * W)
    B.add("omega", freq_def, cat.omega_m,
          (lambda g: g * W) if eps_def is None else (lambda g: g * S.positive(B.renames.get("eps", "eps")) ** 2 * W),
          "mesh frequency over omega_ref" if eps_def is None
          else "Huang's Omega_k = omega_k/(eps omega_ref); the mesh frequency is eps^2 omega", "positive")
    Ia, Ib = cat.J[ref.mesh.a], cat.J[ref.mesh.b]
    B.add("mu", R**2 * MASS / Ia, Ia, lambda g: R**2 * MASS / g,
          f"share r_a^2 m_e/I of gear {ref.mesh.a} (1/2 for equal gears)", "unit")
    i_sym = B.add("i", ref.rb / R, ref.rb, lambda g: g * R, f"tooth ratio rb/ra of mesh {ref.mesh.name}", "positive")
    B.eliminations[Ib] = (i_sym * R) ** 2 * MASS / (1 - mu_sym)
    _mesh_groups(B, ref, "", K, MASS, c1, MASS)

    # ---- the other meshes
    for name, ms in list(cat.meshes.items())[1:]:
        sfx = f"_{name}"
        B.identity(f"rho{sfx}", ms.frequency_ratio, f"mesh frequency of {name} over that of {ref.mesh.name}", "positive")
        lam = B.add(f"lambda{sfx}", ms.ra / R, ms.ra, lambda g: g * R,
                    f"radius of gear {ms.mesh.a} over that of gear {ref.mesh.a}", "positive")
        ij = B.add(f"i{sfx}", ms.rb / ms.ra, ms.rb, lambda g: g * lam * R, f"tooth ratio rb/ra of mesh {name}", "positive")
        me_def = effective_mass(ms, cat.J) / MASS
        mu_j = S.positive(B.renames.get(f"mu{sfx}", f"mu{sfx}"))
        me = B.add(f"me{sfx}", me_def, cat.J[ms.mesh.b],
                   lambda g: (ij * lam * R) ** 2 * g * MASS / (1 - mu_j),
                   f"effective mass of mesh {name} over m_e", "positive")
        B.add(f"mu{sfx}", ms.ra**2 * effective_mass(ms, cat.J) / cat.J[ms.mesh.a], cat.J[ms.mesh.a],
              lambda g: (lam * R) ** 2 * me * MASS / g, f"share r_a^2 m_e/I of gear {ms.mesh.a}", "unit")
        kap = B.add(f"kr{sfx}", ms.k / K, ms.k, lambda g: g * K, f"mean stiffness of mesh {name} over k", "positive")
        _mesh_groups(B, ms, sfx, kap * K, me * MASS, c1, effective_mass(ms, cat.J))

    # ---- shafts and the inertias that are not gears
    gears = train.gears
    order = [i.name for i in train.inertias]
    shaft_gears = []
    for s in train.shafts:
        ends = [n for n in (s.a, s.b) if n in gears]
        gear = min(ends, key=order.index) if ends else _nearest_gear(train, min((s.a, s.b), key=order.index))
        shaft_gears.append((s.name, gear))
        rs, Ig = cat.radius(gear), cat.J[gear]
        Ks, Cs = cat.K[s.name], cat.C[s.name]
        B.add(f"k{s.name}", Ks / (K * rs**2), Ks, lambda g: g * K * rs**2,
              f"stiffness of shaft {s.name} over k*r^2 (r of gear {gear})", "positive")
        if opts.shaft_damping == "physical":
            B.add(f"zeta_{s.name}", Cs / (2 * sp.sqrt(C1 * Ks * Ig)), Cs, lambda g: 2 * g * sp.sqrt(c1 * Ks * Ig),
                  f"damping ratio C/(2 sqrt(c1 K I)) of shaft {s.name} with gear {gear}", "nonnegative")
        else:
            B.add(f"zeta_{s.name}", Cs * W / (2 * K * rs**2), Cs, lambda g: 2 * g * K * rs**2 / W,
                  f"shaft {s.name} damping as a fraction, 2 zeta Theta' in the dimensionless force", "nonnegative")
    for inertia in train.inertias:
        if inertia.name in gears:
            continue
        gear = _nearest_gear(train, inertia.name)
        B.add(f"I_{inertia.name}", cat.J[inertia.name] / cat.J[gear], cat.J[inertia.name],
              lambda g: g * cat.J[gear], f"inertia {inertia.name} over that of gear {gear}", "positive")

    # ---- torques
    if opts.loading == "constant_power":
        z = train.meshes[0].teeth_a
        B.add("Fm", cat.power * z / (W * R * K * LENGTH), cat.power, lambda g: g * W * R * K * LENGTH / z,
              "mean mesh force at omega = 1 under constant power (it scales as 1/omega)", "positive")
    else:
        B.add("Fm", cat.torque / (R * K * LENGTH), cat.torque, lambda g: g * R * K * LENGTH,
              "mean mesh force T_D/(r_a k L)", "positive")
    if cat.fluctuation:
        B.identity("rho_p", cat.fluctuation_ratio, "drive-torque fluctuation frequency over the mesh frequency", "positive")
        for h, amp, ph in cat.fluctuation:
            B.add(f"Fp{h.order}", MASS * R * amp / (Ia * K * LENGTH), amp, lambda g: g * Ia * K * LENGTH / (MASS * R),
                  f"torque fluctuation {h.order} as a mesh force m_e r_a T_p/(I_a k L)")
            B.identity(f"phi_p{h.order}", ph, f"phase of torque fluctuation {h.order}")

    unknown = sorted(set(B.renames) - B.used)
    if unknown:
        raise ModelFileError([f"names.{u}: no group of this train has that default name "
                              f"(defaults: {', '.join(g.default_name for g in B.groups)})" for u in unknown],
                             source=train.source)
    _check_clashes(cat, B.groups, train.source)

    if opts.length_scale == "static_deflection":
        length = cat.torque / (R * K)
        length_text = "static deflection T_D/(r_a k)"
    elif opts.length_scale == "half_backlash":
        length = ref.b
        length_text = "half-backlash b"
    else:
        length = sp.nsimplify(opts.length_scale)
        length_text = f"{opts.length_scale} m"
    scales = Scales(c1_phys, c1, effective_mass(ref, cat.J), length, R, K, length_text,
                    f"time_scale = {opts.time_scale}: c1 = {c1}", tuple(shaft_gears))
    return tuple(B.groups), scales, B.eliminations


def _mesh_groups(B: _Builder, ms: MeshSymbols, sfx: str, k_expr, m_expr, c1, m_def) -> None:
    """Damping, backlash, stiffness terms, error and profile groups of one mesh.

    ``k_expr`` and ``m_expr`` are its stiffness and effective mass in groups
    and scales; ``m_def`` its effective mass in the group definitions.
    """
    opts = B.cat.train.options
    name = ms.mesh.name
    B.add(f"zeta{sfx}", ms.c / (2 * sp.sqrt(C1 * m_def * ms.k)), ms.c, lambda g: 2 * g * sp.sqrt(c1 * m_expr * k_expr),
          f"damping ratio c/(2 sqrt(c1 m_e k)) of mesh {name}", "nonnegative")
    reference = sfx == ""
    if reference and opts.length_scale == "half_backlash":
        B.eliminations[ms.b] = LENGTH
    else:
        half = opts.backlash_eta == "half"
        B.add(f"eta{sfx}", (1 if half else 2) * ms.b / LENGTH, ms.b,
              (lambda g: g * LENGTH) if half else (lambda g: g * LENGTH / 2),
              f"{'half-' if half else 'total '}backlash of mesh {name} over L", "nonnegative")
    pair = ms.mesh.stiffness.form == "pair_sum"
    for h, amp in ms.stiffness_terms:
        letter = "a" if h.kind == "cos" else "b"
        if pair:
            B.add(f"g{letter}{h.order}{sfx}", amp / ms.k, amp, lambda g: g * k_expr,
                  f"pair-stiffness {h.kind} term {h.order} of mesh {name} over k_m")
        else:
            B.identity(f"k{letter}{h.order}{sfx}", amp, f"stiffness {h.kind} term {h.order} of mesh {name}")
    if ms.eps is not None:
        B.identity(f"eps{sfx}", ms.eps, f"contact ratio of mesh {name}", "positive")
    if ms.error_ratio is not None:
        B.identity(f"rho_e{sfx}", ms.error_ratio, f"error frequency over the mesh frequency of {name}", "positive")
    for h, amp, ph in ms.error_terms:
        B.add(f"e{h.order}{sfx}", amp / LENGTH, amp, lambda g: g * LENGTH, f"error amplitude {h.order} of mesh {name} over L")
        B.identity(f"phi_e{h.order}{sfx}", ph, f"error phase {h.order} of mesh {name}")
    if ms.profile_mean is not None:
        B.add(f"dm{sfx}", ms.profile_mean / LENGTH, ms.profile_mean, lambda g: g * LENGTH,
              f"mean profile deviation of mesh {name} over L")
        for h, amp in ms.profile_terms:
            letter = "a" if h.kind == "cos" else "b"
            B.add(f"d{letter}{h.order}{sfx}", amp / LENGTH, amp, lambda g: g * LENGTH,
                  f"profile-deviation {h.kind} term {h.order} of mesh {name} over L")


def _nearest_gear(train, start: str) -> str:
    """The gear nearest to ``start`` along the train (upstream first on ties)."""
    gears = train.gears
    order = [i.name for i in train.inertias]
    adjacency = {n: [] for n in order}
    for el in (*train.shafts, *train.meshes):
        adjacency[el.a].append(el.b)
        adjacency[el.b].append(el.a)
    seen, queue = {start}, deque([start])
    while queue:
        node = queue.popleft()
        if node in gears:
            return node
        for nxt in sorted(adjacency[node], key=order.index):
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    raise AssertionError("every train has a mesh; the loader checks it")


def _check_clashes(cat: Catalogue, groups, source: str) -> None:
    physical = {s.name: s for s in cat.values}
    problems = []
    names = [g.symbol.name for g in groups]
    for dup in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"the dimensionless name {dup!r} is given to more than one group")
    for g in groups:
        same = physical.get(g.symbol.name)
        if same is not None and g.definition != same:
            problems.append(f"the group name {g.symbol.name!r} is also a physical symbol with another meaning; "
                            "rename one of them")
    if problems:
        raise ModelFileError(problems, source=source)
