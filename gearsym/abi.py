"""The C contract between generated models, the integrators and their loader, written once.

Everything a compiled gearsym library and this gearsym must agree on is
defined here, as plain data, and nowhere else:

* :data:`TABLE`: the fields of ``gs_model``, the one table a generated
  ``model.c`` exports, in order, with their C types;
* :data:`ENTRY_POINTS`: the integrators' exported functions and their
  arguments (:data:`INTEGRATOR_ARGS`, shared by ``gs_rk4`` and ``gs_dp45``;
  :data:`LANE_ARGS`, of ``gs_rk4_lanes``, which runs ``gs_rk4`` on a block of lanes);
* :data:`OPT_SLOTS` and :data:`INFO_SLOTS`: the run settings an integrator
  reads from ``opt[]`` and what it reports in ``info[]``, in order;
* :data:`STATUSES`: its return codes and their names;
* :data:`ABI_VERSION`.

From it are made: the C header ``gearsym_model.h`` (:func:`c_header`, rendered
for every build and committed as ``generated/gearsym_model.h`` for review),
which ``model.c`` includes and ``integrate.c`` takes its slot and status
numbers and its argument list from; the ctypes table and argument types
(``gearsym/compile/ctable.py``); the status and slot constants of
``gearsym/engine/status.py``; and the fingerprint (:func:`fingerprint`) that a
library reports through ``gs_layout`` and the loader compares before it reads
the table: a library made from another definition (another order, type or
name of anything here) is refused, not called with the wrong layout.

This module is the bottom floor: it imports only the standard library, so the
code generator, the compiler layer and the engine all read it.

Bump :data:`ABI_VERSION` whenever the definition changes (the fingerprint
changes by itself; the version is what a person reads in a cache key or an
error message). ``abi_version`` stays the first field of the table in every
version, so that a table of any version can say which it is.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from enum import IntEnum

ABI_VERSION: int = 10
"""The ABI version this gearsym expects from a model table and its integrators."""


@dataclass(frozen=True)
class Arg:
    """One argument of a C function: its name, its C type (``"double"``, ``"const double *"``, ...) and what it is."""

    name: str
    ctype: str
    doc: str = ""


@dataclass(frozen=True)
class Function:
    """A C function type: what it returns and its arguments."""

    returns: str
    args: tuple[Arg, ...]


@dataclass(frozen=True)
class Field:
    """One field of the model table: its name, its type (a C type, or a :class:`Function` for a function pointer)."""

    name: str
    ctype: str | Function
    doc: str


@dataclass(frozen=True)
class EntryPoint:
    """A function the integrators export: its name, its type and what it does."""

    name: str
    function: Function
    doc: str


@dataclass(frozen=True)
class Slot:
    """One entry of ``opt[]`` or ``info[]``: its name (the C name is ``GS_OPT_<name>`` or ``GS_INFO_<name>``)."""

    name: str
    doc: str


@dataclass(frozen=True)
class StatusCode:
    """An integrator's return code: its name (C: ``GS_<name>``), its value and the word that reports it."""

    name: str
    code: int
    text: str


def _a(name: str, ctype: str, doc: str = "") -> Arg:
    return Arg(name, ctype, doc)


_T, _Y, _P, _EX = (_a("t", "double"), _a("y", "const double *"), _a("p", "const double *"),
                   _a("ex", "const double *", "the excitations at t, precomputed; NULL: computed here"))

