"""A ``[[planetary]]`` block: a sun, a ring, a carrier and N planets, expanded into inertias and meshes.

The purely torsional model of Lin & Parker (1999): each member turns about
the common axis (a planet about its own pin on the carrier), every member in
one common sense. Each planet ``n`` meshes with the sun (``sp<n>``) and the
ring (``rp<n>``); their deflections, measured in the carrier's frame, are

    delta_sn = r_s (th_s - th_c) + r_p (th_n - th_c)
    delta_rn = r_r (th_r - th_c) - r_p (th_n - th_c)

(Lin & Parker's ``u_s + u_n - u_c cos(alpha_s)`` and
``u_r - u_n - u_c cos(alpha_r)`` with ``u = r theta`` and the involute
relations ``r_c cos(alpha_s) = r_s + r_p``, ``r_c cos(alpha_r) = r_r - r_p``).
The carrier carries the planets' masses at its radius ``r_c``: its inertia
is ``J_c + N m_p r_c^2``.

Mesh phasing (Parker & Lin 2004): with planet ``n`` at ``psi_n`` from planet
1, measured in the direction in which the sun turns relative to the
carrier, the sun-planet mesh of planet ``n`` lags that of planet 1 by the
fraction ``gamma_sn = frac(Z_s psi_n / 2 pi)`` of a mesh period and the
ring-planet mesh by ``gamma_rn = frac(gamma_rs - Z_r psi_n / 2 pi)``:
every excitation of mesh ``n`` is that of mesh 1 at ``t - gamma T_m``.
``gamma_rs`` (the file's ``ring_phase``) is the ring-planet mesh's phase
against the sun-planet mesh of the same planet, set by the tooth geometry.
"""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction
from typing import Any

from gearsym.models import geometry
from gearsym.models.elements import LAW_KEYS, check_law, read_law
from gearsym.models.schema import MAX_ENTRIES, Problems, Reader
from gearsym.models.train import Inertia, Mesh, Planetary, Quantity, Shaft

ROLES = ("sun", "ring", "carrier")
BLOCK_KEYS = {"name", "planets", "angles", "fixed", "support", "input", "output", "teeth", "module",
              "pressure_angle", "base_radius", "carrier_radius", "ring_phase", "inertia", "sun_mesh",
              "ring_mesh", "meshes"}


def exact(value: float) -> Fraction:
    """The decimal a number was written as, exactly (``87.3`` is 873/10, not the double's binary fraction)."""
    return Fraction(repr(float(value)))


