"""The stages of :func:`gearsym.codegen.kernel.build_kernel`, in the order it calls them.

Each stage takes and returns plain values. ``hoist`` (:class:`~gearsym.codegen.kernel_helpers._Hoister`)
names the parameter-only subexpressions ``_k0, _k1, ...`` in the order it meets them, so the stages that
take it must run in ``build_kernel``'s order, and call it in theirs: any other order renames the derived
constants and changes the generated code.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import sympy as sp
from sympy.core.function import AppliedUndef

from gearsym.codegen.kernel import NOTE_LIMIT, Chunk, Derived, Law, ProfileBlock
from gearsym.codegen.kernel_helpers import ExciteCode, _cse, _Hoister, _needed_by, _time_terms, _used
from gearsym.codegen.mesh_terms import name_mesh_terms
from gearsym.codegen.numbers import range_check, reduced_phases
from gearsym.derive.blocks import ProfileProjection
from gearsym.derive.frequencies import ratios_of
from gearsym.derive.jacobian import mesh_surface_names

Code = Callable[[Any], sp.Expr]
"""An expression written in the generated code's names (see :func:`coder`)."""


def coder(time: sp.Symbol, n_surfaces: int) -> Code:
    """The function that writes an expression with ``t`` for ``time``, ``_side[k]`` for ``side[k]``, reduced phases."""
    t = sp.Symbol("t", real=True)
    rename = {time: t}
    rename |= {sp.Symbol(f"side[{k}]", real=True): sp.Symbol(f"_side[{k}]", real=True) for k in range(n_surfaces)}

    def code(expr):
        return reduced_phases(sp.sympify(expr).xreplace(rename))

    return code


def profile_blocks(constants: list, slot: int, code: Code) -> tuple[list[ProfileBlock], int]:
    """The profile coefficients' blocks (one per mesh) stored from ``p[slot]`` on, and the first slot after them."""
    profiles = []
    blocks: dict[ProfileProjection, list] = {}
    for c in constants:
        if c.projection is None:
            raise ValueError(f"profile coefficient {c.symbol} has no projection data")
        blocks.setdefault(c.projection, []).append(c)
    for proj, members in blocks.items():
        names = tuple(c.symbol.name for c in members)
        if len(names) != proj.size:
            raise ValueError(f"mesh {proj.mesh}: {len(names)} profile coefficients, expected {proj.size}")
        profiles.append(ProfileBlock(proj.mesh, slot, names, code(proj.eps), proj.harmonics,
                                     tuple(j for j, _, _ in proj.terms),
                                     tuple(int(k == "sin") for _, k, _ in proj.terms),
                                     tuple(code(a) for _, _, a in proj.terms)))
        slot += len(names)
    return profiles, slot


@dataclass(frozen=True)
class LawCode:
    """The mesh laws in the generated code's scalars.

    ``scalars`` maps each placeholder ``f_j``, ``g_j`` to its scalar ``_f_<mesh>``, ``_g_<mesh>``;
    ``statements`` are the deflections ``_delta_<mesh>`` and backlashes ``_b_<mesh>``; ``slopes`` are the
    ``(_f_<mesh>, _df_<mesh>)`` pairs, in the order of ``laws``.
    """

    scalars: dict[Any, sp.Symbol]
    statements: list[tuple[str, sp.Expr]]
    laws: list[Law]
    slopes: list[tuple[sp.Symbol, sp.Symbol]]

    def strip(self, expr) -> sp.Expr:
        """``expr`` with each placeholder ``f_j(delta)``, ``g_j(delta)`` replaced by its scalar."""
        scalars = self.scalars
        return sp.sympify(expr).replace(
            lambda e: isinstance(e, AppliedUndef) and e.func in scalars, lambda e: scalars[e.func])