TABLE: tuple[Field, ...] = (
    Field("abi_version", "int", "GS_ABI_VERSION of the generator (always the first field)"),
    Field("n_state", "int", "states"),
    Field("n_param", "int", "parameters"),
    Field("n_derived", "int", "derived constants, after the parameters in p"),
    Field("n_switching", "int", "switching surfaces"),
    Field("n_time_events", "int", "families of known time discontinuities"),
    Field("n_excite", "int", "excitations (time functions)"),
    Field("n_ratios", "int", "frequency ratios of the time dependence (see ratios)"),
    Field("name", "const char *", "the model's name"),
    Field("model_hash", "const char *", "the model hash (see docs/codegen.md)"),
    Field("names_json", "const char *",
          '{"state": [...], "param": [...], "derived": [...], "switching": [...], "mesh": [...]}'),
    Field("prepare", Function("void", (_a("p", "double *"),)),
          "fill p[n_param .. n_param + n_derived) from p[0 .. n_param)"),
    Field("excite", Function("void", (_T, _P, _a("ex", "double *"))), "the excitations at t (length n_excite)"),
    Field("field", Function("void", (_T, _Y, _P, _EX, _a("side", "const int *"), _a("dy", "double *"),
                                     _a("J", "double *"))),
          "F (dy, length n_state) and/or dF/dy (J, row-major), either may be NULL, for the sides of the surfaces "
          "(side[k] = +1 or -1; NULL: read from the state)"),
    Field("switching", Function("void", (_T, _Y, _P, _EX, _a("h", "double *"))),
          "the switching functions h (length n_switching)"),
    Field("switching_jac", Function("void", (_T, _Y, _P, _EX, _a("dhdy", "double *"), _a("dhdt", "double *"))),
          "dh/dy (row-major, n_switching x n_state) and the total dh/dt"),
    Field("rates", Function("void", (_T, _Y, _P, _EX, _a("f", "const double *"), _a("h", "double *"),
                                     _a("r", "double *"))),
          "h and its rate r = dh/dt + dh/dy f along a field f (the integrators' check after every step)"),
    Field("period", Function("double", (_P,)),
          "the reference period T (one period of the first mesh, or an ode model's declared period), "
          "or 0 for an autonomous model"),
    Field("ratios", Function("void", (_P, _a("out", "double *"))),
          "the frequencies of the time dependence over 2 pi / T (length n_ratios); the common period, "
          "Q T, follows from them by the rule of gearsym/periods.py"),
    Field("time_events", Function("void", (_P, _a("out", "double *"))),
          "pairs (rate, offset): the known time discontinuities at rate*t = offset + 2 pi k"),
    Field("n_mesh", "int", "meshes of a gear train (0 for a model without meshes)"),
    Field("n_static", "int", "coordinates of the mean system's equilibrium (0 without meshes)"),
    Field("mesh", Function("void", (_T, _Y, _P, _EX, _a("side", "const int *"), _a("out", "double *"))),
          "per mesh j (length 3 n_mesh): out[3j] the mesh force, out[3j+1] the dynamic transmission error, "
          "out[3j+2] the contact state (+1 drive side, 0 separated, -1 back side), for the sides of the surfaces "
          "(NULL: read from the state)"),
    Field("static_load", Function("void", (_P, _a("out", "double *"))),
          "the mean system's equilibrium as linear data, n = n_static, m = n_mesh: out = [M (n x n, row-major), "
          "r (n), A (m x n), a (m)]; the rest state q solves M q = r, the static mesh forces are A q + a"),
)
"""The fields of ``gs_model``, in order."""

MODEL_GETTER = Function("const gs_model *", ())
"""The type of the one symbol a model exports, ``gearsym_<model>_model``."""


def model_getter(name: str) -> str:
    """The exported name of model ``name``'s table getter."""
    return f"gearsym_{name}_model"


