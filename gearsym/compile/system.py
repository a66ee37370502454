"""Compiled systems: generated code loaded behind one small interface.

A :class:`System` evaluates ``rhs``, ``jacobian`` and ``switching`` with
numpy arrays, whichever backend runs underneath: the C library (loaded with
ctypes) or the generated Python twin. Parameters are runtime inputs, so
:meth:`System.with_params` gives a new parameter set without recompiling.
The engine sees only this module; it never imports sympy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from gearsym.compile.cc import warn_no_compiler
from gearsym.compile.inputs import parameter_values, state_vector, time_value
from gearsym.compile.library import CLibrary, PyLibrary, integrator_sources, load_c, reopen_c, reopen_python
from gearsym.errors import CompileError, NoMeshError, ParameterError, PhysicalUnitsError
from gearsym.periods import CommonPeriod, common_multiple

__all__ = ["System", "check_backend", "system_from_manifest", "CLibrary", "PyLibrary", "integrator_sources", "load_c"]

BACKENDS = ("c", "python")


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
    forced : bool
        Whether the model has a forcing period (checked finite and positive
        for every parameter set).

    A system pickles (for process pools and Dask workers): the receiving
    process reopens the same library file when it is sound there, or
    rebuilds it from the C source carried along (the Python twin is carried
    as its source), and gets the same parameters bit for bit.

    Examples
    --------
    >>> import gearsym
    >>> system = gearsym.load_system("kahraman_sdof", backend="python")
    >>> system.rhs(0.0, [1.5, 0.0]).shape
    (2,)
    >>> round(system.with_params(omega=0.8).forcing_period, 6)
    7.853982

    The forcing period is the **common period**: ``Q`` reference periods
    (:attr:`reference_period`, one period of the first mesh) over which every
    time function repeats, ``Q`` the least common multiple of the
    denominators of their frequency ratios (:mod:`gearsym.periods`). It is
    computed from the parameters in use, so :meth:`with_params` of a ratio
    gives the new one.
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
    forced: bool = field(default=False, repr=False)
    scales: dict[str, float] | None = field(default=None, repr=False)
    """The physical size of one unit of time (s), length (m) and force (N); ``None`` without physical parameters."""
    scales_missing: str = field(default="", repr=False)
    rpm_of: str = field(default="", repr=False)
    """The member whose shaft speed ``scales["rpm"]`` is of (the model file's ``operating.rpm_of``)."""

    @property
    def backend(self) -> str:
        return self.library.kind

    @property
    def n_state(self) -> int:
        return len(self.state_names)

    @property
    def reference_period(self) -> float | None:
        """``T``: one period of the first mesh (an ``ode`` model's declared ``period``), ``None`` when autonomous."""
        value = self.library.period(self.p)
        return value if value > 0 else None

    @property
    def common_period(self) -> CommonPeriod:
        """The frequency ratios of the time dependence at these parameters, read by the rule of
        :mod:`gearsym.periods`: the common multiple ``Q``, or why there is none (aperiodic forcing)."""
        key = (self.model_hash, self.backend, self.p.tobytes())
        found = _COMMON.get(key)
        if found is None:
            if len(_COMMON) > 1024:
                _COMMON.clear()
            ratios = self.library.ratios(self.p) if self.reference_period is not None else ()
            found = _COMMON[key] = common_multiple(ratios, self.library.ratio_names)
        return found

    @property
    def period_multiple(self) -> int | None:
        """``Q``: the forcing period in reference periods; ``None`` when autonomous or aperiodic."""
        return None if self.reference_period is None else self.common_period.multiple

    @property
    def forcing_period(self) -> float | None:
        """The forcing period: the common period ``Q T`` of all time functions; ``None`` when autonomous.

        For an aperiodic forcing (a ratio beyond the denominator limit) it is
        the reference period ``T``, the time unit of ``simulate`` and the time
        series; the periodic tools refuse such a system
        (:func:`gearsym.analysis.shooting.forcing_period_of`).
        """
        T = self.reference_period
        if T is None:
            return None
        q = self.common_period.multiple
        return T * q if q is not None else T

    def _inputs(self, t, y) -> tuple[float, np.ndarray]:
        return time_value(t), state_vector(y, self.state_names)

    def _sides(self, sides) -> np.ndarray | None:
        if sides is None:
            return None
        arr = np.asarray(sides)
        if arr.shape != (len(self.switching_names),) or not np.all(np.isin(arr, (-1, 1))):
            raise ParameterError(f"sides must be {len(self.switching_names)} values of +1 or -1 "
                                 f"(one per surface: {', '.join(self.switching_names) or 'none'}), not {sides!r}")
        return np.ascontiguousarray(arr, dtype=np.intc)

    def rhs(self, t: float, y, *, sides=None) -> np.ndarray:
        """``dy/dt`` at ``(t, y)``: for the sides of the surfaces that ``y`` lies on, or for the given ``sides``.

        ``sides`` (one +1 or -1 per switching surface) evaluates the field of
        that region even where ``y`` lies elsewhere: the integrators do this
        between crossings, and so does the saltation matrix at a crossing.

        Raises
        ------
        ParameterError
            ``t`` is not a finite real number, ``y`` is not ``n_state`` finite
            real numbers, or ``sides`` is not one +1/-1 per surface.
        """
        t, y = self._inputs(t, y)
        out = np.empty(self.n_state)
        self.library.field(t, y, self.p, self._sides(sides), out, None)
        return out

    def jacobian(self, t: float, y, *, sides=None) -> np.ndarray:
        """``dF/dy`` at ``(t, y)``, exact in the region of ``y`` (or of ``sides``); inputs as in :meth:`rhs`."""
        t, y = self._inputs(t, y)
        out = np.empty(self.n_state * self.n_state)
        self.library.field(t, y, self.p, self._sides(sides), None, out)
        return out.reshape(self.n_state, self.n_state)

    def switching(self, t: float, y) -> np.ndarray:
        """The switching functions ``h(t, y)``; a sign change marks a region change (inputs as in :meth:`rhs`)."""
        t, y = self._inputs(t, y)
        out = np.empty(len(self.switching_names))
        self.library.switching(t, y, self.p, out)
        return out

    def switching_along(self, times, states) -> np.ndarray:
        """The switching functions at many points of a run: row ``i`` is ``h(times[i], states[i])``.

        The inputs are checked once (not once per point, as :meth:`switching` does), so a run's grid costs
        one call of the generated code per point.

        Raises
        ------
        ParameterError
            ``times`` is not a 1-D array of finite numbers, or ``states`` is not one row of ``n_state`` finite
            numbers per time.
        """
        try:
            t = np.ascontiguousarray(times, dtype=float)
            y = np.ascontiguousarray(states, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"times and states must be arrays of numbers ({exc})") from None
        if t.ndim != 1 or y.shape != (len(t), self.n_state):
            raise ParameterError(f"switching_along needs times of shape (n,) and states of shape (n, {self.n_state}), "
                                 f"not {t.shape} and {y.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
            raise ParameterError("switching_along needs finite times and states")
        out = np.empty((len(t), len(self.switching_names)))
        switching, p = self.library.switching, self.p
        for i, ti in enumerate(t.tolist()):
            switching(ti, y[i], p, out[i])
        return out

    def excitations(self, t: float) -> np.ndarray:
        """The model's time functions at ``t`` (stiffness shapes, errors, torque fluctuation; the time terms of a
        model written as equations), in the order of the generated ``excite``."""
        return self.library.excite(time_value(t), self.p)

    def switching_gradient(self, t: float, y) -> tuple[np.ndarray, np.ndarray]:
        """``(dh/dy, dh/dt)``: the surfaces' normals (one row each) and their total time derivatives."""
        t, y = self._inputs(t, y)
        ns = len(self.switching_names)
        dhdy, dhdt = np.empty(ns * self.n_state), np.empty(ns)
        self.library.switching_jac(t, y, self.p, dhdy, dhdt)
        return dhdy.reshape(ns, self.n_state), dhdt

    def time_events(self) -> list[tuple[float, float]]:
        """``(rate, offset)`` pairs: the excitation jumps at ``rate*t = offset + 2 pi k``."""
        out = np.empty(2 * self.library.n_time_events)
        self.library.time_events(self.p, out)
        return [(out[2 * k], out[2 * k + 1]) for k in range(self.library.n_time_events)]

    @property
    def mesh_names(self) -> tuple[str, ...]:
        """The meshes of a gear train, in the generated code's order (empty for a model without meshes)."""
        return tuple(self.library.names.get("mesh", ()))

    def require_meshes(self, what: str) -> None:
        """A :class:`~gearsym.errors.NoMeshError` saying why ``what`` cannot be computed, unless there are meshes."""
        if not self.mesh_names:
            raise NoMeshError(f"{self.name} has no meshes (a model written as equations), so it has no {what}: "
                              "mesh forces, the DTE, dynamic factors, contact states and impact regimes are "
                              "quantities of a gear train's meshes")

    def mesh_state(self, t: float, y, *, sides=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(force, dte, contact)`` of each mesh at ``(t, y)``, from the generated code.

        The dynamic mesh force (elastic plus damping, with the damping gate), the dynamic transmission error and the
        contact state (+1 drive side, 0 separated, -1 back side), for the sides that ``y`` lies on or the given
        ``sides`` (as in :meth:`rhs`); in the model's units (dimensionless: over ``k L`` and ``L``).

        Raises
        ------
        NoMeshError
            The model has no meshes.
        ParameterError
            Bad ``t``, ``y`` or ``sides`` (as :meth:`rhs`).
        """
        self.require_meshes("mesh force")
        t, y = self._inputs(t, y)
        out = np.empty(3 * len(self.mesh_names))
        self.library.mesh(t, y, self.p, self._sides(sides), out)
        return out[0::3].copy(), out[1::3].copy(), out[2::3].astype(int)

    def mesh_series(self, t, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`mesh_state` at each sample of a run: ``t`` of shape ``(m,)``, ``y`` of shape ``(n, m)`` (as
        :func:`~gearsym.engine.simulate.simulate` gives them), each sample on the sides it lies on. Returns
        ``(force, dte, contact)``, each of shape ``(n_mesh, m)``; the inputs are checked once, not per sample.

        Raises
        ------
        NoMeshError
            The model has no meshes.
        ParameterError
            ``t`` or ``y`` of another shape, or not finite real numbers.
        """
        self.require_meshes("mesh force")
        times = np.asarray(t, dtype=float) if np.asarray(t).dtype.kind in "iuf" else None
        states = np.asarray(y, dtype=float) if np.asarray(y).dtype.kind in "iuf" else None
        n = len(self.state_names)
        if (times is None or states is None or times.ndim != 1 or states.shape != (n, len(times))
                or not (np.all(np.isfinite(times)) and np.all(np.isfinite(states)))):
            shapes = f"t of shape {np.shape(t)} and y of shape {np.shape(y)}"[:200]
            raise ParameterError(f"a run is times of shape (m,) and states of shape ({n}, m), finite real numbers "
                                 f"({', '.join(self.state_names)}), not {shapes}" + (
                                     "" if times is None or states is None or times.ndim != 1
                                     or states.shape != (n, len(times)) else " with a value that is not finite"))
        rows = np.ascontiguousarray(states.T)
        out = np.empty((len(times), 3 * len(self.mesh_names)))
        self.library.mesh_rows(np.ascontiguousarray(times), rows, self.p, out)
        return out[:, 0::3].T.copy(), out[:, 1::3].T.copy(), out[:, 2::3].T.astype(int)

    def static_forces(self) -> np.ndarray:
        """The static mesh force of each mesh: the mean system's equilibrium (every mesh in drive contact, at rest,
        mean stiffness, no error, no torque fluctuation), solved for this parameter set.

        Raises
        ------
        NoMeshError
            The model has no meshes.
        ParameterError
            The mean system has no single equilibrium (its matrix is singular at these parameters).
        """
        self.require_meshes("static mesh force")
        n, m = self.library.n_static, len(self.mesh_names)
        out = np.empty(n * n + n + m * n + m)
        self.library.static_load(self.p, out)
        M, r = out[:n * n].reshape(n, n), out[n * n:n * n + n]
        A, a = out[n * n + n:n * n + n + m * n].reshape(m, n), out[n * n + n + m * n:]
        if not np.all(np.isfinite(out)) or np.linalg.cond(M) > 1e12:
            raise ParameterError(f"{self.name}: the mean system has no single equilibrium at these parameters, so "
                                 "the static mesh force (and the dynamic factor) is not defined")
        return A @ np.linalg.solve(M, r) + a

    def physical_scales(self) -> dict[str, float]:
        """``{"time": s, "length": m, "force": N}``: one unit of the model's time, length and force, in SI units.

        Raises
        ------
        PhysicalUnitsError
            The model has no physical parameters; the message names what is missing.
        """
        if self.scales is None:
            raise PhysicalUnitsError(self.scales_missing or f"{self.name} has no physical scales")
        return dict(self.scales)

    def __reduce__(self):
        lib = self.library
        if lib.kind == "c":
            library = ("c", str(lib.path), getattr(lib, "source", None))
        else:
            library = ("python", lib.source)
        state = {"name": self.name, "model_hash": self.model_hash, "library": library,
                 "names": (self.state_names, self.param_names, self.switching_names), "params": dict(self.params),
                 "p": np.array(self.p), "check": self.check, "forced": self.forced, "scales": self.scales,
                 "scales_missing": self.scales_missing, "rpm_of": self.rpm_of}
        return (_restore, (state,))

    def with_params(self, **changes: float) -> "System":
        """A new parameter set on the same compiled code (no recompilation).

        Raises
        ------
        ParameterError
            An unknown name, a value that is not a finite real number, one
            outside its group's domain, or values that make the derived
            constants or the forcing period non-finite or not positive.
        """
        return replace(self, **_parameter_vector(self.library, self.param_names, self.params, changes, self.check,
                                                 forced=self.forced))


_COMMON: dict[tuple, CommonPeriod] = {}
"""The common period of each parameter vector met (continuation asks at every residual)."""


def _restore(state: dict) -> System:
    """A pickled :class:`System`, its library reopened in this process."""
    kind, *where = state["library"]
    if kind == "c":
        library = reopen_c(where[0], state["name"], state["model_hash"], where[1])
    else:
        library = reopen_python(where[0], state["name"], state["model_hash"])
    return System(state["name"], state["model_hash"], library, *state["names"], state["params"],
                  np.array(state["p"], dtype=float), state["check"], state["forced"], state.get("scales"),
                  state.get("scales_missing", ""), state.get("rpm_of", ""))


def _evaluate(library, names, params: dict[str, float]) -> tuple[np.ndarray, str | None]:
    """The parameter vector ``p`` (with derived constants) and why it is unusable, or ``None``."""
    n = len(names)
    p = np.zeros(n + library.n_derived)
    p[:n] = [params[k] for k in names]
    with np.errstate(all="ignore"):
        try:
            library.prepare(p)
        except (ArithmeticError, ValueError) as exc:
            return p, f"derived constants that cannot be computed ({exc})"
        if not np.isfinite(p[n:]).all():
            return p, "derived constants that are not finite"
        try:
            period = float(library.period(p))
        except (ArithmeticError, ValueError):
            period = math.nan
    return p, (None if math.isfinite(period) and 1e-12 <= period <= 1e12 else
               f"a forcing period of {period:g}; it must be finite and positive, between 1e-12 and 1e12")


def _culprits(library, names, params: dict[str, float], forced: bool) -> list[str]:
    """The parameters that, changed alone to 1 or 2, make the parameter set usable."""
    found = []
    for k in names:
        for trial in (1.0, 2.0):
            _, problem = _evaluate(library, names, params | {k: trial})
            if _usable(problem, forced):
                found.append(k)
                break
    return found


def _usable(problem: str | None, forced: bool) -> bool:
    return problem is None or (not forced and problem.startswith("a forcing period"))


def _parameter_vector(library, names, current, changes, check, *, forced: bool) -> dict:
    unknown = [k for k in changes if k not in names]
    if unknown:
        from gearsym.io.terminal import shown

        raise ParameterError([f"{shown(k)} is not a parameter of this model (parameters: {', '.join(names)})"
                              for k in unknown])
    params = dict(current) | parameter_values(changes)
    missing = [k for k in names if k not in params]
    if missing:
        raise ParameterError([f"no value for the parameter '{k}'" for k in missing])
    if check is not None:
        check(params)
    p, problem = _evaluate(library, names, params)
    if not _usable(problem, forced):
        blamed = _culprits(library, names, params, forced) or [k for k in names if k in changes]
        values = ", ".join(f"{k} = {params[k]:g}" for k in blamed) or "the parameter values"
        raise ParameterError(f"{values} {'gives' if len(blamed) == 1 else 'give'} {problem}")
    return {"params": params, "p": p}


def check_backend(backend) -> None:
    """A :class:`~gearsym.errors.ParameterError` unless ``backend`` is ``"c"`` or ``"python"``."""
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise ParameterError(f"backend must be 'c' or 'python', not {backend!r}")


def system_from_manifest(manifest, *, backend: str = "c", params: dict[str, float] | None = None) -> System:
    """Load a cached model from its :class:`~gearsym.compile.manifest.Manifest`: no derivation, no sympy.

    The C library is taken from the cache (built from the manifest's C source
    if it is not there); ``backend="python"``, or no C compiler, runs the
    manifest's Python twin.

    Raises
    ------
    ParameterError
        An unknown backend, or bad parameters (see :meth:`System.with_params`).
    CompileError
        The library cannot be built or loaded, or it is not the manifest's model.
    """
    check_backend(backend)
    library = None
    if backend == "c":
        loaded = load_c(manifest.c_source, manifest.name, model_hash=manifest.model_hash)
        if loaded is None:
            warn_no_compiler()
        else:
            library = loaded[0]
    if library is None:
        library = PyLibrary(manifest.py_source, manifest.name, model_hash=manifest.model_hash)
    names = tuple(library.names["state"]), tuple(library.names["param"]), tuple(library.names["switching"])
    if names != (manifest.state_names, manifest.param_names, manifest.switching_names):
        raise CompileError(f"the {library.kind} library of '{manifest.name}' names {names}, but its manifest "
                           f"{(manifest.state_names, manifest.param_names, manifest.switching_names)} "
                           "(a gearsym bug worth reporting)")
    values = dict(manifest.defaults) | dict(params or {})
    vector = _parameter_vector(library, names[1], {}, values, manifest.check, forced=manifest.forced)
    return System(manifest.name, manifest.model_hash, library, *names, vector["params"], vector["p"], manifest.check,
                  manifest.forced, manifest.scales, manifest.scales_missing, manifest.rpm_of)
