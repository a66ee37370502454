"""Whole-span integration of a compiled system, with event location and variational equations.

The step loops run in the compiled library, called through its own
``integrate`` method (the engine never touches ctypes): on the C backend
``templates/c/integrate.c``, fixed-step RK4 or adaptive Dormand-Prince 5(4),
which keep one side per switching surface and evaluate the field for those
sides, locate every crossing (also a surface crossed and recrossed inside one
step), step exactly to it and to every known time discontinuity, and apply
the saltation matrix to the monodromy there; on the Python backend an RK4
written independently from the same contract
(:mod:`gearsym.compile.oracle`), slowly. Settings are a validated
:class:`~gearsym.engine.settings.Settings` value; every failure is an
:class:`~gearsym.errors.IntegrationError` with its reason.
"""

from __future__ import annotations

import math

from dataclasses import dataclass
from numbers import Integral

import numpy as np

from gearsym.abi import Info, Opt
from gearsym.compile.inputs import real_problem
from gearsym.compile.system import System
from gearsym.engine.arguments import require_system, start_vector
from gearsym.engine import status as st
from gearsym.engine.nonfinite import check_tangent, diverged
from gearsym.engine.settings import MAX_STEPS, Settings
from gearsym.errors import IntegrationError, ParameterError, SettingsError, TypeProblem

MAX_SPAN_STEPS = 2**31 - 1  # a C int
CHUNK_STEPS = 2**18          # grid steps per C call: a few hundredths of a second, so Ctrl-C is seen promptly
MAX_RECORD_BYTES = 4 * 2**30


@dataclass(frozen=True)
class Flow:
    """Result of integrating from ``t0`` to ``t1``.

    Attributes
    ----------
    y : ndarray
        The state at ``t1``.
    monodromy : ndarray or None
        ``Phi(t1)`` with ``Phi(t0) = I``, saltation included (``variational=True``).
    samples : ndarray or None
        The state at the ``steps + 1`` grid points, shape ``(steps + 1, n)`` (``record=True``); with
        ``record_every=e``, at every ``e``-th of them, shape ``(steps // e + 1, n)``.
    events : int
        Switching crossings.
    evaluations : int
        Field evaluations.
    steps : int
        Steps taken (accepted steps for ``dp45``).
    grazing : int
        Crossings with ``|n.F| < grazing_tol |n| |F|``: near-grazing contacts.
    event_log : ndarray or None
        One row per crossing, ``(time, surface index, new side, *state)``,
        shape ``(k, 3 + n)``, when asked for; the state is the one at the
        crossing.
    logs : ndarray or None
        With ``renormalise``: the logs of the norms of ``Phi``'s columns at the
        end of each interval, before they were orthonormalised, shape
        ``(intervals, n)``; ``monodromy`` is then the orthonormalised ``Phi``.
    """

    y: np.ndarray
    monodromy: np.ndarray | None
    samples: np.ndarray | None
    events: int
    evaluations: int
    steps: int = 0
    grazing: int = 0
    event_log: np.ndarray | None = None
    logs: np.ndarray | None = None


def period_steps(system: System, settings: Settings) -> int:
    """Grid steps of one forcing period: ``settings.steps`` for each reference period in it.

    A forcing period is the common period, ``Q`` periods of the first mesh (:attr:`System.period_multiple`);
    each of them gets ``settings.steps`` steps, the resolution of one mesh period whatever ``Q`` is.
    """
    return settings.steps * (getattr(system, "period_multiple", None) or 1)


def steps_for(system: System, T: float, settings: Settings) -> int:
    """RK4 steps for a span of ``T``: ``settings.steps`` per reference period (whole periods, at least one).

    The reference period is one period of the first mesh; a forcing period is a whole number of them (the
    common period), and each of them gets the same resolution.
    """
    unit = getattr(system, "reference_period", None) or system.forcing_period
    return settings.steps * max(1, int(round(T / unit)))