INTEGRATOR_ARGS: tuple[Arg, ...] = (
    _a("m", "const gs_model *", "the model's table"),
    _a("t0", "double", "start time"),
    _a("t1", "double", "end time (> t0)"),
    _a("nsteps", "int", "equal grid steps over [t0, t1] (gs_dp45: the recording grid)"),
    _a("y", "double *", "n_state: the start state in, the end state out"),
    _a("p", "const double *", "n_param + n_derived: the parameters, prepared"),
    _a("Phi", "double *", "n_state x n_state row-major: Phi(t0) in, Phi(t1) out; NULL: no variational equations"),
    _a("rec", "double *", "(nsteps / e + 1) x n_state, e = opt[GS_OPT_RECORD_EVERY] (1 unless set): the state at "
                          "every e-th grid point; NULL: none"),
    _a("logs", "double *", "(nsteps / opt[GS_OPT_RENORM]) x n_state: the renormalisation logs; NULL: none"),
    _a("elog", "double *", "elog_cap x (3 + n_state): one row (time, surface, new side, state) per crossing"),
    _a("elog_cap", "int", "rows of elog"),
    _a("side", "int *", "n_switching: the start's sides in when side[0] != 0 (else read from y), the end's out"),
    _a("opt", "const double *", "GS_N_OPT run settings (GS_OPT_*)"),
    _a("info", "double *", "GS_N_INFO results (GS_INFO_*)"),
)
"""The arguments of ``gs_rk4`` and ``gs_dp45``, in order."""

LANE_ARGS: tuple[Arg, ...] = (
    _a("m", "const gs_model *", "the model's table"),
    _a("lanes", "int", "lanes in the block (>= 1)"),
    _a("t0", "const double *", "lanes: each lane's start time"),
    _a("t1", "const double *", "lanes: each lane's end time (> its t0)"),
    _a("nsteps", "int", "equal grid steps over each lane's [t0, t1]"),
    _a("y", "double *", "lanes x n_state: the start states in, the end states out"),
    _a("p", "const double *", "lanes x p_stride: each lane's parameters, prepared"),
    _a("p_stride", "int", "doubles from one lane's p to the next (0: every lane reads the same p)"),
    _a("Phi", "double *", "lanes x n_state x n_state: as gs_rk4's, per lane; NULL: no variational equations"),
    _a("rec", "double *", "lanes x (nsteps / e + 1) x n_state, e as gs_rk4's; NULL: none"),
    _a("logs", "double *", "lanes x (nsteps / opt[GS_OPT_RENORM]) x n_state; NULL: none"),
    _a("elog", "double *", "lanes x elog_cap x (3 + n_state); NULL: none"),
    _a("elog_cap", "int", "rows of elog per lane"),
    _a("side", "int *", "lanes x max(n_switching, 1): as gs_rk4's side, per lane"),
    _a("opt", "const double *", "GS_N_OPT run settings, shared by the lanes"),
    _a("info", "double *", "lanes x GS_N_INFO: each lane's results (its status in GS_INFO_STATUS)"),
)
"""The arguments of ``gs_rk4_lanes``, in order: ``gs_rk4``'s, one block per lane, lane after lane."""

ENTRY_POINTS: tuple[EntryPoint, ...] = (
    EntryPoint("gs_layout", Function("int", (_a("fingerprint", "const char **", "receives GS_ABI_FINGERPRINT"),)),
               "the definition the library was built from: returns GS_ABI_VERSION"),
    EntryPoint("gs_rk4", Function("int", INTEGRATOR_ARGS),
               "fixed-step RK4 with located events and saltation; returns a status (GS_OK ...)"),
    EntryPoint("gs_dp45", Function("int", INTEGRATOR_ARGS),
               "adaptive Dormand-Prince 5(4) with the same events; returns a status"),
    EntryPoint("gs_rk4_lanes", Function("int", LANE_ARGS),
               "gs_rk4 on each of a block of lanes (each its own start, parameters, sides, events and status, "
               "the same grid steps); returns the number of lanes that did not end GS_OK, or -GS_BAD_ARGUMENTS"),
)
"""The functions the integrators (``templates/c/integrate.c``) export."""

