"""Compiled systems: generated code loaded behind one small interface.

A :class:`System` evaluates ``rhs``, ``jacobian`` and ``switching`` with
numpy arrays, whichever backend runs underneath: the C library (loaded with
ctypes) or the generated Python twin. Parameters are runtime inputs, so
:meth:`System.with_params` gives a new parameter set without recompiling.
The engine sees only this module; it never imports sympy.
"""

from __future__ import annotations

import ctypes
import json
import types
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from gearsym.compile.cache import cache_key, cached_library
from gearsym.compile.cc import FLAGS, compile_shared, find_compiler, warn_no_compiler
from gearsym.errors import ParameterError

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


class CLibrary:
    """The generated C kernel, loaded with ctypes."""

    kind = "c"

    def __init__(self, path: Path):
        self.path = Path(path)
        lib = ctypes.CDLL(str(self.path))
        for name in ("rhs", "jac", "switching"):
            getattr(lib, name).argtypes = [ctypes.c_double, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P]
            getattr(lib, name).restype = None
        lib.rhs_jac.argtypes = [ctypes.c_double, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P]
        lib.prepare.argtypes = [_DOUBLE_P]
        lib.period.argtypes = [_DOUBLE_P]
        lib.period.restype = ctypes.c_double
        lib.time_events.argtypes = [_DOUBLE_P, _DOUBLE_P]
        lib.gs_rk4.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_int, _DOUBLE_P, _DOUBLE_P,
                               _DOUBLE_P, ctypes.c_int, _DOUBLE_P, _DOUBLE_P]
        lib.gs_rk4.restype = ctypes.c_int
        lib.gs_dp45.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_double, _DOUBLE_P,
                                _DOUBLE_P, _DOUBLE_P, ctypes.c_int, _DOUBLE_P]
        lib.gs_dp45.restype = ctypes.c_int
        lib.gearsym_names.restype = ctypes.c_char_p
        lib.gearsym_model_hash.restype = ctypes.c_char_p
        self.lib = lib
        self.names = json.loads(lib.gearsym_names().decode())
        self.model_hash = lib.gearsym_model_hash().decode()
        self.n_time_events = lib.gearsym_n_time_events()
        self.n_derived = lib.gearsym_n_derived()

    @staticmethod
    def _ptr(a: np.ndarray):
        return a.ctypes.data_as(_DOUBLE_P)

    def call(self, name: str, t: float, y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
        getattr(self.lib, name)(t, self._ptr(y), self._ptr(p), self._ptr(out))

    def prepare(self, p: np.ndarray) -> None:
        self.lib.prepare(self._ptr(p))

    def period(self, p: np.ndarray) -> float:
        return self.lib.period(self._ptr(p))

    def time_events(self, p: np.ndarray, out: np.ndarray) -> None:
        self.lib.time_events(self._ptr(p), self._ptr(out))


class PyLibrary:
    """The generated Python twin, executed as a fresh module."""

    kind = "python"

    def __init__(self, source: str, name: str):
        module = types.ModuleType(f"gearsym_generated_{name}")
        exec(compile(source, f"<generated {name}/model.py>", "exec"), module.__dict__)  # noqa: S102 - our own output
        self.module = module
        self.names = {"state": module.STATE_NAMES, "param": module.PARAM_NAMES, "switching": module.SWITCHING_NAMES}
        self.model_hash = module.MODEL_HASH
        self.n_time_events = module.N_TIME_EVENTS
        self.n_derived = module.N_DERIVED

    def call(self, name: str, t: float, y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
        getattr(self.module, name)(float(t), y, p, out)

    def prepare(self, p: np.ndarray) -> None:
        self.module.prepare(p)

    def period(self, p: np.ndarray) -> float:
        return float(self.module.period(p))

    def time_events(self, p: np.ndarray, out: np.ndarray) -> None:
        self.module.time_events(p, out)


def integrator_source() -> str:
    """The shipped C integrators (``templates/c/integrate.c``), compiled beside every model."""
    from gearsym.paths import templates_dir

    return (templates_dir() / "c" / "integrate.c").read_text(encoding="utf-8")


def load_c(c_source: str) -> tuple[CLibrary, bool] | None:
    """Compile (or take from the cache) and load a C kernel with the integrators; ``None`` without a compiler.

    Returns the library and whether the compiler ran.
    """
    found = find_compiler()
    if found is None:
        return None
    compiler, version = found
    sources = {"model.c": c_source, "integrate.c": integrator_source()}
    key = cache_key("\0".join(sources.values()), compiler, version, FLAGS)
    path, built = cached_library(key, lambda target: compile_shared(sources, target, compiler))
    return CLibrary(path), built


@dataclass(frozen=True)
class System:
    """A compiled model with one parameter set.

    Attributes
    ----------
    name, model_hash : str
        The model and the hash of the form it was generated from.
    backend : str
        ``"c"`` or ``"python"``.
    state_names, param_names, switching_names : tuple of str
    params : dict
        The parameter values in use.

    Examples
    --------
    >>> import gearsym
    >>> system = gearsym.load_model("kahraman_sdof").compile(backend="python")
    >>> system.rhs(0.0, [1.5, 0.0]).shape
    (2,)
    >>> round(system.with_params(omega=0.8).forcing_period, 6)
    7.853982
    """

    name: str
    model_hash: str
    library: CLibrary | PyLibrary = field(repr=False)
    state_names: tuple[str, ...]
    param_names: tuple[str, ...]
    switching_names: tuple[str, ...]
    params: dict[str, float]
    p: np.ndarray = field(repr=False)
    check: Callable[[dict[str, float]], None] | None = field(default=None, repr=False)

    @property
    def backend(self) -> str:
        return self.library.kind

    @property
    def n_state(self) -> int:
        return len(self.state_names)

    @property
    def forcing_period(self) -> float | None:
        """The forcing period in the model's time, or ``None`` for an autonomous system."""
        value = self.library.period(self.p)
        return value if value > 0 else None

    def _state(self, y) -> np.ndarray:
        y = np.ascontiguousarray(y, dtype=float)
        if y.shape != (self.n_state,):
            raise ParameterError(f"the state must have {self.n_state} entries ({', '.join(self.state_names)}), "
                                 f"not shape {y.shape}")
        return y

    def rhs(self, t: float, y) -> np.ndarray:
        """``dy/dt`` at ``(t, y)``."""
        out = np.empty(self.n_state)
        self.library.call("rhs", float(t), self._state(y), self.p, out)
        return out

    def jacobian(self, t: float, y) -> np.ndarray:
        """``dF/dy`` at ``(t, y)``, exact in the region that ``y`` lies in."""
        out = np.empty(self.n_state * self.n_state)
        self.library.call("jac", float(t), self._state(y), self.p, out)
        return out.reshape(self.n_state, self.n_state)

    def switching(self, t: float, y) -> np.ndarray:
        """The switching functions ``h(t, y)``; a sign change marks a region change."""
        out = np.empty(len(self.switching_names))
        self.library.call("switching", float(t), self._state(y), self.p, out)
        return out

    def time_events(self) -> list[tuple[float, float]]:
        """``(rate, offset)`` pairs: the excitation jumps at ``rate*t = offset + 2 pi k``."""
        out = np.empty(2 * self.library.n_time_events)
        self.library.time_events(self.p, out)
        return [(out[2 * k], out[2 * k + 1]) for k in range(self.library.n_time_events)]

    def with_params(self, **changes: float) -> "System":
        """A new parameter set on the same compiled code (no recompilation)."""
        return replace(self, **_parameter_vector(self.library, self.param_names, self.params, changes, self.check))


def _parameter_vector(library, names, current, changes, check) -> dict:
    unknown = [k for k in changes if k not in names]
    if unknown:
        raise ParameterError([f"'{k}' is not a parameter of this model (parameters: {', '.join(names)})"
                              for k in unknown])
    params = dict(current) | {k: float(v) for k, v in changes.items()}
    missing = [k for k in names if k not in params]
    if missing:
        raise ParameterError([f"no value for the parameter '{k}'" for k in missing])
    if check is not None:
        check(params)
    p = np.zeros(len(names) + library.n_derived)
    p[: len(names)] = [params[k] for k in names]
    library.prepare(p)
    return {"params": params, "p": p}


def build_system(bundle, *, backend: str, params: dict[str, float], check=None) -> System:
    """Load a :class:`~gearsym.codegen.render.CodeBundle` with the requested backend."""
    if backend not in ("c", "python"):
        raise ParameterError(f"backend must be 'c' or 'python', not {backend!r}")
    library = None
    if backend == "c":
        loaded = load_c(bundle.c_source)
        if loaded is None:
            warn_no_compiler()
        else:
            library = loaded[0]
    if library is None:
        library = PyLibrary(bundle.py_source, bundle.name)
    names = tuple(library.names["state"]), tuple(library.names["param"]), tuple(library.names["switching"])
    vector = _parameter_vector(library, names[1], {}, params, check)
    return System(bundle.name, bundle.model_hash, library, *names, vector["params"], vector["p"], check)