def read_planetary(k: int, entry: Any, problems: Problems, unnamed_taken: bool):
    """Expand block ``k``: ``(Planetary, inertias, meshes, shafts)`` or ``None`` when it has a problem."""
    where = f"planetary[{k}]"
    r = Reader(entry, where, problems, BLOCK_KEYS)
    before = len(problems.items)
    name = r.name("name", required=False, symbol=False)
    if name is None and not r.has("name") and unnamed_taken:
        r.fail("name", "is required when there is more than one planetary block")
    block = name or "planetary"
    pre = f"{name}_" if name else ""

    held, support = _held(r, pre)
    roles = {}
    for key in ("input", "output"):
        roles[key] = r.text(key, choices=ROLES)
        if roles[key] is not None and roles[key] == held:
            kind = "fixed member" if support is None else "member held by its support"
            r.fail(key, f"the {held} is the {kind}, so it cannot be the {key}")
    if roles["input"] is not None and roles["input"] == roles["output"]:
        r.fail("output", f"must differ from the input ({roles['input']})")

    teeth = _teeth(r)
    radii = _radii(r, teeth)
    angles = _angles(r, teeth, radii)
    ring_phase = r.number("ring_phase", required=False)
    conflict = held in roles.values()       # the fix is another held member: its inertias are not checked yet
    inertias = None if conflict else _inertias(r, pre, held, support, len(angles or ()), radii)
    templates = {}
    for role, key in (("sun", "sun_mesh"), ("ring", "ring_mesh")):
        t = Reader(r.table.get(key, {}), f"{where}.{key}", problems, LAW_KEYS)
        if key not in r.table:
            r.fail(key, "is required (the stiffness, damping and backlash of every "
                        f"{'sun' if role == 'sun' else 'ring'}-planet mesh)")
        family = pre + ("sp" if role == "sun" else "rp")
        law = read_law(t, lambda _key, f=family: f)
        check_law(t, law)
        templates[role] = (t, law)
    if len(problems.items) > before or conflict or None in (held, teeth, radii, angles, inertias) \
            or None in roles.values():
        return None
    overrides = _overrides(r, pre, len(angles), templates)
    if overrides is None:
        return None

    n = len(angles)
    planets = tuple(f"{pre}p{j}" for j in range(1, n + 1))
    members = tuple((role, f"{pre}{role}") for role in ROLES if role != held or support is not None)
    member = dict(members)
    rq = {role: Quantity(f"r_{pre}{role}", radii[role]) for role in ("sun", "ring", "planet")}
    meshes = []
    kinds = (("sun", "sp"), ("ring", "rp")) if held != "sun" else (("ring", "rp"), ("sun", "sp"))
    for role, short in kinds:
        for j in range(1, n + 1):
            mesh_name = f"{pre}{short}{j}"
            law = dict(templates[role][1]) | overrides.get(f"{short}{j}", {})
            meshes.append(Mesh(
                mesh_name, member.get(role), planets[j - 1], rq[role], rq["planet"], law["stiffness"],
                law["damping"], law["backlash"], law.get("error"), law.get("profile"), law.get("contact_ratio"),
                None, teeth[0] if role == "sun" else teeth[1], teeth[2],
                kind="sun_planet" if role == "sun" else "ring_planet", carrier=member.get("carrier"),
                gate=law.get("gate"), family=pre + short, block=block,
                overrides=frozenset(overrides.get(f"{short}{j}", {}))))
    shafts = []
    if support is not None:
        shafts.append(replace(support, a=member[held]))
    record = Planetary(block, members, held, support.name if support else None, roles["input"], roles["output"],
                       planets, tuple(angles), teeth,
                       tuple(radii.items()), (("ring_phase", exact(ring_phase or 0.0)),))
    return record, inertias(members, planets), meshes, shafts


def _held(r: Reader, pre: str):
    """The member held still (``fixed``) or on a torsional spring (``support``), and that support's shaft."""
    fixed = r.text("fixed", required=False, choices=ROLES)
    s = r.sub("support", {"member", "K", "C"})
    if (fixed is None) == (s is None):
        if fixed is None and not r.has("fixed"):
            r.fail("fixed", "give the member held still (fixed = \"ring\", say) or one held by a support stiffness "
                            "(support = { member = ..., K = ..., C = ... }): with sun, ring and carrier all free the "
                            "set is a differential that turns two independent ways")
        elif fixed is not None:
            r.fail("support", "give either fixed or support, not both (one member is held)")
        return None, None
    if fixed is not None:
        return fixed, None
    member = s.text("member", choices=ROLES)
    name = f"{pre}{member}_support" if member else "support"
    K = s.quantity("K", f"K_{name}", sign="positive")
    C = s.quantity("C", f"C_{name}", sign="nonnegative")
    if None in (member, K, C):
        return None, None
    return member, Shaft(name, "", None, K, C)


def _teeth(r: Reader):
    t = r.sub("teeth", {"sun", "ring", "planet"})
    if t is None:
        r.fail("teeth", "is required: { sun = Z_s, ring = Z_r, planet = Z_p } (the mesh phasing follows from them)")
        return None
    z = tuple(t.integer(k) for k in ("sun", "ring", "planet"))
    return None if None in z else z