OPT_SLOTS: tuple[Slot, ...] = (
    Slot("MODE", "0: located events; 1: the papers' step/10 method"),
    Slot("SALTATION", "1: apply the saltation matrix to Phi at a crossing"),
    Slot("RTOL", "gs_dp45's relative tolerance"),
    Slot("ATOL", "gs_dp45's absolute tolerance"),
    Slot("EVENTS_PER_STEP", "crossings allowed in one step before the run stops as chattering"),
    Slot("GRAZING", "a crossing with |n.F| < this |n| |F| is counted as grazing"),
    Slot("PLAIN", "1: every step through the general loop (no glide), for tests"),
    Slot("RENORM", "grid steps per renormalisation of Phi; 0: none"),
    Slot("RECORD_EVERY", "grid steps between two recorded points (a divisor of nsteps); 0 or 1: every point"),
)
"""The run settings in ``opt[]``, in order."""

INFO_SLOTS: tuple[Slot, ...] = (
    Slot("STATUS", "the status returned"),
    Slot("EVENTS", "located crossings"),
    Slot("EVALS", "field evaluations"),
    Slot("STEPS", "steps (gs_dp45: accepted steps)"),
    Slot("SURFACE", "the surface of a failure, or -1"),
    Slot("TIME", "the time of a failure"),
    Slot("GRAZING", "near-grazing crossings"),
    Slot("LOGGED", "rows written to elog"),
    Slot("GLIDED", "steps taken by the glide"),
)
"""What an integrator reports in ``info[]``, in order."""

STATUSES: tuple[StatusCode, ...] = (
    StatusCode("OK", 0, "ok"),
    StatusCode("DIVERGED", 1, "diverged"),
    StatusCode("NO_MEMORY", 2, "no memory"),
    StatusCode("UNDERFLOW", 3, "step size underflow"),
    StatusCode("SLIDING", 4, "sliding"),
    StatusCode("CHATTER", 5, "chattering"),
    StatusCode("STALLED", 6, "stalled"),
    StatusCode("BAD_ARGUMENTS", 7, "bad arguments"),
)
"""How an integration ends."""

Status = IntEnum("Status", [(s.name, s.code) for s in STATUSES])
"""The return codes as Python values (``Status.SLIDING``)."""
Opt = IntEnum("Opt", [(s.name, k) for k, s in enumerate(OPT_SLOTS)])
"""The index of each ``opt[]`` slot (``Opt.RENORM``)."""
Info = IntEnum("Info", [(s.name, k) for k, s in enumerate(INFO_SLOTS)])
"""The index of each ``info[]`` slot (``Info.EVENTS``)."""
STATUS_NAMES: dict[int, str] = {s.code: s.text for s in STATUSES}
"""The word for each status (``"chattering"``), as errors report it."""


def _type_text(ctype: str | Function) -> object:
    if isinstance(ctype, Function):
        return {"returns": ctype.returns, "args": [[a.name, a.ctype] for a in ctype.args]}
    return ctype


def definition() -> dict:
    """The whole definition as plain data: names, order and types of everything above (no comments)."""
    return {
        "version": ABI_VERSION,
        "table": [[f.name, _type_text(f.ctype)] for f in TABLE],
        "model_getter": _type_text(MODEL_GETTER),
        "entry_points": [[e.name, _type_text(e.function)] for e in ENTRY_POINTS],
        "opt": [s.name for s in OPT_SLOTS],
        "info": [s.name for s in INFO_SLOTS],
        "status": [[s.name, s.code, s.text] for s in STATUSES],
    }


def fingerprint() -> str:
    """``"<version>:<sha256>"`` of :func:`definition`: what ``gs_layout`` of a library built from it reports."""
    text = json.dumps(definition(), sort_keys=True, separators=(",", ":"))
    return f"{ABI_VERSION}:{hashlib.sha256(text.encode('utf-8')).hexdigest()}"


# --- the C header ------------------------------------------------------------------------------------

HEADER_NAME = "gearsym_model.h"

