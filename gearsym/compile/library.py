"""The two backends behind a :class:`~gearsym.compile.system.System`: the C library and the generated Python module.

Each owns its integrator call (``integrate``): the C integrators, or the Python oracle
(:mod:`gearsym.compile.oracle`).

A C library is loaded only after the cache has checked its bytes, its
exports and what the loader would run (:mod:`gearsym.compile.cache`,
:mod:`gearsym.compile.verify`), and what is loaded is a private copy of those
very bytes (:mod:`gearsym.compile.image`). It is kept only if its ABI version
and its fingerprint are those of :mod:`gearsym.abi`, its model hash is the model's
and its metadata is consistent. A library that fails these checks is
unloaded and rebuilt once; a second failure is a
:class:`~gearsym.errors.CompileError`.
"""

from __future__ import annotations

import ctypes
import json
import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gearsym.abi import (ABI_VERSION, ENTRY_POINTS, HEADER_NAME, INTEGRATOR_ARGS, LANE_ARGS, Opt, c_header,
                         fingerprint, model_getter)
from gearsym.compile.cache import cache_key, cached_library, say
from gearsym.compile.cc import FLAGS, compile_shared, find_compiler
from gearsym.compile.ctable import DOUBLE_P, INT_P, bind, in_order
from gearsym.compile.image import open_image
from gearsym.compile.integrator import checked_call, checked_lanes
from gearsym.compile.verify import Verified, digest, inspect_library
from gearsym.errors import CompileError


class LibraryMismatch(Exception):
    """A loaded library that is not the one asked for; ``reason`` reads after its path."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


def _unload(lib: ctypes.CDLL) -> None:
    """Drop this process's reference to ``lib``, so the same path can be loaded afresh after a rebuild."""
    import _ctypes

    close = getattr(_ctypes, "dlclose", None) or getattr(_ctypes, "FreeLibrary", None)
    if close is not None:
        close(lib._handle)