def _radii(r: Reader, teeth):
    """Base radii of sun, ring and planet, and the carrier radius (the planets' centre distance)."""
    if r.has("base_radius"):
        b = r.sub("base_radius", {"sun", "ring", "planet"})
        vals = {k: b.number(k, sign="positive") for k in ("sun", "ring", "planet")}
        rc = r.number("carrier_radius", sign="positive")
        if None in vals.values() or rc is None:
            return None
        if teeth is not None:
            pitch = {k: vals[k] / z for k, z in zip(("sun", "ring", "planet"), teeth)}
            if not all(math.isclose(p, pitch["planet"], rel_tol=1e-9) for p in pitch.values()):
                r.fail("base_radius", "the sun, ring and planet must share one base pitch (r_b/Z equal): "
                                      + ", ".join(f"{k} {v:.9g}" for k, v in pitch.items()))
                return None
        if not (vals["sun"] + vals["planet"] < rc and 0 < vals["ring"] - vals["planet"] < rc):
            r.fail("carrier_radius", f"{rc!r} must exceed both r_sun + r_planet = {vals['sun'] + vals['planet']!r} "
                                     f"and r_ring - r_planet = {vals['ring'] - vals['planet']!r} (the cosines of "
                                     "the pressure angles are their ratios to it)")
            return None
        return vals | {"carrier": rc, "module": None}
    module = r.number("module", sign="positive", required=False)
    alpha = r.number("pressure_angle", sign="positive", required=False)
    if module is None or alpha is None:
        r.fail("module", "give module and pressure_angle (standard gears), or base_radius and carrier_radius")
        return None
    if not alpha < 90.0:
        r.fail("pressure_angle", f"must lie between 0 and 90 degrees, not {alpha}")
        return None
    if teeth is None:
        return None
    zs, zr, zp = teeth
    if zr != zs + 2 * zp:
        r.fail("teeth", f"a ring of {zr} teeth does not fit standard gears: with one module and pressure angle it "
                        f"needs Z_s + 2 Z_p = {zs + 2 * zp}; give base_radius and carrier_radius for "
                        "profile-shifted gears")
        return None
    return {"sun": geometry.base_radius(zs, module, alpha), "ring": geometry.base_radius(zr, module, alpha),
            "planet": geometry.base_radius(zp, module, alpha), "carrier": 0.5 * module * (zs + zp), "module": module}


def _angles(r: Reader, teeth, radii):
    """The planets' angles [degrees, exact], from ``planets = N`` (equal spacing) or ``angles = [...]``."""
    if r.has("planets") == r.has("angles"):
        r.fail("planets", "give the number of equally spaced planets (planets = N) or their angles "
                          "(angles = [degrees, ...]), one of the two")
        return None
    if r.has("planets"):
        n = r.integer("planets", maximum=MAX_ENTRIES)
        if n is None:
            return None
        if teeth is not None and (teeth[0] + teeth[1]) % n:
            r.fail("planets", f"{n} equally spaced planets cannot mesh with both sun and ring: (Z_s + Z_r)/N = "
                              f"{teeth[0] + teeth[1]}/{n} is not a whole number (choose tooth counts with Z_s + Z_r "
                              "divisible by N, or give unequal planet angles)")
            return None
        return [Fraction(360 * j, n) for j in range(n)]
    raw = r.array("angles")
    if not raw:
        r.fail("angles", "needs at least one planet angle")
        return None
    vals = [r._check_number(f"angles[{j}]", v, "any") for j, v in enumerate(raw)]
    if None in vals:
        return None
    angles = [exact(v) % 360 for v in vals]
    ok = True
    for i in range(len(angles)):
        for j in range(i + 1, len(angles)):
            gap = abs(angles[i] - angles[j])
            gap = min(gap, 360 - gap)
            if radii is None:
                continue
            distance = 2 * radii["carrier"] * math.sin(math.radians(float(gap)) / 2)
            size = radii["module"] * (teeth[2] + 2) if radii["module"] else 2 * radii["planet"]
            what = "tip" if radii["module"] else "base"
            if distance <= size:
                r.fail("angles", f"planets p{i + 1} and p{j + 1} at {float(vals[i]):g} and {float(vals[j]):g} "
                                 f"degrees overlap: their centres are {distance * 1e3:.6g} mm apart, less than a "
                                 f"planet's {what} diameter {size * 1e3:.6g} mm")
                ok = False
    if ok and teeth is not None:
        import warnings

        from gearsym.errors import ModelFileWarning

        for j, a in enumerate(angles[1:], 2):
            ticks = (teeth[0] + teeth[1]) * (a - angles[0]) / 360
            if ticks.denominator != 1:
                warnings.warn(ModelFileWarning(
                    f"{r.path('angles')}: planet p{j} at {float(a):g} degrees cannot mesh with both sun and ring "
                    f"((Z_s + Z_r) psi/360 = {float(ticks):.6g} is not a whole number); its mesh phases follow "
                    "the angle as given"), stacklevel=2)
    return angles if ok else None


