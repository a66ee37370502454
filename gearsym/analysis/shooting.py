"""Periodic solutions by shooting: Newton on ``G(y0) = phi_T(y0) - y0``.

``T = m * forcing period`` (``m = 1`` for the main response, 2 for the 1/2
subharmonic, ...). The Newton matrix is ``M - I`` with ``M`` the monodromy
from the variational equations (saltation included). Steps are damped by
backtracking on ``|G|``. Convergence needs ``|G| <= tol (1 + |y0|)`` and a
last step below ``step_tol (1 + |y0|)``; a failure is returned as a result
with its reason, never raised. The tolerances are a validated
:class:`ShootingSettings` value.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from numbers import Integral

import numpy as np

from gearsym.analysis.floquet import multipliers, stability
from gearsym.compile.system import System
from gearsym.engine.integrate import flow, steps_for
from gearsym.engine.periodicity import REPEAT_TOL, repeat_error
from gearsym.engine.arguments import require_system, start_vector
from gearsym.engine.settings import Settings, check_fields
from gearsym.errors import (AperiodicForcingError, IntegrationError, ParameterError, SettingsError, TypeProblem,
                            UnforcedModelError)

MAX_MULTIPLE = 1024


@dataclass(frozen=True)
class ShootingSettings:
    """Newton settings of shooting.

    Attributes
    ----------
    tol : float
        Converged when ``|G| <= tol (1 + |y0|)`` (1e-8, the papers' criterion in a scaled norm)...
    step_tol : float
        ... and the last Newton step is below ``step_tol (1 + |y0|)``.
    max_iter : int
        Newton iterations at most.
    transient : int
        Forcing periods from rest that make the start state when none is given.
    min_damping : float
        The smallest backtracking factor tried on a Newton step.
    amplitude_of : int
        The state whose ``(max - min)/2`` over the orbit is its amplitude.

    Examples
    --------
    >>> ShootingSettings(tol=1e-10).max_iter
    40
    """

    tol: float = 1e-8
    step_tol: float = 1e-8
    max_iter: int = 40
    transient: int = 100
    min_damping: float = 1e-3
    amplitude_of: int = 0

    def __post_init__(self) -> None:
        problems: list[str] = []
        check_fields(problems, {f.name: getattr(self, f.name) for f in fields(self)}, {
            "tol": ("positive", 1.0), "step_tol": ("positive", 1.0), "max_iter": ("whole", 1, 10_000),
            "transient": ("whole", 0, 10**7), "min_damping": ("positive", 1.0), "amplitude_of": ("whole", 0, 10**6),
        })
        if problems:
            raise SettingsError(problems)


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic solution (or the attempt at one) of a forced system.

    ``state`` is at forcing phase 0 (``t = 0``); ``amplitude`` is
    ``(max - min)/2`` of state ``amplitude_of`` over the orbit. ``stable`` is
    ``None`` when the orbit did not converge: there is nothing to judge.
    """

    converged: bool
    reason: str
    iterations: int
    period: float
    multiple: int
    state: np.ndarray
    state_names: tuple[str, ...]
    amplitude: float
    multipliers: np.ndarray
    stable: bool | None
    label: str
    residual: float
    params: dict[str, float] = field(default_factory=dict)
    monodromy: np.ndarray | None = field(default=None, repr=False)

    def as_dict(self) -> dict:
        return {
            "converged": self.converged, "reason": self.reason, "iterations": self.iterations,
            "period": self.period, "multiple": self.multiple,
            "state": [float(v) for v in self.state], "state_names": list(self.state_names),
            "amplitude": self.amplitude,
            "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers],
            "stable": self.stable, "bifurcation": self.label, "residual": self.residual, "params": self.params,
            "monodromy": None if self.monodromy is None else [[float(v) for v in row] for row in self.monodromy],
        }

    def columns(self) -> list[str]:
        """The columns of :meth:`to_frame`: the outcome, the parameters, the state at phase 0 (``y0_NAME``) and the
        multipliers (``multK_re``, ``multK_im``)."""
        return ["converged", "reason", "iterations", "period", "multiple", "amplitude", "residual", "stable",
                "label", *self.params, *[f"y0_{s}" for s in self.state_names],
                *[f"mult{k}_{part}" for k in range(len(self.multipliers)) for part in ("re", "im")]]

    def to_frame(self):
        """The orbit as a one-row pandas DataFrame (:meth:`columns`); needs pandas (the ``export`` extra).

        Examples
        --------
        >>> import gearsym
        >>> s = gearsym.load_system("tests/data/ode/duffing.toml", backend="python")
        >>> orbit = gearsym.shoot(s)
        >>> frame = orbit.to_frame()
        >>> bool(frame["y0_x"].iloc[0] == orbit.state[0])
        True
        """
        from gearsym.io.export import table_frame

        row = [self.converged, self.reason, self.iterations, self.period, self.multiple, self.amplitude,
               self.residual, self.stable, self.label, *self.params.values(), *[float(v) for v in self.state],
               *[float(v) for z in self.multipliers for v in (z.real, z.imag)]]
        return table_frame(self.columns(), [row])


def forcing_period_of(system: System) -> float:
    """The forcing period every periodic tool uses: the common period, checked to be one.

    The common period is ``Q`` reference periods (one period of the first
    mesh), ``Q`` from the frequency ratios of the time functions by the rule
    of :mod:`gearsym.periods`. Raises :class:`UnforcedModelError` for an
    autonomous model, and :class:`AperiodicForcingError` when a ratio is
    beyond the denominator limit, or when the field at a fixed state still
    differs one period apart (at four phases away from phase 0): a declared
    ``period`` the equations do not have, or a time dependence with no
    frequency.

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> round(forcing_period_of(s.with_params(omega=2.0)), 6)
    3.141593
    """
    T = system.forcing_period
    if T is None:
        raise UnforcedModelError(
            f"{system.name} is autonomous (its equations do not depend on time: constant stiffness, no error, "
            "no torque fluctuation), so it has no forcing period to shoot or continue over; simulate it instead")
    tools = ("the periodic tools (shooting, Floquet, continuation, Poincaré maps, Lyapunov exponents, sweeps, "
             "maps, charts, basins) do not apply; simulate it instead")
    problem = system.common_period.problem
    if problem is not None:
        raise AperiodicForcingError(f"{system.name}: {problem}; {tools}")
    worst = repeat_error(system)
    if worst > REPEAT_TOL:
        raise AperiodicForcingError(
            f"{system.name}: the field does not repeat over the forcing period {T:g} (relative difference "
            f"{worst:.2g} one period apart: a declared period the equations do not have, or a time dependence "
            f"with no frequency), so {tools}")
    return T


def ratio_problem(system: System, param: str) -> str | None:
    """Why a periodic orbit cannot be continued in ``param`` (``None`` if it can): ``param`` sets a frequency
    ratio of the time functions, so the common period jumps along it (``0.4`` gives 5 periods, ``0.4001`` none).

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("two_stage")
    >>> ratio_problem(s, "omega") is None, ratio_problem(s, "rho_m2").startswith("'rho_m2' sets")
    (True, True)
    """
    if system.reference_period is None or not system.library.n_ratios or param not in system.params:
        return None
    v = system.params[param]
    try:
        other = system.with_params(**{param: v * (1 + 1e-6) + 1e-9})
    except ParameterError:
        return None
    a, b = system.library.ratios(system.p), other.library.ratios(other.p)
    moved = [n for n, x, y in zip(system.library.ratio_names, a, b) if x != y]
    if not moved:
        return None
    return (f"'{param}' sets the frequency ratio{'s' if len(moved) > 1 else ''} {', '.join(moved)}, so the common "
            "period jumps along it and a periodic orbit cannot be continued in it (a bifurcation diagram or map "
            "takes each value with its own common period)")


def _map(system, y, T, settings, variational):
    return flow(system, y, 0.0, T, steps=steps_for(system, T, settings), settings=settings, variational=variational)


def orbit_amplitude(system: System, y0, T: float, settings: Settings, coordinate: int = 0) -> float:
    """``(max - min)/2`` of one state over the orbit, each extremum located between grid points.

    The extremum is the zero of that state's rate, found by Brent's method on
    the integrator's own step map from the neighbouring grid point.
    """
    from scipy.optimize import brentq

    if not 0 <= coordinate < system.n_state:
        raise SettingsError(f"amplitude_of = {coordinate} is not a state index (0 to {system.n_state - 1})")
    steps = steps_for(system, T, settings)
    out = flow(system, y0, 0.0, T, steps=steps, settings=settings, record=True)
    grid, ys = np.linspace(0.0, T, steps + 1), out.samples
    values = ys[:, coordinate]

    def extremum(k):
        lo, hi = max(k - 1, 0), min(k + 1, steps)

        def rate(t):
            y = ys[lo] if t == grid[lo] else flow(system, ys[lo], grid[lo], t, steps=1, settings=settings).y
            return system.rhs(t, y)[coordinate]

        a, b = rate(grid[lo]), rate(grid[hi])
        if np.sign(a) * np.sign(b) >= 0:   # no sign change (signs, not the product: it may overflow)
            return values[k]
        t = brentq(rate, grid[lo], grid[hi], xtol=1e-14, rtol=4 * np.finfo(float).eps)
        return flow(system, ys[lo], grid[lo], t, steps=1, settings=settings).y[coordinate]

    return float((extremum(int(np.argmax(values))) - extremum(int(np.argmin(values)))) / 2)


def shoot(
    system: System,
    y0=None,
    *,
    multiple: int = 1,
    settings: Settings = Settings(),
    shooting: ShootingSettings = ShootingSettings(),
    amplitude: bool = True,
) -> PeriodicOrbit:
    """Find a periodic solution of period ``multiple`` forcing periods.

    Without ``y0``, the start is the state after ``shooting.transient``
    forcing periods from rest. With ``amplitude=False`` the orbit's amplitude
    (one recorded period and its extrema located) is not computed: ``nan``.

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> orbit = shoot(s)
    >>> orbit.converged, orbit.stable
    (True, True)
    """
    require_system(system)
    problems = []
    if isinstance(multiple, bool) or not isinstance(multiple, Integral) or not 1 <= multiple <= MAX_MULTIPLE:
        problems.append(f"multiple must be a whole number in [1, {MAX_MULTIPLE}], not {multiple!r}")
    if not isinstance(settings, Settings):
        problems.append(TypeProblem(f"settings must be a gearsym Settings value, not {settings!r}"))
    if not isinstance(shooting, ShootingSettings):
        problems.append(TypeProblem(f"shooting must be a ShootingSettings value, not {shooting!r}"))
    if not isinstance(amplitude, bool):
        problems.append(f"amplitude must be True or False, not {amplitude!r}")
    if problems:
        raise SettingsError(problems)
    multiple = int(multiple)
    if y0 is not None:
        y0 = start_vector(system, y0)
    Tf = forcing_period_of(system)
    q = system.period_multiple or 1
    if multiple * q > MAX_MULTIPLE:
        raise SettingsError(f"multiple = {multiple} forcing periods of {q} mesh periods each is {multiple * q} mesh "
                            f"periods, more than {MAX_MULTIPLE}")
    T = multiple * Tf
    n = system.n_state
    ss = shooting
    try:
        if y0 is None:
            y0 = np.zeros(n) if ss.transient == 0 else flow(
                system, np.zeros(n), 0.0, ss.transient * Tf, steps=steps_for(system, ss.transient * Tf, settings),
                settings=settings).y
        y = np.array(y0, dtype=float)
        out = _map(system, y, T, settings, True)
    except IntegrationError as err:
        return _failed(system, y0, T, multiple, 0, f"{err.status or 'failed'}: {err}")
    G = out.y - y
    reason, converged, it = "iteration cap reached", False, 0
    for it in range(1, ss.max_iter + 1):
        if not np.all(np.isfinite(out.monodromy)):
            reason = "the monodromy matrix is not finite (the tangent dynamics outgrew the doubles in one period)"
            break
        try:
            step = np.linalg.solve(out.monodromy - np.eye(n), -G)
        except np.linalg.LinAlgError:
            reason = "singular Newton matrix M - I (a multiplier at +1)"
            break
        lam, norm0 = 1.0, safe_norm(G)
        trial = None
        while True:
            try:
                trial = _map(system, y + lam * step, T, settings, True)
                G_trial = trial.y - (y + lam * step)
                if safe_norm(G_trial) < (1 - 0.25 * lam) * norm0 or lam < ss.min_damping:
                    break
            except IntegrationError as err:
                if lam < ss.min_damping:
                    return _failed(system, y, T, multiple, it, f"{err.status or 'failed'} during the Newton "
                                                               f"iteration: {err}")
            lam *= 0.5
        y, out, G = y + lam * step, trial, G_trial
        scale = 1.0 + safe_norm(y)
        if safe_norm(G) <= ss.tol * scale and lam * safe_norm(step) < ss.step_tol * scale:
            converged, reason = True, "converged"
            break
        if not np.all(np.isfinite(y)):
            reason = "divergent"
            break
    if not converged:
        return PeriodicOrbit(False, reason, it, T, multiple, y, system.state_names, float("nan"),
                             multipliers(out.monodromy), None, "", float(safe_norm(G)), dict(system.params),
                             out.monodromy)
    # out is the map of the final state already (the last line search's trial was at y + lam * step, which y is
    # now, computed the same way): its monodromy, with no further run
    lam_ = multipliers(out.monodromy)
    stable, label = stability(lam_)
    amp = orbit_amplitude(system, y, T, settings, ss.amplitude_of) if amplitude else float("nan")
    return PeriodicOrbit(True, reason, it, T, multiple, y, system.state_names, amp, lam_, stable, label,
                         float(safe_norm(out.y - y)), dict(system.params), out.monodromy)


def safe_norm(v) -> float:
    """The Euclidean norm of ``v``, without overflow for huge finite entries (``np.linalg.norm`` squares them
    first: a state of 1e200 would give inf and a RuntimeWarning); ``nan`` if an entry is not a number.

    Examples
    --------
    >>> safe_norm([3e200, 4e200]) / 1e200, safe_norm([0.0, 0.0])
    (5.0, 0.0)
    """
    v = np.asarray(v, dtype=float)
    top = float(np.max(np.abs(v))) if v.size else 0.0
    if top == 0.0 or not np.isfinite(top):
        return top
    return top * float(np.sqrt(np.sum((v / top) ** 2)))


def _failed(system, y0, T, multiple, it, reason) -> PeriodicOrbit:
    n = system.n_state
    y = np.full(n, np.nan) if y0 is None else np.asarray(y0, dtype=float)
    return PeriodicOrbit(False, reason, it, T, multiple, y, system.state_names, float("nan"),
                         np.full(n, np.nan, dtype=complex), None, "", float("nan"), dict(system.params), None)


__all__ = ["PeriodicOrbit", "ShootingSettings", "forcing_period_of", "orbit_amplitude", "ratio_problem", "safe_norm",
           "shoot"]