def _checked(system: System, y0, t0, t1, steps) -> tuple[np.ndarray, float, float, int]:
    problems = []
    if y0 is not None:   # the shared check first: a 2-D state is refused, not flattened below
        try:
            start_vector(system, y0)
        except ParameterError as err:
            problems += err.problems
            y0 = np.zeros(system.n_state)   # said once: the checks below then pass
    try:
        y = np.array(y0, dtype=float).ravel() if not isinstance(y0, str) else None
    except (TypeError, ValueError):
        y = None
    if y is None or np.iscomplexobj(np.asarray(y0)):
        problems.append(f"the start state must be {system.n_state} real numbers, not {y0!r}")
    elif y.shape != (system.n_state,):
        problems.append(f"the start state must have {system.n_state} entries ({', '.join(system.state_names)}), "
                        f"not {y.size}")
    elif not np.all(np.isfinite(y)):
        problems.append(f"the start state must be finite, not [{', '.join(repr(float(v)) for v in y)}]")
    for name, value in (("t0", t0), ("t1", t1)):
        if (problem := real_problem(value)) is not None:
            problems.append(f"{name} {problem}")
    if not problems and not t1 > t0:
        problems.append(f"t1 = {float(t1)!r} must be later than t0 = {float(t0)!r}")
    if problems:
        raise ParameterError(problems)
    if isinstance(steps, bool) or not isinstance(steps, Integral) or not 1 <= steps <= MAX_SPAN_STEPS:
        raise SettingsError(f"steps must be a whole number in [1, {MAX_SPAN_STEPS}], not {steps!r}")
    return y.copy(), float(t0), float(t1), int(steps)


