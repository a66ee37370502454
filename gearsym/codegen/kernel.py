"""Turn derived equations into the statements that the templates print.

A :class:`Kernel` holds, for each generated function, a list of
``(target, expression)`` assignments over the model's own names:

* ``prepare``: the derived constants, stored after the parameters in ``p``:
  the profile coefficients (one loop per mesh, :class:`ProfileBlock`) and the
  parameter-only subexpressions of the other functions (:class:`Derived`,
  named ``_k0, _k1, ...``), so that those functions compute only what
  depends on ``t`` and ``y``;
* ``excite``: the time functions at ``t`` (stiffness shape, error, ...),
  with the harmonics ``cos(n x), sin(n x)`` of one angle ``x`` obtained by
  angle addition from one ``cos``/``sin`` pair (:class:`Harmonics`) up to
  order :data:`HARMONIC_TABLE` (a fixed-size table); a higher order is a
  direct ``cos``/``sin`` call, so no array is ever sized by a model's numbers;
* ``laws``: each mesh's deflection and backlash, for the region logic that
  sets ``_f_<mesh>`` (the value of ``f``), ``_df_<mesh>`` (its slope) and
  ``_g_<mesh>`` (the gate) from the sides of the mesh's two switching
  surfaces (never from the state);
* ``rhs``/``jac``: ``F`` and ``dF/dy`` with common subexpressions shared.
  Each mesh's force is computed once, as ``_force_<mesh>``, and ``F`` is
  written in terms of it (:mod:`gearsym.codegen.mesh_terms`). The Jacobian
  is exact in every region: ``dF/dy`` at fixed forces and ``f, g``, plus
  ``dF/dforce_j * dforce_j/dy``, plus ``dF/df_j * f_j' * ddelta_j/dy``;
  ``g`` is constant inside a region;
* ``switching``, ``period``, the frequency ratios of the time functions to
  ``2 pi / period`` (:mod:`gearsym.derive.frequencies`; the common period
  follows from them by :mod:`gearsym.periods`) and the time-event data.

Names. Every function opens with aliases ``const double ks1 = _p[7];`` for
the parameters, states, derived constants and excitations it uses, so the
expressions read in the model's names. Everything the generator itself names
(arrays, temporaries, region scalars) begins with an underscore, which no
model-file name can (:mod:`gearsym.models.names`), and the names the
generated code calls (``gs_*``, the C math library) are refused as model
names by :func:`gearsym.models.names.reserved_name_problems`; the two sets never meet.

Each product ``J.v`` is left to the integrator's loop; nothing here expands
``J*Phi`` symbolically.

This module holds the value classes and :func:`build_kernel`, which calls the
stages of :mod:`gearsym.codegen.kernel_stages` in order; their building blocks
(common subexpressions, the hoisted constants, the harmonic tables, the time
terms) are in :mod:`gearsym.codegen.kernel_helpers`.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from gearsym.derive.equations import Equations

NOTE_LIMIT = 240
"""Longest definition a generated comment quotes; a longer one is named with its length."""
HARMONIC_TABLE = 256
"""Highest order ``n`` of ``cos(n x)``, ``sin(n x)`` computed by angle addition into a table of ``n + 1`` entries
(the train files' limit on a harmonic ``order``); a higher order calls ``cos``/``sin`` directly."""
HARMONIC_BUDGET = 4096
"""Entries of all the harmonic tables of one model together (two arrays of doubles each, 64 KiB at most on the
stack of ``excite``); the angles past it call ``cos``/``sin`` directly."""


@dataclass(frozen=True)
class Law:
    """Region logic inputs of one mesh: its scalars and the surfaces whose sides set its region.

    Drive contact holds on the positive side of surface ``drive``, back
    contact on the negative side of surface ``back``; elsewhere the teeth are
    apart. ``f``, ``df``, ``g``, ``deflection`` and ``backlash`` are the
    names of its scalars in the generated code.
    """

    index: int
    name: str
    deflection: str
    backlash: str
    f: str
    df: str
    g: str
    origin: str
    gate: str
    drive: int
    back: int


@dataclass(frozen=True)
class Chunk:
    """A group of Jacobian rows computed by one function (large systems only)."""

    index: int
    statements: tuple[tuple[str, sp.Expr], ...]
    outputs: tuple[tuple[int, int, sp.Expr], ...]


@dataclass(frozen=True)
class Derived:
    """One derived constant: its name, its slot ``p[slot]`` and its definition in the parameters."""

    name: str
    slot: int
    definition: sp.Expr
    text: str


@dataclass(frozen=True)
class ProfileBlock:
    """The profile coefficients of one mesh, evaluated by the ``gs_profile`` loop into ``p[slot ...]``."""

    mesh: str
    slot: int
    names: tuple[str, ...]
    eps: sp.Expr
    harmonics: int
    orders: tuple[int, ...]
    sines: tuple[int, ...]
    amplitudes: tuple[sp.Expr, ...]


@dataclass(frozen=True)
class Harmonics:
    """``cos(n x)`` and ``sin(n x)`` for ``n = 0 .. top`` of one angle ``x``.

    The generated ``gs_harmonics`` fills the arrays ``_cos<index>`` and
    ``_sin<index>`` from one ``cos``/``sin`` pair by angle addition.
    """

    index: int
    angle: sp.Expr
    top: int

    def cos(self, n: int) -> sp.Symbol:
        return sp.Symbol(f"_cos{self.index}[{n}]", real=True)

    def sin(self, n: int) -> sp.Symbol:
        return sp.Symbol(f"_sin{self.index}[{n}]", real=True)


@dataclass(frozen=True)
class Kernel:
    """Everything a template needs, as symbolic statements over the model's names.

    ``aliases`` maps a function name to the ``(name, source)`` pairs it opens
    with; ``notes`` maps it to the lines of its leading comment.
    """

    name: str
    model_hash: str
    state_names: tuple[str, ...]
    param_names: tuple[str, ...]
    derived: tuple[Derived, ...]
    profiles: tuple[ProfileBlock, ...]
    excitation_names: tuple[str, ...]
    prepare: tuple[tuple[str, sp.Expr], ...]
    excite_angles: tuple[tuple[str, sp.Expr], ...]
    harmonics: tuple[Harmonics, ...]
    excite: tuple[tuple[str, sp.Expr], ...]
    excite_out: tuple[sp.Expr, ...]
    law_statements: tuple[tuple[str, sp.Expr], ...]
    laws: tuple[Law, ...]
    shared: tuple[tuple[str, sp.Expr], ...]
    rhs_out: tuple[sp.Expr, ...]
    jac_only: tuple[tuple[str, sp.Expr], ...]
    jac_out: tuple[tuple[int, int, sp.Expr], ...]
    chunks: tuple[Chunk, ...]
    switching_names: tuple[str, ...]
    switching: tuple[tuple[str, sp.Expr], ...]
    switching_out: tuple[sp.Expr, ...]
    switching_grad: tuple[tuple[str, sp.Expr], ...]
    switching_dy: tuple[tuple[int, int, sp.Expr], ...]
    switching_dt: tuple[sp.Expr, ...]
    period: sp.Expr | None
    ratios: tuple[sp.Expr, ...]
    events: tuple[tuple[sp.Expr, sp.Expr], ...]
    aliases: dict[str, tuple[tuple[str, str], ...]]
    notes: dict[str, tuple[str, ...]]
    mesh_statements: tuple[tuple[str, sp.Expr], ...] = ()
    mesh_out: tuple[tuple[sp.Expr, sp.Expr], ...] = ()
    """``(force, DTE)`` of each mesh, in the order of :attr:`laws`, over :attr:`mesh_statements`."""
    n_static: int = 0
    static_statements: tuple[tuple[str, sp.Expr], ...] = ()
    static_out: tuple[sp.Expr, ...] = ()
    """The mean system's equilibrium data ``[M, r, A, a]`` (see :mod:`gearsym.derive.mesh_forces`), flattened."""

    @property
    def n_state(self) -> int:
        return len(self.state_names)

    @property
    def n_param(self) -> int:
        return len(self.param_names)

    @property
    def n_derived(self) -> int:
        return len(self.derived_names)

    @property
    def derived_names(self) -> tuple[str, ...]:
        """Names of ``p[n_param:]``, in order: the profile coefficients, then the hoisted constants."""
        return tuple(n for b in self.profiles for n in b.names) + tuple(d.name for d in self.derived)


def build_kernel(
    name: str,
    model_hash: str,
    eq: Equations,
    switching: list[tuple[str, sp.Expr]],
    period: sp.Expr | None,
    *,
    chunk_ops: int = 4000,
    rhs: tuple[sp.Expr, ...] | None = None,
    notes: dict[str, tuple[str, ...]] | None = None,
    meshes: tuple | None = None,
    static: tuple | None = None,
) -> Kernel:
    """Split ``eq`` into the generated functions.

    Parameters
    ----------
    rhs : tuple of sympy.Expr, optional
        ``F`` in the form to print (the displayed equations); default ``eq.rhs``.
    notes : dict, optional
        Comment lines for each function (``"field"``, ``"excite"``, ...).
    chunk_ops : int
        Above this many operations in the Jacobian, its rows are split into
        separate functions (each with its own common subexpressions).
    meshes : tuple of MeshQuantities, optional
        Each mesh's force and DTE (:func:`gearsym.derive.mesh_forces.mesh_quantities`), in the order of
        ``eq.laws``; required when there are laws.
    static : tuple of sympy.Matrix, optional
        ``(M, r, A, a)`` of :func:`gearsym.derive.mesh_forces.static_system`.
    """
    # the stages build this module's value classes: imported once this module is whole
    from gearsym.codegen import kernel_stages as st
    from gearsym.codegen.kernel_helpers import _excite_block, _Hoister

    constants = [e for e in eq.excitations if e.kind == "profile_coefficient"]
    timed = [e for e in eq.excitations if e.kind != "profile_coefficient"]
    t, ys, printed = sp.Symbol("t", real=True), list(eq.states), eq.rhs if rhs is None else rhs
    code = st.coder(eq.time, len(switching))
    period_code = None if period is None else code(period)
    # ---- derived constants: profile coefficients first, then whatever the hoister names (in call order)
    profiles, slot = st.profile_blocks(constants, len(eq.params), code)
    constant_symbols = set(eq.params) | {c.symbol for c in constants}
    hoist = _Hoister(constant_symbols)
    # ---- excitations (a model written as equations gets its own below, from its time terms)
    excitations = [(e.symbol, code(e.definition)) for e in timed]
    excite = _excite_block([d for _, d in excitations], hoist)
    law_code = st.mesh_laws(eq.laws, switching, hoist, code)
    fields, forces = st.field_with_forces(printed, eq.laws, law_code, constant_symbols, t, hoist, code)
    notes = dict(notes or {})
    if not timed:   # a model written as equations: its time terms become excitations, tabulated on a fixed grid
        fields, excitations, notes = st.equation_time_terms(fields, forces, law_code, ys, len(switching), t, notes)
        if excitations:
            excite = _excite_block([d for _, d in excitations], hoist)
    entries = st.jacobian_entries(fields, forces, law_code, eq.laws, ys, code, hoist)
    field = st.field_code(fields, forces, entries, chunk_ops)
    sw = st.switching_code(switching, timed, ys, t, law_code, code, hoist)
    events = [(code(ev.rate), code(o)) for ev in eq.events for o in ev.offsets]
    ratios = st.kernel_ratios(timed, printed, switching, law_code, t, constant_symbols, events, period_code, code)
    quantities = st.mesh_code(eq.laws, meshes, static, len(eq.states), law_code, code)
    hoisted = hoist.derived()   # every hoist(...) is above this line
    st.check_numbers(name, [s.name for s in ys], fields, forces, entries, excitations, law_code, switching, sw, hoisted,
                     period_code, ratios, events, meshes, quantities)
    # ---- the hoisted constants, computed once in prepare after the profile coefficients
    derived, prepare = st.hoisted_constants(hoisted, slot, t, eq.time)
    alias_map = st.alias_maps(eq, profiles, derived, excitations, prepare, excite, law_code, field, sw, period_code,
                              ratios, events, quantities)
    return Kernel(
        name=name, model_hash=model_hash, state_names=tuple(s.name for s in eq.states),
        param_names=tuple(s.name for s in eq.params), derived=tuple(derived), profiles=tuple(profiles),
        excitation_names=tuple(symbol.name for symbol, _ in excitations), prepare=tuple(prepare),
        excite_angles=tuple(excite.angles), harmonics=tuple(excite.harmonics), excite=tuple(excite.statements),
        excite_out=tuple(excite.out), law_statements=tuple(law_code.statements), laws=tuple(law_code.laws),
        shared=tuple(field.shared), rhs_out=tuple(field.rhs_out), jac_only=tuple(field.jac_only),
        jac_out=tuple(field.jac_out), chunks=tuple(field.chunks), switching_names=tuple(s for s, _ in switching),
        switching=tuple(sw.statements), switching_out=tuple(sw.out), switching_grad=tuple(sw.grad_statements),
        switching_dy=sw.dy, switching_dt=sw.dt, period=period_code, ratios=ratios, events=tuple(events),
        aliases=alias_map, notes=notes, mesh_statements=tuple(quantities.statements), mesh_out=quantities.out,
        n_static=quantities.n_static, static_statements=tuple(quantities.static_statements),
        static_out=tuple(quantities.static_out),
    )