def _inertias(r: Reader, pre: str, held: str | None, support, n: int, radii):
    if held is None:
        return None
    t = r.sub("inertia", {"sun", "ring", "carrier", "planet", "planet_mass"})
    if t is None:
        r.fail("inertia", "is required: { sun, ring (unless fixed), carrier, planet = J [kg m^2], planet_mass [kg] }")
        return None
    moving = [role for role in ROLES if role != held or support is not None]
    if held is not None and support is None and t.has(held):
        t.fail(held, f"the {held} is fixed, so it has no inertia in the model")
    J = {role: t.quantity(role, f"J_{pre}{role}", sign="positive") for role in moving}
    Jp = t.quantity("planet", f"J_{pre}planet", sign="positive")
    mp = t.quantity("planet_mass", f"m_{pre}planet", sign="nonnegative")
    if None in J.values() or None in (Jp, mp, radii) or held is None:
        return None
    carrier = J.get("carrier")
    if carrier is not None:
        carrier = Quantity(carrier.symbol, carrier.value + n * mp.value * radii["carrier"] ** 2)

    def build(members, planets):
        out = [Inertia(name, carrier if role == "carrier" else J[role]) for role, name in members]
        return out + [Inertia(p, Jp) for p in planets]

    return build


def _overrides(r: Reader, pre: str, n: int, templates) -> dict[str, dict] | None:
    """``[planetary.meshes.sp2]``: one mesh's own stiffness, damping, backlash, error, ... (its own symbols)."""
    out = {}
    known = {f"sp{j}" for j in range(1, n + 1)} | {f"rp{j}" for j in range(1, n + 1)}
    for local, entry in r.tables("meshes"):
        if local not in known:
            r.problems.add(f"{r.path('meshes')}.{local}", f"names no mesh of this block (its meshes: sp1 to sp{n}, "
                                                          f"rp1 to rp{n})")
            continue
        o = Reader(entry, f"{r.path('meshes')}.{local}", r.problems, LAW_KEYS)
        law = read_law(o, lambda _key, m=pre + local: m, required=False)
        merged = dict(templates["sun" if local.startswith("sp") else "ring"][1]) | law
        check_law(o, merged)
        out[local] = law
    return out


def phase_meshes(block: Planetary, meshes: list[Mesh], speeds: dict[str, float]) -> tuple[Planetary, list[Mesh]]:
    """Give each mesh of ``block`` its lag (Parker & Lin 2004), from the planet angles, the teeth and the sense.

    The angles count in the direction in which the sun turns relative to the
    carrier in the train's rigid rotation; if it turns the other way the lags
    change sign.
    """
    zs, zr, _ = block.teeth
    sense = 1 if speeds[f"{block.name}:sun"] - speeds[f"{block.name}:carrier"] >= 0 else -1
    gamma_rs = dict(block.phases)["ring_phase"]
    base = block.angles[0]
    lags, out = {}, []
    for m in meshes:
        if m.block != block.name:
            out.append(m)
            continue
        psi = block.angles[block.planets.index(m.b)] - base
        if m.kind == "sun_planet":
            lag = (sense * zs * psi / 360) % 1
        else:
            lag = (gamma_rs - sense * zr * psi / 360) % 1
        lags[m.name] = lag
        out.append(replace(m, delay=lag))
    return replace(block, phases=tuple(lags.items()) + (("ring_phase", gamma_rs),)), out