def flow(system: System, y0, t0: float, t1: float, *, steps: int, settings: Settings = Settings(),
         variational: bool = False, record: bool = False, log_events: int = 0, tangent=None,
         renormalise: int = 0, record_every: int = 1) -> Flow:
    """Integrate ``system`` from ``(t0, y0)`` to ``t1`` on a grid of ``steps`` equal steps.

    Parameters
    ----------
    system : System
    y0 : array_like
        The start state; its sides of the switching surfaces are read from it.
    t0, t1 : float
    steps : int
        RK4 steps over the span (``dp45``: the recording grid).
    settings : Settings
    variational : bool
        Also integrate ``Phi' = J Phi`` from ``Phi(t0) = I``, with saltation.
    record : bool
        Keep the state at the ``steps + 1`` grid points.
    record_every : int
        With ``record``: keep it at every this many grid points only (a divisor of ``steps``): the
        stroboscopic samples of a span of whole periods, without the grid between them. A span of more than
        :data:`CHUNK_STEPS` steps runs in pieces of whole strides then, so when the stride does not divide
        :data:`CHUNK_STEPS` its grid times may differ from an unstrided run's in the last bit (the states, by
        the rounding that accumulates over the span).
    log_events : int
        Keep up to this many crossings in ``Flow.event_log``.
    tangent : array_like, optional
        ``Phi(t0)``, ``n x n`` (default: the identity); with ``variational``.
    renormalise : int
        With ``variational``: every this many grid steps (a divisor of
        ``steps``), orthonormalise the columns of ``Phi`` in order (modified
        Gram-Schmidt) and keep the logs of their norms in ``Flow.logs``: from an
        orthonormal ``tangent``, the increments of the QR method for Lyapunov
        exponents, many intervals in one integrator call.

    Raises
    ------
    IntegrationError
        Divergence, sliding, chattering, stalled time, step underflow.

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> out = flow(s, [0.0, 0.0], 0.0, s.forcing_period, steps=512, variational=True)
    >>> out.monodromy.shape
    (2, 2)
    """
    require_system(system)
    if not isinstance(settings, Settings):
        raise SettingsError(TypeProblem(f"settings must be a gearsym Settings value, not {settings!r}"))
    flags = [f"{name} must be True or False, not {value!r}" for name, value in (("variational", variational),
                                                                               ("record", record))
             if not isinstance(value, (bool, np.bool_))]
    if flags:
        raise SettingsError(flags)
    y, t0, t1, steps = _checked(system, y0, t0, t1, steps)
    start = y.copy()
    if isinstance(log_events, bool) or not isinstance(log_events, Integral) or not 0 <= log_events <= 10**8:
        raise SettingsError(f"log_events must be a whole number in [0, 1e8], not {log_events!r}")
    n = system.n_state
    phi = _tangent(tangent, n, variational)
    renorm = _renormalise(renormalise, steps, variational)
    every = record_stride(record_every, steps)
    rows = steps // every + 1
    if record and rows * n * 8 > MAX_RECORD_BYTES:
        raise SettingsError(f"recording {rows} grid points of {n} states needs "
                            f"{rows * n * 8 / 2**30:.1f} GiB; record fewer steps "
                            f"(at most {MAX_RECORD_BYTES // 2**30} GiB)")
    options = run_options(settings, renorm, every if record else 1)
    rec = np.empty((rows, n)) if record else None
    elog = np.empty((log_events, 3 + n)) if log_events else None
    logs = np.empty((steps // renorm, n)) if renorm else None
    side = np.zeros(max(len(system.switching_names), 1), dtype=np.intc)
    totals = {"events": 0, "evals": 0, "steps": 0, "grazing": 0, "logged": 0}

    # A long span runs as pieces of the same grid, with the sides, Phi and the counts carried across: an
    # integrator call cannot be interrupted, and between pieces Ctrl-C is seen. Pieces hold whole intervals.
    piece = piece_steps(renorm, every if record else 1)
    for a in range(0, steps, piece):
        b = min(a + piece, steps)
        ta = t0 if a == 0 else t0 + a * (t1 - t0) / steps
        tb = t1 if b == steps else t0 + b * (t1 - t0) / steps
        logged = totals["logged"]
        status, info = system.library.integrate(
            method=settings.method, t0=ta, t1=tb, steps=b - a, y=y, p=system.p, phi=phi,
            record=rec[a // every:] if rec is not None else None, logs=logs[a // renorm:] if renorm else None,
            event_log=elog[logged:] if elog is not None else None, side=side, options=options)
        for key, slot in (("events", Info.EVENTS), ("evals", Info.EVALS), ("steps", Info.STEPS),
                          ("grazing", Info.GRAZING), ("logged", Info.LOGGED)):
            totals[key] += int(info[slot])
        _raise_for(system, status, (t1 - t0) / steps, variational=variational, t1=t1,
                   time=float(info[Info.TIME]), surface=int(info[Info.SURFACE]), state=y,
                   surfaces=system.switching_names, budget=settings.max_events_per_step)
    check_tangent(system, phi, logs, t0, start, t1, y)
    log = elog[: totals["logged"]].copy() if log_events else None
    return Flow(y, phi, rec, totals["events"], totals["evals"], totals["steps"], totals["grazing"], log, logs)


def _raise_for(system: System, status: int, h: float, *, variational: bool, **where) -> None:
    """:func:`gearsym.engine.status.raise_for`, with the equation named when the field is not finite."""
    try:
        st.raise_for(status, **where)
    except IntegrationError as err:
        raise diverged(system, err, h, jacobian=variational) from None


def _tangent(tangent, n: int, variational: bool) -> np.ndarray | None:
    """``Phi(t0)``: the identity, or ``tangent`` checked as ``n x n`` finite numbers (with ``variational`` only)."""
    if tangent is None:
        return np.eye(n) if variational else None
    if not variational:
        raise SettingsError("tangent (Phi at t0) needs variational=True")
    try:
        phi = None if isinstance(tangent, str) or np.iscomplexobj(tangent) else np.array(tangent, dtype=float)
    except (TypeError, ValueError):
        phi = None
    if phi is None or phi.shape != (n, n) or not np.all(np.isfinite(phi)):
        raise SettingsError(f"tangent must be {n} x {n} finite numbers (Phi at t0)")
    return np.ascontiguousarray(phi)


def run_options(settings: Settings, renorm: int, every: int) -> dict[Opt, float]:
    """The ``opt[]`` slots of a call with ``settings``, ``renorm`` grid steps per renormalisation (0: none) and a
    record of every ``every``-th grid point (shared by :func:`flow` and the lanes)."""
    return {Opt.MODE: settings.events == "paper", Opt.SALTATION: settings.saltation, Opt.RTOL: settings.rtol,
            Opt.ATOL: settings.atol, Opt.EVENTS_PER_STEP: settings.max_events_per_step,
            Opt.GRAZING: settings.grazing_tol, Opt.RENORM: renorm, Opt.RECORD_EVERY: every}


def record_stride(record_every, steps: int) -> int:
    """``record_every`` checked: a whole number of grid steps dividing ``steps``."""
    if isinstance(record_every, bool) or not isinstance(record_every, Integral) or record_every < 1 \
            or steps % record_every:
        raise SettingsError(f"record_every must be a whole number of grid steps dividing steps = {steps}, "
                            f"not {record_every!r}")
    return int(record_every)


def piece_steps(renorm: int, every: int) -> int:
    """Grid steps of one integrator call of a long span: :data:`CHUNK_STEPS` or fewer, whole renormalisation
    intervals and whole recording strides, so that each piece starts on a recorded point."""
    unit = math.lcm(renorm or 1, every)
    return max(unit, CHUNK_STEPS // unit * unit)


def _renormalise(renormalise, steps: int, variational: bool) -> int:
    if isinstance(renormalise, Integral) and not isinstance(renormalise, bool) and renormalise == 0:
        return 0
    if isinstance(renormalise, bool) or not isinstance(renormalise, Integral) or renormalise < 1 \
            or steps % renormalise:
        raise SettingsError(f"renormalise must be a whole number of grid steps dividing steps = {steps}, "
                            f"not {renormalise!r}")
    if not variational:
        raise SettingsError("renormalise needs variational=True")
    return int(renormalise)


__all__ = ["Flow", "MAX_STEPS", "Settings", "flow", "steps_for"]