def mesh_laws(laws, switching: list[tuple[str, sp.Expr]], hoist: _Hoister, code: Code) -> LawCode:
    """The scalars, statements and :class:`Law` of each mesh law, with the surfaces whose sides set its region."""
    # placeholders f_j(delta), g_j(delta) become the scalars _f_<mesh>, _g_<mesh>
    scalars, law_statements, out = {}, [], []
    surface = {s: k for k, (s, _) in enumerate(switching)}
    slopes = []
    for j, law in enumerate(laws):
        nm = law.name
        F, G, S = (sp.Symbol(f"_{k}_{nm}", real=True) for k in ("f", "g", "df"))
        scalars[law.f], scalars[law.g] = F, G
        slopes.append((F, S))
        law_statements += [(f"_delta_{nm}", hoist(code(law.deflection))), (f"_b_{nm}", hoist(code(law.backlash)))]
        drive, back = mesh_surface_names(nm)
        out.append(Law(j, nm, f"_delta_{nm}", f"_b_{nm}", F.name, S.name, G.name, law.origin, law.gate,
                       surface[drive], surface[back]))
    return LawCode(scalars, law_statements, out, slopes)


def field_with_forces(printed, laws, law_code: LawCode, constant_symbols: set, t: sp.Symbol, hoist: _Hoister,
                      code: Code) -> tuple[list[sp.Expr], list[tuple[sp.Symbol, sp.Expr]]]:
    """``F`` written in terms of each mesh's force, and ``(_force_<mesh>, force)`` of each, both hoisted."""
    # each mesh's force once, as _force_<mesh>, and the field in terms of it (gearsym.codegen.mesh_terms)
    fields, forces = name_mesh_terms([code(law_code.strip(f)) for f in printed],
                                     [(law.name, (law_code.scalars[law.f], law_code.scalars[law.g])) for law in laws],
                                     constant_symbols, t)
    forces = [(symbol, hoist(force)) for symbol, force in forces]
    fields = [hoist(f) for f in fields]
    return fields, forces


def equation_time_terms(fields, forces, law_code: LawCode, ys, n_surfaces: int, t: sp.Symbol,
                        notes: dict) -> tuple[list[sp.Expr], list[tuple[sp.Symbol, sp.Expr]], dict]:
    """``F`` with its time terms named ``_x0, ...``, their ``(symbol, definition)``, and ``notes`` listing them."""
    late = set(ys) | {sp.Symbol(f"_side[{k}]", real=True) for k in range(n_surfaces)}
    late |= set(law_code.scalars.values()) | {symbol for symbol, _ in forces}   # the mesh scalars are never time terms
    fields, excitations = _time_terms(fields, t, late)
    if excitations:
        notes = notes | {"excite": tuple(notes.get("excite", ())) + tuple(
            f"{symbol} = {definition}   (a time term of the equations)" if len(str(definition)) <= NOTE_LIMIT
            else f"{symbol}: a time term of the equations ({len(str(definition))} characters)"
            for symbol, definition in excitations)}
    return fields, excitations, notes


def jacobian_entries(fields, forces, law_code: LawCode, laws, ys: list, code: Code,
                     hoist: _Hoister) -> list[tuple[int, int, sp.Expr]]:
    """The nonzero entries ``(row, column, dF/dy)`` of the exact Jacobian through the mesh forces, hoisted."""
    # dF/dy through the mesh forces: dF/dy at fixed forces and f, g, plus dF/dforce * dforce/dy, plus the slopes
    def total(exprs):
        jac = sp.Matrix(exprs).jacobian(sp.Matrix(ys))
        for (F, S), law in zip(law_code.slopes, laws):
            ddelta = sp.Matrix([code(law.deflection)]).jacobian(sp.Matrix(ys))
            jac += sp.Matrix(exprs).diff(F) * S * ddelta
        return jac

    n = len(ys)
    jac = total(fields)
    for symbol, force in forces:
        jac += sp.Matrix(fields).diff(symbol) * total([force])
    return [(r, c, hoist(jac[r, c])) for r in range(n) for c in range(n) if jac[r, c] != 0]


