"""The transient of a long-time run: whole, or stopped early once the stroboscopic samples repeat.

A bifurcation point, a basin cell and a parameter-map point each run
``count`` forcing periods from phase 0 before they record ``record``
stroboscopic samples, in integrator calls of ``per`` periods. With an
:class:`EarlyStop` the state at each period's end is kept too (the last
``record`` of them), and after a call, once ``record`` periods have run and at
least every :data:`CHECK_EVERY` periods, those samples are checked: when they
repeat with a period ``n`` up to ``max_period`` to ``tol``
(:func:`~gearsym.analysis.classify.detect_period`), the transient stops. It
runs ``(count + record - done) mod n`` periods more, so that its samples end at
the point of the cycle where the whole run's record would end, and those last
``record`` samples are the record: a stopped run records nothing more. A run
that never repeats makes exactly the integrator calls of the whole transient,
so it ends on the same bits. :mod:`gearsym.analysis.lanes` runs the same rule
for many points at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gearsym.analysis.classify import ClassifySettings, detect_period
from gearsym.compile.system import System
from gearsym.engine.integrate import flow, period_steps
from gearsym.engine.settings import Settings

STOP_MARGIN = 1e-3
"""An early-stopped transient ends on samples that repeat to this fraction of ``period_tol``. A repeat of a
longer period can come first: a slowly decaying perturbation that turns nearly a whole number of times in ``n``
periods repeats every ``n`` long before it repeats every period (``|1 - mu^n|`` much below ``|1 - mu|``). With
the margin, those samples, read at ``period_tol``, show the period that the whole transient's record shows
unless ``|1 - mu^n| < 1e-3 |1 - mu|``."""

CHECK_EVERY = 32
"""The periods between two checks of an early stop's window at most, but for a window shorter than that (whose
length is then the gap), or calls of more periods (checked after each)."""

TRANSIENT = "after {done} periods of the transient"
"""How a transient's bound message says where it was (``{done}``: the periods run)."""


class Divergent(Exception):
    """A run whose largest entry left the bound (its message says when and how far)."""