class CLibrary:
    """A generated C model and the integrators, loaded with ctypes.

    The library exports the model's table (``gearsym_<model>_model``, see
    :mod:`gearsym.abi`) and the integrators ``gs_rk4`` and ``gs_dp45``, which
    take that table; :meth:`integrate` calls them.

    Parameters
    ----------
    verified : Verified
        A library the cache has checked; its checked bytes are what is loaded.
    name : str
        The model's name, which names its table.
    model_hash : str, optional
        The hash the library must report; not compared when ``None``.

    Raises
    ------
    LibraryMismatch
        The library cannot be loaded, lacks a gearsym symbol, has another ABI
        version or model hash, or has inconsistent metadata. It is unloaded
        first.
    """

    kind = "c"
    source: str | None = None
    """The C source it was built from, when known (a worker that lacks the file rebuilds from it)."""

    def __init__(self, verified: Verified, name: str, *, model_hash: str | None = None):
        if not isinstance(verified, Verified):
            raise TypeError(f"CLibrary loads a Verified library, not {type(verified).__name__}")
        self.path = verified.path
        self.digest = verified.digest
        self.name = name
        try:
            lib = open_image(verified)
        except OSError as exc:
            raise LibraryMismatch(f"cannot be loaded ({exc})") from None
        try:
            self._bind(lib, name, model_hash)
        except AttributeError as exc:
            _unload(lib)
            raise LibraryMismatch(f"lacks a gearsym symbol ({exc})") from None
        except LibraryMismatch:
            _unload(lib)
            raise
        self.lib = lib

    def _bind(self, lib: ctypes.CDLL, name: str, model_hash: str | None) -> None:
        bind(lib, name)
        # gs_layout first, before anything reads the table: a library of gearsym 0.1's ABI 4 wrote two ints here
        # (room is left for them) and reported 4; one of another definition reports another fingerprint
        reported = (ctypes.c_char_p * 4)()
        if (found := lib.gs_layout(reported)) != ABI_VERSION:
            raise LibraryMismatch(f"has integrators of ABI version {found}, not {ABI_VERSION}")
        expected = fingerprint()
        if (got := (reported[0] or b"").decode("ascii", "replace")) != expected:
            raise LibraryMismatch(f"was built from another ABI definition (fingerprint {got!r}, not {expected!r})")
        getter = getattr(lib, model_getter(name))
        table_ptr = getter()
        if not table_ptr:
            raise LibraryMismatch("returns no model table")
        table = table_ptr.contents
        if table.abi_version != ABI_VERSION:
            raise LibraryMismatch(f"has ABI version {table.abi_version}, not {ABI_VERSION}")
        found_hash = (table.model_hash or b"").decode("ascii", "replace")
        if model_hash is not None and found_hash != model_hash:
            raise LibraryMismatch(f"holds model hash {found_hash!r}, not the model's {model_hash!r}")
        try:
            names = json.loads((table.names_json or b"").decode())
        except (UnicodeDecodeError, ValueError):
            raise LibraryMismatch("has unreadable metadata (names)") from None
        counts = {"state": table.n_state, "param": table.n_param, "switching": table.n_switching,
                  "derived": table.n_derived}
        for key, count in counts.items():
            if not isinstance(names.get(key), list) or len(names[key]) != count:
                raise LibraryMismatch(f"has inconsistent metadata ({count} {key} entries, names {names.get(key)!r})")
        self.table_ptr, self.table = table_ptr, table
        self.abi_version = table.abi_version
        self.names = names
        self.model_hash = found_hash
        self.n_state = table.n_state
        self.n_param = table.n_param
        self.n_time_events = table.n_time_events
        self.n_derived = table.n_derived
        self.n_switching = table.n_switching
        self.n_excite = table.n_excite
        self.n_mesh = table.n_mesh
        self.n_static = table.n_static
        if not isinstance(names.get("mesh"), list) or len(names["mesh"]) != self.n_mesh:
            raise LibraryMismatch(f"has inconsistent metadata ({self.n_mesh} mesh entries, names {names.get('mesh')!r})")
        self.n_ratios = table.n_ratios
        self.ratio_names = tuple(str(r) for r in names.get("ratios", ()))
        if len(self.ratio_names) != self.n_ratios:
            raise LibraryMismatch(f"has inconsistent metadata ({self.n_ratios} ratios, names {self.ratio_names!r})")

    @staticmethod
    def _ptr(a: np.ndarray | None):
        return None if a is None else a.ctypes.data_as(DOUBLE_P)

    def integrate(self, *, method: str, t0: float, t1: float, steps: int, y: np.ndarray, p: np.ndarray,
                  phi: np.ndarray | None, record: np.ndarray | None, logs: np.ndarray | None,
                  event_log: np.ndarray | None, side: np.ndarray, options: Mapping[Opt, float]
                  ) -> tuple[int, np.ndarray]:
        """One call of ``gs_rk4`` or ``gs_dp45`` over ``[t0, t1]``; the arrays are read and written in place.

        The arguments are those of :data:`gearsym.abi.INTEGRATOR_ARGS`, checked
        first (:func:`gearsym.compile.integrator.checked_call`): ``phi``
        (``Phi``), ``record`` (``rec``), ``logs``, ``event_log`` (``elog``, its
        rows the capacity), ``side`` and ``options`` (the ``opt[]`` slots by
        :class:`gearsym.abi.Opt`, the others 0).

        Returns
        -------
        (int, ndarray)
            The status (:class:`gearsym.abi.Status`) and ``info[]`` (by :class:`gearsym.abi.Info`).

        Raises
        ------
        ArgumentError
            An array of the wrong type, shape or layout, or an unknown method.
        """
        opt, info = checked_call(self, method=method, steps=steps, y=y, p=p, phi=phi, record=record, logs=logs,
                                 event_log=event_log, side=side, options=options, methods=("rk4", "dp45"))
        ptr = self._ptr
        # by the definition's argument names, passed in its order
        values = {"m": self.table_ptr, "t0": float(t0), "t1": float(t1), "nsteps": int(steps), "y": ptr(y),
                  "p": ptr(p), "Phi": ptr(phi), "rec": ptr(record), "logs": ptr(logs), "elog": ptr(event_log),
                  "elog_cap": 0 if event_log is None else len(event_log), "side": side.ctypes.data_as(INT_P),
                  "opt": ptr(opt), "info": ptr(info)}
        status = getattr(self.lib, f"gs_{method}")(*in_order(values, INTEGRATOR_ARGS))
        return int(status), info

    def integrate_lanes(self, *, t0: np.ndarray, t1: np.ndarray, steps: int, y: np.ndarray, p: np.ndarray,
                        phi: np.ndarray | None, record: np.ndarray | None, logs: np.ndarray | None,
                        event_log: np.ndarray | None, side: np.ndarray, options: Mapping[Opt, float]
                        ) -> tuple[int, np.ndarray]:
        """One call of ``gs_rk4_lanes``: :meth:`integrate` with ``method="rk4"`` on each of a block of lanes.

        Every array has the lanes as its first axis, then one lane's shape
        (:func:`gearsym.compile.integrator.checked_lanes`); ``p`` is one lane's
        parameters, shared by all, or one row per lane. Each lane's result is
        what :meth:`integrate` gives on it alone, to the bit.

        Returns
        -------
        (int, ndarray)
            How many lanes did not end ``Status.OK``, and ``info[]`` of each lane, shape ``(lanes, len(Info))``.

        Raises
        ------
        ArgumentError
            An array of the wrong type, shape or layout.
        """
        lanes = len(y) if isinstance(y, np.ndarray) and y.ndim == 2 else 0
        p_stride = 0 if isinstance(p, np.ndarray) and p.ndim == 1 else self.n_param + self.n_derived
        opt, info = checked_lanes(self, lanes=lanes, steps=steps, t0=t0, t1=t1, y=y, p=p, p_stride=p_stride,
                                  phi=phi, record=record, logs=logs, event_log=event_log, side=side, options=options)
        ptr = self._ptr
        values = {"m": self.table_ptr, "lanes": lanes, "t0": ptr(t0), "t1": ptr(t1), "nsteps": int(steps),
                  "y": ptr(y), "p": ptr(p), "p_stride": p_stride, "Phi": ptr(phi), "rec": ptr(record),
                  "logs": ptr(logs), "elog": ptr(event_log),
                  "elog_cap": 0 if event_log is None else event_log.shape[1], "side": side.ctypes.data_as(INT_P),
                  "opt": ptr(opt), "info": ptr(info)}
        failed = self.lib.gs_rk4_lanes(*in_order(values, LANE_ARGS))
        if failed < 0:   # the checks above make this a gearsym bug, not a user error
            raise CompileError(f"gs_rk4_lanes refused its block (status {-failed}) after the checks passed")
        return int(failed), info

    def field(self, t: float, y: np.ndarray, p: np.ndarray, side: np.ndarray | None, dy: np.ndarray | None,
              J: np.ndarray | None) -> None:
        side_p = None if side is None else side.ctypes.data_as(INT_P)
        self.table.field(t, self._ptr(y), self._ptr(p), None, side_p, self._ptr(dy), self._ptr(J))

    def switching(self, t: float, y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
        self.table.switching(t, self._ptr(y), self._ptr(p), None, self._ptr(out))

    def excite(self, t: float, p: np.ndarray) -> np.ndarray:
        out = np.empty(self.n_excite)
        if self.n_excite:
            self.table.excite(t, self._ptr(p), self._ptr(out))
        return out

    def switching_jac(self, t: float, y: np.ndarray, p: np.ndarray, dhdy: np.ndarray, dhdt: np.ndarray) -> None:
        self.table.switching_jac(t, self._ptr(y), self._ptr(p), None, self._ptr(dhdy), self._ptr(dhdt))

    def prepare(self, p: np.ndarray) -> None:
        self.table.prepare(self._ptr(p))

    def mesh(self, t: float, y: np.ndarray, p: np.ndarray, side: np.ndarray | None, out: np.ndarray) -> None:
        side_p = None if side is None else side.ctypes.data_as(INT_P)
        self.table.mesh(t, self._ptr(y), self._ptr(p), None, side_p, self._ptr(out))

    def mesh_rows(self, times: np.ndarray, rows: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
        """:meth:`mesh` at each ``(times[k], rows[k])`` into ``out[k]``, each sample on its own sides: ``rows`` of
        shape ``(m, n)`` and ``out`` of shape ``(m, 3 n_mesh)``, both C-contiguous float64 (the caller checks)."""
        fn, pp, n, w = self.table.mesh, self._ptr(p), rows.shape[1], out.shape[1]
        y0, o0 = rows.ctypes.data, out.ctypes.data
        for k in range(len(times)):   # a pointer into each row: no array view per sample
            fn(float(times[k]), ctypes.cast(y0 + 8 * n * k, DOUBLE_P), pp, None, None,
               ctypes.cast(o0 + 8 * w * k, DOUBLE_P))

    def static_load(self, p: np.ndarray, out: np.ndarray) -> None:
        self.table.static_load(self._ptr(p), self._ptr(out))

    def period(self, p: np.ndarray) -> float:
        return self.table.period(self._ptr(p))

    def ratios(self, p: np.ndarray) -> np.ndarray:
        out = np.empty(self.n_ratios)
        if self.n_ratios:
            self.table.ratios(self._ptr(p), self._ptr(out))
        return out

    def time_events(self, p: np.ndarray, out: np.ndarray) -> None:
        self.table.time_events(self._ptr(p), self._ptr(out))


class PyLibrary:
    """The generated Python module (the readable twin of ``model.c``), executed as a fresh module, with the oracle.

    Raises
    ------
    CompileError
        The module does not run, or its ``MODEL_HASH`` is not ``model_hash``.
    """

    kind = "python"

    def __init__(self, source: str, name: str, *, model_hash: str | None = None):
        module = types.ModuleType(f"gearsym_generated_{name}")
        try:
            exec(compile(source, f"<generated {name}/model.py>", "exec"), module.__dict__)  # noqa: S102 - our own
        except Exception as exc:  # generated code that does not run is a gearsym bug, reported as such
            raise CompileError(f"the generated Python module of '{name}' does not run "
                               f"({type(exc).__name__}: {exc})") from None
        found = getattr(module, "MODEL_HASH", None)
        if model_hash is not None and found != model_hash:
            raise CompileError(f"the generated Python module of '{name}' holds model hash {found!r}, "
                               f"not the model's {model_hash!r}")
        if getattr(module, "ABI_VERSION", None) != ABI_VERSION:
            raise CompileError(f"the generated Python module of '{name}' has ABI version "
                               f"{getattr(module, 'ABI_VERSION', None)!r}, not {ABI_VERSION}")
        self.module = module
        self.source = source
        self.name = name
        self.abi_version = module.ABI_VERSION
        self.names = {"state": module.STATE_NAMES, "param": module.PARAM_NAMES, "switching": module.SWITCHING_NAMES,
                      "mesh": module.MESH_NAMES}
        self.model_hash = found
        self.n_state = module.N_STATE
        self.n_param = module.N_PARAM
        self.n_time_events = module.N_TIME_EVENTS
        self.n_derived = module.N_DERIVED
        self.n_switching = module.N_SWITCHING
        self.n_mesh = module.N_MESH
        self.n_static = module.N_STATIC
        self.n_ratios = module.N_RATIOS
        self.ratio_names = tuple(module.RATIO_NAMES)

    def integrate(self, *, method: str, t0: float, t1: float, steps: int, y: np.ndarray, p: np.ndarray,
                  phi: np.ndarray | None, record: np.ndarray | None, logs: np.ndarray | None,
                  event_log: np.ndarray | None, side: np.ndarray, options: Mapping[Opt, float]
                  ) -> tuple[int, np.ndarray]:
        """:meth:`CLibrary.integrate` on the Python oracle (:mod:`gearsym.compile.oracle`): RK4 only.

        Raises
        ------
        SettingsError
            ``method`` is not ``"rk4"``.
        ArgumentError
            As :meth:`CLibrary.integrate`.
        """
        from gearsym.compile.oracle import rk4

        if method != "rk4":
            from gearsym.errors import SettingsError

            raise SettingsError(f"method = {method!r} needs the C backend (no C compiler was found, "
                                "or backend='python' was asked for); use method = 'rk4'")
        opt, info = checked_call(self, method=method, steps=steps, y=y, p=p, phi=phi, record=record, logs=logs,
                                 event_log=event_log, side=side, options=options, methods=("rk4",))
        # the oracle's divergence is its status, not numpy's warnings on the user's terminal
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            status = rk4(self.module, p, t0=float(t0), t1=float(t1), steps=int(steps), y=y, phi=phi, record=record,
                         logs=logs, event_log=event_log, side=side, opt=opt, info=info)
        return status, info

    def integrate_lanes(self, *, t0: np.ndarray, t1: np.ndarray, steps: int, y: np.ndarray, p: np.ndarray,
                        phi: np.ndarray | None, record: np.ndarray | None, logs: np.ndarray | None,
                        event_log: np.ndarray | None, side: np.ndarray, options: Mapping[Opt, float]
                        ) -> tuple[int, np.ndarray]:
        """:meth:`CLibrary.integrate_lanes` on the oracle: :meth:`integrate` on each lane in turn."""
        lanes = len(y) if isinstance(y, np.ndarray) and y.ndim == 2 else 0
        p_stride = 0 if isinstance(p, np.ndarray) and p.ndim == 1 else self.n_param + self.n_derived
        checked_lanes(self, lanes=lanes, steps=steps, t0=t0, t1=t1, y=y, p=p, p_stride=p_stride, phi=phi,
                      record=record, logs=logs, event_log=event_log, side=side, options=options)
        infos, failed = [], 0
        for k in range(lanes):
            status, info = self.integrate(
                method="rk4", t0=float(t0[k]), t1=float(t1[k]), steps=steps, y=y[k], p=p if p_stride == 0 else p[k],
                phi=None if phi is None else phi[k], record=None if record is None else record[k],
                logs=None if logs is None else logs[k], event_log=None if event_log is None else event_log[k],
                side=side[k], options=options)
            infos.append(info)
            failed += status != 0
        return failed, np.array(infos)

    def field(self, t: float, y: np.ndarray, p: np.ndarray, side, dy, J) -> None:
        self.module.field(float(t), y, p, None if side is None else [int(s) for s in side], dy, J)

    def switching(self, t: float, y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
        self.module.switching(float(t), y, p, out)

    def excite(self, t: float, p: np.ndarray) -> np.ndarray:
        return np.array(self.module.gs_excite(float(t), p), dtype=float).ravel()

    def switching_jac(self, t: float, y: np.ndarray, p: np.ndarray, dhdy: np.ndarray, dhdt: np.ndarray) -> None:
        self.module.switching_jac(float(t), y, p, dhdy, dhdt)

    def prepare(self, p: np.ndarray) -> None:
        self.module.prepare(p)

    def mesh(self, t: float, y: np.ndarray, p: np.ndarray, side, out: np.ndarray) -> None:
        self.module.mesh(float(t), y, p, None if side is None else [int(s) for s in side], out)

    def mesh_rows(self, times: np.ndarray, rows: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
        for k in range(len(times)):
            self.module.mesh(float(times[k]), rows[k], p, None, out[k])

    def static_load(self, p: np.ndarray, out: np.ndarray) -> None:
        self.module.static_load(p, out)

    def period(self, p: np.ndarray) -> float:
        return float(self.module.period(p))

    def ratios(self, p: np.ndarray) -> np.ndarray:
        out = np.empty(self.n_ratios)
        self.module.ratios(p, out)
        return out

    def time_events(self, p: np.ndarray, out: np.ndarray) -> None:
        self.module.time_events(p, out)


def integrator_sources() -> dict[str, str]:
    """The shipped C integrators (``templates/c/integrate.c``) and the ABI header rendered from :mod:`gearsym.abi`."""
    from gearsym.paths import templates_dir

    return {"integrate.c": (templates_dir() / "c" / "integrate.c").read_text(encoding="utf-8"),
            HEADER_NAME: c_header()}


def library_sources(c_source: str) -> dict[str, str]:
    """What a model's library is compiled from: ``templates/c/unit.c``, one translation unit of the model and the
    integrators (which then call the model directly, inlined), with the ABI header beside them."""
    shipped = integrator_sources()
    from gearsym.paths import templates_dir

    return {"unit.c": (templates_dir() / "c" / "unit.c").read_text(encoding="utf-8"), "model_source.h": c_source,
            "integrate_source.h": shipped["integrate.c"], HEADER_NAME: shipped[HEADER_NAME]}


@dataclass(frozen=True)
class BuildPlan:
    """How the C library of one source is built and cached: its key, the build and the builder's name."""

    key: str
    build: Callable[[Path], None]
    builder: str


def c_build_plan(c_source: str) -> BuildPlan | None:
    """The :class:`BuildPlan` of a C kernel compiled with the integrators; ``None`` without a compiler."""
    found = find_compiler()
    if found is None:
        return None
    compiler, version = found
    sources = library_sources(c_source)

    def build(target: Path) -> None:
        compile_shared(sources, target, compiler)

    key = cache_key("\0".join(sources.values()), compiler, version, FLAGS)
    return BuildPlan(key, build, f"the C compiler {compiler}")


def load_c(c_source: str, name: str, *, model_hash: str | None = None) -> tuple[CLibrary, bool] | None:
    """Compile (or take from the cache) and load a C kernel with the integrators; ``None`` without a compiler.

    A cached library that loads but is not the right one (ABI version, model
    hash, metadata) is rebuilt once, saying why on stderr.

    Returns
    -------
    (CLibrary, bool) or None
        The library and whether the compiler ran.

    Raises
    ------
    CompileError
        The compiler failed or wrote no sound library, or the rebuilt library
        is still not the right one.
    """
    plan = c_build_plan(c_source)
    if plan is None:
        return None
    exports = library_exports(name)
    verified, built = cached_library(plan.key, plan.build, builder=plan.builder, exports=exports)
    try:
        return _with_source(CLibrary(verified, name, model_hash=model_hash), c_source), built
    except LibraryMismatch as bad:
        say(f"the library {verified.path} {bad.reason}; rebuilding it")
        verified, built = cached_library(plan.key, plan.build, builder=plan.builder, reject=verified.digest,
                                         exports=exports)
    try:
        return _with_source(CLibrary(verified, name, model_hash=model_hash), c_source), built
    except LibraryMismatch as again:
        raise CompileError(f"the library {verified.path} built by {plan.builder} {again.reason}, even after a "
                           "rebuild (a gearsym bug worth reporting)") from None


def library_exports(name: str) -> tuple[str, ...]:
    """The functions a model's library must export: its table's getter and the integrators."""
    return (model_getter(name), *(e.name for e in ENTRY_POINTS))


def _with_source(library: CLibrary, source: str) -> CLibrary:
    library.source = source
    return library


# --- reopening in another process (a System received by a worker) ----------------------------------

_reopened: dict[tuple, CLibrary | PyLibrary] = {}


def reopen_c(path: str | Path, name: str, model_hash: str | None, source: str | None) -> CLibrary:
    """The C library of a system pickled elsewhere: the same file if it is sound here, else rebuilt from ``source``.

    Each library is opened once per process. The file is used only if it
    passes the cache's checks (:func:`~gearsym.compile.verify.inspect_library`:
    its bytes match the SHA-256 recorded beside it, its exports, what the
    loader would run) and it holds the model hash; otherwise (another
    machine, a cleaned cache, a damaged entry) ``source`` is compiled into
    this process's cache, as :func:`load_c` does.

    Raises
    ------
    CompileError
        Neither the file nor the source gives a sound library.
    """
    memo = ("c", str(path), name, model_hash)
    if memo in _reopened:
        return _reopened[memo]  # type: ignore[return-value]
    path = Path(path)
    library = None
    found = inspect_library(path, path.with_suffix(".sha256"), exports=library_exports(name))
    if found.verified is not None:
        try:
            library = CLibrary(found.verified, name, model_hash=model_hash)
        except LibraryMismatch:
            library = None
    if library is None and source is not None:
        loaded = load_c(source, name, model_hash=model_hash)
        library = loaded[0] if loaded is not None else None
    if library is None:
        raise CompileError(f"the library {path} of '{name}' cannot be reopened in this process "
                           "(missing or changed, and no C source or compiler to rebuild it)")
    if library.source is None:
        library.source = source
    _reopened[memo] = library
    return library


def reopen_python(source: str, name: str, model_hash: str | None) -> PyLibrary:
    """The Python module of a system pickled elsewhere, executed once per process."""
    memo = ("python", digest(source.encode("utf-8")), name, model_hash)
    if memo not in _reopened:
        _reopened[memo] = PyLibrary(source, name, model_hash=model_hash)
    return _reopened[memo]  # type: ignore[return-value]