@dataclass(frozen=True)
class FieldCode:
    """The statements of ``rhs`` and ``jac``: the shared ones (the mesh forces first), ``F``, the Jacobian's own,
    its entries, and its row chunks (large systems, then ``jac_only`` and ``jac_out`` are empty)."""

    shared: list[tuple[str, sp.Expr]]
    rhs_out: list[sp.Expr]
    jac_only: list[tuple[str, sp.Expr]] | tuple
    jac_out: tuple[tuple[int, int, sp.Expr], ...]
    chunks: list[Chunk]


def field_code(fields, forces, entries, chunk_ops: int) -> FieldCode:
    """The field and its Jacobian with common subexpressions shared, the Jacobian in row chunks past ``chunk_ops``."""
    n = len(fields)
    force_temps, force_out = _cse([force for _, force in forces], "_m")
    force_statements = force_temps + [(symbol.name, out) for (symbol, _), out in zip(forces, force_out)]
    chunks: list[Chunk] = []
    if sum(sp.count_ops(e) for _, _, e in entries) > chunk_ops and n > 1:
        shared, rhs_out = _cse(fields, "_w")
        jac_only, jac_out = (), ()
        per = max(1, n // max(2, int(sum(sp.count_ops(e) for _, _, e in entries) // chunk_ops) + 1))
        for k, start in enumerate(range(0, n, per)):
            rows = [e for e in entries if start <= e[0] < start + per]
            temps, out = _cse([e for _, _, e in rows], f"_j{k}_")
            chunks.append(Chunk(k, tuple(temps), tuple((r, c, o) for (r, c, _), o in zip(rows, out))))
    else:
        temps, reduced = _cse(fields + [e for _, _, e in entries], "_w")
        rhs_out, jac_red = reduced[:n], reduced[n:]
        needed = _needed_by(temps, rhs_out)
        shared = [s for s in temps if s[0] in needed]
        jac_only = [s for s in temps if s[0] not in needed]
        jac_out = tuple((r, c, e) for (r, c, _), e in zip(entries, jac_red))
    return FieldCode(force_statements + list(shared), rhs_out, jac_only, jac_out, chunks)


@dataclass(frozen=True)
class SwitchingCode:
    """The switching functions ``h`` (hoisted), their statements, and those of ``dh/dy`` and the total ``dh/dt``
    (``dy_entries`` and ``dt_entries`` before common subexpressions, ``dy`` and ``dt`` after)."""

    surfaces: list[sp.Expr]
    statements: list[tuple[str, sp.Expr]]
    out: list[sp.Expr]
    dy_entries: list[tuple[int, int, sp.Expr]]
    dt_entries: list[sp.Expr]
    grad_statements: list[tuple[str, sp.Expr]]
    dy: tuple[tuple[int, int, sp.Expr], ...]
    dt: tuple[sp.Expr, ...]


def switching_code(switching, timed: list, ys: list, t: sp.Symbol, law_code: LawCode, code: Code,
                   hoist: _Hoister) -> SwitchingCode:
    """The switching functions, dh/dy and the total dh/dt (error excitations advance through their rates)."""
    hs = [hoist(code(law_code.strip(h))) for _, h in switching]
    sw_temps, sw_out = _cse(hs, "_z")
    rate_of = {}
    for e in timed:
        follower = {"error": "error_rate", "error_rate": "error_accel"}.get(e.kind)
        nxt = next((f for f in timed if f.kind == follower and f.mesh == e.mesh), None)
        if nxt is not None:
            rate_of[e.symbol] = nxt.symbol
    timed_symbols = {e.symbol for e in timed}
    dy_entries, dt_entries = [], []
    for i, h in enumerate(hs):
        for j, yj in enumerate(ys):
            d = sp.diff(h, yj)
            if d != 0:
                dy_entries.append((i, j, d))
        dt = sp.diff(h, t)
        for sym in h.free_symbols & timed_symbols:
            if sym not in rate_of:
                raise ValueError(f"switching function {switching[i][0]} depends on an excitation without a rate")
            dt += sp.diff(h, sym) * rate_of[sym]
        dt_entries.append(dt)
    grad_temps, grad_out = _cse([e for _, _, e in dy_entries] + dt_entries, "_u")
    switching_dy = tuple((i, j, e) for (i, j, _), e in zip(dy_entries, grad_out[: len(dy_entries)]))
    switching_dt = tuple(grad_out[len(dy_entries):])
    return SwitchingCode(hs, sw_temps, sw_out, dy_entries, dt_entries, grad_temps, switching_dy, switching_dt)


def kernel_ratios(timed: list, printed, switching, law_code: LawCode, t: sp.Symbol, constant_symbols: set,
                  events: list, period: sp.Expr | None, code: Code) -> tuple[sp.Expr, ...]:
    """The time dependence's frequency ratios to ``2 pi / period`` (``period`` in the code's names), or ``()``."""
    # read from the unhoisted forms
    timing = [code(e.definition) for e in timed] \
        + [code(law_code.strip(f)) for f in printed] + [code(law_code.strip(h)) for _, h in switching]
    return ratios_of(timing, t, constant_symbols, [r for r, _ in events], period)


@dataclass(frozen=True)
class MeshCode:
    """The statements of ``mesh`` (each mesh's force and DTE) and ``static`` (the mean system's equilibrium data),
    with the expressions they come from and ``n_static``, the size of the static system (0 for none)."""

    exprs: list[sp.Expr]
    statements: list[tuple[str, sp.Expr]]
    out: tuple[tuple[sp.Expr, sp.Expr], ...]
    static_exprs: list[sp.Expr]
    static_statements: list[tuple[str, sp.Expr]]
    static_out: list[sp.Expr]
    n_static: int


def mesh_code(laws, meshes: tuple | None, static: tuple | None, n_states: int, law_code: LawCode,
              code: Code) -> MeshCode:
    """The per-mesh quantities: the force with the region scalars, the DTE, and the mean system's equilibrium."""
    if laws and (meshes is None or [q.name for q in meshes] != [law.name for law in laws]):
        raise ValueError("a model with meshes needs the force and DTE of each mesh, in the order of its laws")
    mesh_exprs = [e for q in (meshes or ()) for e in (code(law_code.strip(q.force)), code(q.dte))]
    mesh_temps, mesh_red = _cse(mesh_exprs, "_r")
    mesh_out = tuple((mesh_red[2 * j], mesh_red[2 * j + 1]) for j in range(len(mesh_red) // 2))
    static_exprs = [] if not laws or static is None else [code(x) for mat in static for x in mat]
    static_temps, static_out = _cse(static_exprs, "_s")
    n_static = n_states // 2 if static_exprs else 0
    return MeshCode(mesh_exprs, mesh_temps, mesh_out, static_exprs, static_temps, static_out, n_static)


def check_numbers(name: str, names: list[str], fields, forces, entries, excitations, law_code: LawCode, switching,
                  sw: SwitchingCode, hoisted, period: sp.Expr | None, ratios, events, meshes,
                  quantities: MeshCode) -> None:
    """Nothing: raises if a number of the generated code is not one double (:mod:`gearsym.codegen.numbers`)."""
    # every number must be one double (gearsym.codegen.numbers): refused here, with where it is, not by a compiler
    range_check(name, [(f"{names[i]}'", f) for i, f in enumerate(fields)]
                + [(f"the force of mesh {symbol.name[len('_force_'):]}", force) for symbol, force in forces]
                + [(f"d{names[r]}'/d{names[c]}", e) for r, c, e in entries]
                + [(f"the time term {symbol}", d) for symbol, d in excitations]
                + [(f"the mesh law {nm}", e) for nm, e in law_code.statements]
                + [(f"the switching function {switching[i][0]}", h) for i, h in enumerate(sw.surfaces)]
                + [(f"d{switching[i][0]}/d{names[j]}", d) for i, j, d in sw.dy_entries]
                + [(f"d{switching[i][0]}/dt", d) for i, d in enumerate(sw.dt_entries)]
                + [(f"the parameter expression {symbol}", e) for symbol, e in hoisted]
                + ([("the forcing period", period)] if period is not None else [])
                + [("a frequency ratio", r) for r in ratios]
                + [("a time event", e) for pair in events for e in pair]
                + [(f"the force or DTE of mesh {meshes[j // 2].name}", e) for j, e in enumerate(quantities.exprs)]
                + [("the static load", e) for e in quantities.static_exprs])


def hoisted_constants(hoisted, slot: int, t: sp.Symbol,
                      time: sp.Symbol) -> tuple[list[Derived], list[tuple[str, sp.Expr]]]:
    """The hoisted constants as :class:`Derived` in ``p[slot ...]``, and the statements of ``prepare`` for them."""
    # computed once in prepare, after the profile coefficients
    derived, prepare = [], []
    pre_temps, pre_out = _cse([e for _, e in hoisted], "_q")
    prepare += pre_temps
    for k, ((symbol, expr), out) in enumerate(zip(hoisted, pre_out)):
        derived.append(Derived(symbol.name, slot + k, expr, str(expr.xreplace({t: time}))))
        prepare.append((symbol.name, out))
        prepare.append((f"_p[{slot + k}]", symbol))
    return derived, prepare


def alias_maps(eq, profiles: list[ProfileBlock], derived: list[Derived], excitations, prepare, excite: ExciteCode,
               law_code: LawCode, field: FieldCode, sw: SwitchingCode, period: sp.Expr | None, ratios, events,
               quantities: MeshCode) -> dict[str, tuple[tuple[str, str], ...]]:
    """Each function's aliases: the ``(name, source)`` of the model's names it uses, read from the arrays."""
    sources = {s.name: f"_y[{i}]" for i, s in enumerate(eq.states)}
    sources |= {s.name: f"_p[{i}]" for i, s in enumerate(eq.params)}
    for block in profiles:
        sources |= {nm: f"_p[{block.slot + i}]" for i, nm in enumerate(block.names)}
    sources |= {d.name: f"_p[{d.slot}]" for d in derived}
    sources |= {symbol.name: f"_ex[{k}]" for k, (symbol, _) in enumerate(excitations)}
    order = list(sources)

    def aliases(exprs, *, exclude=()):
        used = _used(exprs, set(sources)) - set(exclude)
        return tuple((nm, sources[nm]) for nm in order if nm in used)

    def statements_exprs(items):
        return [e for _, e in items]

    derived_names = {d.name for d in derived}
    law_exprs = statements_exprs(law_code.statements)
    field_exprs = law_exprs + statements_exprs(field.shared) + list(field.rhs_out) + statements_exprs(field.jac_only) \
        + [e for _, _, e in field.jac_out]
    profile_names = {nm for b in profiles for nm in b.names}
    prepare_exprs = statements_exprs(prepare)
    alias_map = {
        "prepare": aliases([*(a for b in profiles for a in (b.eps, *b.amplitudes)), *prepare_exprs],
                           exclude=derived_names | profile_names),
        "prepare_profile": tuple((nm, src) for nm, src in aliases(prepare_exprs) if nm in profile_names),
        "excite": aliases(statements_exprs(excite.angles) + [h.angle for h in excite.harmonics]
                          + statements_exprs(excite.statements) + list(excite.out)),
        "switching": aliases(statements_exprs(sw.statements) + list(sw.out)),
        "field": aliases(field_exprs),
        "switching_jac": aliases(statements_exprs(sw.grad_statements) + [e for _, _, e in sw.dy] + list(sw.dt)),
        "period": aliases([] if period is None else [period]),
        "ratios": aliases(list(ratios)),
        "time_events": aliases([e for pair in events for e in pair]),
        "mesh": aliases(law_exprs + statements_exprs(quantities.statements)
                        + [e for pair in quantities.out for e in pair]),
        "static": aliases(statements_exprs(quantities.static_statements) + list(quantities.static_out)),
    }
    for ch in field.chunks:
        alias_map[f"chunk{ch.index}"] = aliases(statements_exprs(ch.statements) + [o for _, _, o in ch.outputs])
    return alias_map