@dataclass(frozen=True)
class EarlyStop:
    """When a transient may stop: its last ``window`` samples repeat with a period up to ``max_period`` to
    ``tol`` (relative, as :func:`~gearsym.analysis.classify.detect_period`).

    Examples
    --------
    >>> rule = EarlyStop.of(32, ClassifySettings(period_tol=1e-6, max_period=16))
    >>> rule.tol
    1e-09
    >>> rule.period(np.array([[1.0, 0.0], [2.0, 0.0]] * 16)), rule.extra(count=300, done=64, n=2)
    (2, 0)
    """

    window: int
    tol: float
    max_period: int

    @classmethod
    def of(cls, record: int, cs: ClassifySettings) -> EarlyStop:
        """The rule of a run that records ``record`` samples and labels them with ``cs``."""
        return cls(record, STOP_MARGIN * cs.period_tol, cs.max_period)

    def due(self, done: int, checked: int) -> bool:
        """Whether the samples are checked after a call that ends at ``done`` periods (last check at
        ``checked``, 0 for none): once ``window`` periods have run, then every :data:`CHECK_EVERY` periods or
        more (at the end of the first call after them)."""
        return done >= self.window and done - checked >= min(self.window, CHECK_EVERY)

    def period(self, window: np.ndarray) -> int:
        """The period the samples repeat with (0: none, or fewer than ``window`` of them)."""
        if len(window) < self.window:
            return 0
        return detect_period(window[-self.window:], tol=self.tol, max_period=self.max_period)

    def slide(self, window: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """``window`` with the newer samples ``ends`` after it: the last ``window`` of them."""
        return np.concatenate([window, ends])[-self.window:]

    @staticmethod
    def after_stop(done: int) -> str:
        """How the bound's message says where the periods run after a stop at ``done`` were (``{done}``: those
        periods)."""
        return "after {done} more periods of the transient, stopped after " + str(done)

    def extra(self, *, count: int, done: int, n: int) -> int:
        """Periods more after a stop at ``done``, so that the samples end at the phase of the cycle where the
        record after ``count`` periods of transient would end."""
        return (count + self.window - done) % n


def bound_problem(y: np.ndarray, bound: float, where: str) -> Divergent | None:
    """The :class:`Divergent` of a state beyond ``bound`` (said ``where``), else ``None``."""
    size = float(np.max(np.abs(y)))
    if size <= bound:
        return None
    return Divergent(f"the state reached {size:.3g} {where}, beyond the bound {bound:g}")


def periods(system: System, y, count: int, *, per: int, settings: Settings, bound: float, keep: bool, what: str
            ) -> tuple[np.ndarray, np.ndarray | None]:
    """The state after ``count`` forcing periods from phase 0, in calls of ``per`` periods, and with ``keep`` the
    state at each period's end; the bound checked after each call (on those states with ``keep``, else on the
    state), its message saying ``what`` (which may name ``{done}``, the periods run).

    Raises
    ------
    Divergent, IntegrationError
    """
    T = system.forcing_period
    spp = period_steps(system, settings)
    samples = np.empty((count, system.n_state)) if keep else None
    y = np.array(y, dtype=float)
    done = 0
    while done < count:
        m = min(per, count - done)
        out = flow(system, y, 0.0, m * T, steps=m * spp, settings=settings, record=keep, record_every=spp)
        y = out.y
        if keep:
            samples[done:done + m] = out.samples[1:]
        done += m
        if (why := bound_problem(samples[done - m:done] if keep else y, bound, what.format(done=done))) is not None:
            raise why
    return y, samples


def run_transient(system: System, y, count: int, *, per: int, settings: Settings, bound: float,
                  stop: EarlyStop | None = None) -> tuple[np.ndarray, int, np.ndarray | None]:
    """``(state, periods run, record)`` after the transient of ``count`` forcing periods from phase 0, in calls of
    ``per`` periods, the bound checked on the state after each call. With ``stop``, stopped early by its rule:
    then ``record`` holds the last ``stop.window`` samples, ending at the state (else it is ``None``).

    Raises
    ------
    Divergent
        The state left ``bound``.
    IntegrationError
        From an integrator call.

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> rule = EarlyStop.of(32, ClassifySettings())
    >>> y, used, record = run_transient(s, [1.0, 0.0], 3000, per=64, settings=Settings(), bound=1e6, stop=rule)
    >>> used < 3000, record.shape
    (True, (32, 2))
    """
    if stop is None:
        return periods(system, y, count, per=per, settings=settings, bound=bound, keep=False, what=TRANSIENT)[0], \
            count, None
    T = system.forcing_period
    spp = period_steps(system, settings)
    y = np.array(y, dtype=float)
    window = np.empty((0, system.n_state))
    done = checked = 0
    while done < count:
        m = min(per, count - done)
        out = flow(system, y, 0.0, m * T, steps=m * spp, settings=settings, record=True, record_every=spp)
        y = out.y
        done += m
        if (why := bound_problem(y, bound, TRANSIENT.format(done=done))) is not None:
            raise why
        if done >= count:
            break
        window = stop.slide(window, out.samples[1:])
        if stop.due(done, checked):
            checked = done
            if n := stop.period(window):
                return stop_at(system, y, window, stop, count=count, done=done, n=n, per=per, settings=settings,
                               bound=bound)
    return y, done, None


def stop_at(system: System, y, window: np.ndarray, stop: EarlyStop, *, count: int, done: int, n: int, per: int,
            settings: Settings, bound: float) -> tuple[np.ndarray, int, np.ndarray]:
    """``(state, periods run, record)`` of a transient stopped at ``done`` periods, its ``window`` repeating with
    period ``n``: :meth:`EarlyStop.extra` periods more, their samples after the window's."""
    more = stop.extra(count=count, done=done, n=n)
    if not more:
        return y, done, window
    y, ends = periods(system, y, more, per=per, settings=settings, bound=bound, keep=True,
                      what=stop.after_stop(done))
    return y, done + more, stop.slide(window, ends)


__all__ = ["CHECK_EVERY", "STOP_MARGIN", "TRANSIENT", "Divergent", "EarlyStop", "bound_problem", "periods",
           "run_transient", "stop_at"]