_PREAMBLE = """\
The C ABI between a generated gearsym model and the integrators.

Generated from gearsym/abi.py (ABI version {version}); do not edit. Every build
renders it afresh from that definition; `gearsym generate` writes the copy
committed as generated/gearsym_model.h, which `gearsym generate --check`
keeps current.

A generated model.c exports exactly one symbol, `gearsym_<model>_model`,
returning a table of this type; every function in it is static in that
file, so several models link into one program. The integrators
(templates/c/integrate.c) take such a table and know nothing else of the
model. Nothing here holds global state: every buffer comes from the caller.

Sides: a model with n_switching surfaces h_k(t, y) is evaluated for a side
vector side[k] = +1 (h_k > 0 side) or -1, never from the state of a
Runge-Kutta stage. Passing side = NULL reads the sides from the state.

Excitations: the time functions of a model (stiffness shape, errors, torque
fluctuation) are the n_excite values that excite(t, p, ex) computes. The
field and surface functions take them precomputed (an integrator on a fixed
grid tabulates them once per forcing period); ex = NULL computes them at t.

gs_layout reports GS_ABI_FINGERPRINT, the digest of the whole definition
(names, order and types); the loader refuses a library whose fingerprint is
not its own before it reads the table."""


def _declare(ctype: str, name: str) -> str:
    return f"{ctype}{name}" if ctype.endswith("*") else f"{ctype} {name}"


def _params(args: tuple[Arg, ...]) -> str:
    return ", ".join(_declare(a.ctype, a.name) for a in args) or "void"


def _comment(text: str) -> str:
    return text.replace("*/", "* /")


def c_header() -> str:
    """The text of ``gearsym_model.h``, rendered from the definition."""
    lines = ["/* " + _comment(line).rstrip() if k == 0 else (" * " + _comment(line)).rstrip()
             for k, line in enumerate(_PREAMBLE.format(version=ABI_VERSION).splitlines())]
    lines += [" */", "#ifndef GEARSYM_MODEL_H", "#define GEARSYM_MODEL_H", "",
              f"#define GS_ABI_VERSION {ABI_VERSION}", f'#define GS_ABI_FINGERPRINT "{fingerprint()}"', "",
              "/* how an integration ends: the integrators' return codes */"]
    lines += [f"#define GS_{s.name} {s.code}  /* {_comment(s.text)} */" for s in STATUSES]
    for title, prefix, slots in (("opt[]: the run settings", "GS_OPT_", OPT_SLOTS),
                                 ("info[]: what happened", "GS_INFO_", INFO_SLOTS)):
        lines += ["", f"/* {title} */"]
        lines += [f"#define {prefix}{s.name} {k}  /* {_comment(s.doc)} */" for k, s in enumerate(slots)]
        lines.append(f"#define GS_N_{prefix[3:-1]} {len(slots)}")
    lines += ["", "typedef struct gs_model {"]
    for f in TABLE:
        lines.append(f"    /* {_comment(f.doc)} */")
        if isinstance(f.ctype, Function):
            lines.append(f"    {_declare(f.ctype.returns, '(*' + f.name + ')')}({_params(f.ctype.args)});")
        else:
            lines.append(f"    {_declare(f.ctype, f.name)};")
    lines += ["} gs_model;", "", "/* the integrators' arguments, as integrate.c defines gs_rk4 and gs_dp45: */"]
    lines += [f"/*   {_declare(a.ctype, a.name)}: {_comment(a.doc)} */" for a in INTEGRATOR_ARGS]
    lines += [f"#define GS_INTEGRATOR_PARAMS {_params(INTEGRATOR_ARGS)}", "",
              "/* gs_rk4_lanes's arguments: */"]
    lines += [f"/*   {_declare(a.ctype, a.name)}: {_comment(a.doc)} */" for a in LANE_ARGS]
    lines += ["",
              "/* the functions the integrators export */"]
    for e in ENTRY_POINTS:
        params = "GS_INTEGRATOR_PARAMS" if e.function.args == INTEGRATOR_ARGS else _params(e.function.args)
        lines += [f"/* {_comment(e.doc)} */", f"{_declare(e.function.returns, e.name)}({params});"]
    lines += ["", "#endif", ""]
    return "\n".join(lines)
