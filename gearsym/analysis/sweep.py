"""Brute-force bifurcation diagrams: sweep a parameter up and down, label the motion at every point.

At each parameter value the system is integrated for ``transient`` forcing
periods (by default only until a block of ``record`` periods repeats:
``SweepSettings.stop_early``), then ``record`` stroboscopic samples are taken at forcing phase 0
(``t = k T``). The samples give the period ``n`` (:mod:`gearsym.analysis.classify`);
the largest Lyapunov exponent comes from the Floquet multipliers of that
orbit (``log |mu_max| / (n T)``, from one variational integration over
``n T``) or, for a point with no period, from ``lyapunov_periods`` periods of
tangent dynamics with saltation. The label of the point follows.

This module holds one point of a diagram (:func:`sweep_point`), its settings
and the table of points; :mod:`gearsym.analysis.bifurcation` runs the points
of a diagram (:func:`~gearsym.analysis.bifurcation.bifurcation_diagram`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, fields, replace

import numpy as np

from gearsym.analysis.classify import ClassifySettings, Motion, classify, detect_period
from gearsym.analysis.floquet import multipliers
from gearsym.analysis.gear_quantities import motion_quantities
from gearsym.analysis.lyapunov import block_statistics, initial_vectors, tangent_run
from gearsym.analysis.shooting import forcing_period_of
from gearsym.analysis.transient import Divergent, EarlyStop, periods, run_transient
from gearsym.compile.system import System
from gearsym.engine.integrate import CHUNK_STEPS, period_steps
from gearsym.engine.settings import Settings, check_fields
from gearsym.engine.simulate import periodic_flow
from gearsym.errors import AperiodicForcingError, IntegrationError, SettingsError

SETTLING = ("quasi-periodic", "unresolved")   # the labels that a longer transient may still turn into a period


@dataclass(frozen=True)
class SweepSettings:
    """Per-point work of a bifurcation diagram (validated).

    Attributes
    ----------
    transient : int
        Forcing periods discarded at each point (default 1000; see docs/chaos.md
        for why fewer than Huang's 20,000 suffice when the state carries).
    record : int
        Stroboscopic samples kept per point (default 32; Huang plots 10-20).
        Periods up to ``record // 2`` can be detected.
    lyapunov_periods : int
        Periods of tangent dynamics for the exponent of a point with no period
        (0: none, and such a point is ``unresolved``).
    stop_early : bool
        Stop the transient (and each settle chunk) once a block of ``record`` periods repeats: after each block
        of ``record`` stroboscopic samples, the transient ends when the block has a period up to ``max_period``
        to :data:`STOP_MARGIN` times ``period_tol`` (default on; off: always the full ``transient``). A point
        whose transient stops this way is then recorded and labelled as before, and its reason says how many
        periods its transient took. A point with no period runs the full transient, as without it.
    settle : int
        Forcing periods (at most) that a point labelled ``quasi-periodic`` or
        ``unresolved`` after the transient is integrated further, in doubling
        chunks, until its samples show a period (default 10000; 0: none).
        Trains with soft shafts and large end inertias have slow shaft modes
        that 1000 periods do not settle.
    bound : float
        A state whose largest entry exceeds this in size is ``divergent``.
    progress : bool
        A progress bar (points done, rate, ETA) on a terminal.
    mesh_quantities : bool
        For a gear train (a model with meshes), also measure each point's motion per mesh: max force, K_v,
        contact loss and regime (:func:`gearsym.analysis.gear_quantities.motion_quantities`; one more run of
        the orbit's period, or of the recorded window for a motion with no period). A model without meshes
        has none, whatever this says.
    """

    transient: int = 1000
    record: int = 32
    lyapunov_periods: int = 1000
    settle: int = 10000
    stop_early: bool = True
    bound: float = 1e6
    progress: bool = False
    mesh_quantities: bool = True

    def __post_init__(self) -> None:
        problems: list[str] = []
        check_fields(problems, {f.name: getattr(self, f.name) for f in fields(self)}, {
            "transient": ("whole", 0, 10**8), "record": ("whole", 2, 10**6), "lyapunov_periods": ("whole", 0, 10**8),
            "settle": ("whole", 0, 10**8), "bound": ("positive",), "progress": ("flag",),
            "mesh_quantities": ("flag",), "stop_early": ("flag",)})
        if not problems and self.lyapunov_periods and self.lyapunov_periods < 20:
            problems.append(f"lyapunov_periods = {self.lyapunov_periods}: at least 20 (one per block of the error "
                            "estimate), or 0 for none")
        if problems:
            raise SettingsError(problems)


@dataclass(frozen=True)
class SweepPoint:
    """One point of a diagram.

    Attributes
    ----------
    sweep : str
        ``"up"``, ``"down"`` or ``"fixed"``.
    value : float
        The parameter value.
    motion : Motion
        The label, the period ``n`` and why.
    samples : ndarray
        The stroboscopic samples at phase 0, shape ``(record, n)`` (empty if it failed).
    lambda1, lambda1_error : float
        Largest exponent per unit time and its error (``nan`` error when it
        comes from the multipliers of a periodic orbit; ``nan`` both when not computed).
    period : float
        The forcing period at this value.
    final_state : ndarray
        The state the next point starts from (at phase 0).
    quantities : tuple of MeshSummary
        A gear train's: each mesh's quantities (:class:`~gearsym.analysis.gear_quantities.MeshSummary`) over
        ``quantities_over``; empty when not measured.
    quantities_over : str
        What they were measured over (``"orbit (n T)"``, ``"window (k T, no period)"``), or why there are none
        (``"not measured: ..."``); empty for a model without meshes.
    """

    sweep: str
    value: float
    motion: Motion
    samples: np.ndarray = field(repr=False)
    lambda1: float
    lambda1_error: float
    period: float
    final_state: np.ndarray = field(repr=False)
    quantities: tuple = ()
    quantities_over: str = ""

    @property
    def label(self) -> str:
        return self.motion.label

    @property
    def lambda1_per_period(self) -> float:
        return self.lambda1 * self.period


@dataclass(frozen=True)
class SweepTable:
    """A bifurcation diagram: its points in the order they were computed (up sweep, then down sweep)."""

    param: str
    points: tuple[SweepPoint, ...]
    state_names: tuple[str, ...]
    complete: bool = True
    settings: SweepSettings = SweepSettings()
    meshes: tuple[str, ...] = ()
    """The meshes whose quantities the table has columns for (a gear train's, with ``mesh_quantities``)."""

    def sweep(self, name: str) -> tuple[SweepPoint, ...]:
        """The points of one sweep (``"up"``, ``"down"`` or ``"fixed"``)."""
        return tuple(p for p in self.points if p.sweep == name)

    def columns(self) -> list[str]:
        """The table's columns: one row per stroboscopic sample; for a gear train, then ``max_force_<mesh>``,
        ``K_v_<mesh>``, ``contact_loss_<mesh>``, ``regime_<mesh>`` of each mesh and ``quantities_over`` (the
        point's values, repeated on each of its rows; empty cells where not measured, and the reason)."""
        from gearsym.io.tables import MESH_COLUMNS

        return ["sweep", self.param, "sample", *self.state_names, "label", "period", "lambda1", "lambda1_per_period",
                "lambda1_error", "reason", *[f"{c}_{m}" for m in self.meshes for c in MESH_COLUMNS],
                *(["quantities_over"] if self.meshes else [])]

    def rows(self) -> list[list]:
        """The CSV table's rows, one per sample (see :meth:`iter_rows`)."""
        return list(self.iter_rows())

    def to_frame(self):
        """The diagram as a pandas DataFrame: one row per stroboscopic sample (:meth:`columns`), the states by
        name; a point with no sample is one row with ``sample`` and the states empty. Needs pandas (the
        ``export`` extra).

        Examples
        --------
        >>> import gearsym
        >>> s = gearsym.load_system("tests/data/ode/duffing.toml", backend="c")
        >>> table = gearsym.bifurcation_diagram(s, start=1.0, stop=1.1, step=0.05,
        ...                                     ss=gearsym.SweepSettings(transient=20, record=4, lyapunov_periods=0))
        >>> frame = table.to_frame()
        >>> len(frame), bool((frame["x"].to_numpy()[:4] == table.points[0].samples[:, 0]).all())
        (12, True)
        """
        from gearsym.io.export import table_frame

        return table_frame(self.columns(), self.iter_rows())

    def iter_rows(self) -> Iterator[list]:
        """The rows one at a time, so a large table is written without being held whole."""
        for p in self.points:
            head = [p.sweep, p.value]
            tail = [p.motion.label, p.motion.period, p.lambda1, p.lambda1_per_period, p.lambda1_error,
                    p.motion.reason, *self._mesh_cells(p)]
            if len(p.samples):
                for k, s in enumerate(p.samples):
                    yield [*head, k, *[float(v) for v in s], *tail]
            else:
                yield [*head, None, *[math.nan] * len(self.state_names), *tail]


    def _mesh_cells(self, p: SweepPoint) -> list:
        """The point's per-mesh cells and ``quantities_over`` (none for a table without meshes)."""
        if not self.meshes:
            return []
        found = {q.mesh: q for q in p.quantities}
        cells: list = []
        for m in self.meshes:
            q = found.get(m)
            cells += [None] * 4 if q is None else [float(q.max_force), float(q.dynamic_factor),
                                                    float(q.contact_loss), q.regime]
        return [*cells, p.quantities_over or f"not measured: {p.motion.label}"]


def table_meshes(system: System, ss: SweepSettings) -> tuple[str, ...]:
    """The meshes whose quantities a diagram's table has columns for: a gear train's, with ``mesh_quantities``."""
    return tuple(system.mesh_names) if ss.mesh_quantities else ()


def parameter_values(start: float, stop: float, step: float) -> np.ndarray:
    """``min(start, stop)`` to ``max(start, stop)`` in steps of ``step``, the end included within rounding.

    Examples
    --------
    >>> parameter_values(0.5, 0.8, 0.1).round(12).tolist()
    [0.5, 0.6, 0.7, 0.8]
    """
    lo, hi = min(start, stop), max(start, stop)
    count = int(math.floor((hi - lo) / step * (1 + 1e-12) + 1e-9)) + 1
    return lo + step * np.arange(count)


PERIODS_PER_CALL = 64
"""Forcing periods one integrator call spans in a sweep when the field has no jump in time (fewer calls,
the same grid); a field with time discontinuities (a jump at phase 0) gets one call per period."""


def periods_per_call(system: System, settings: Settings) -> int:
    """Whole forcing periods per integrator call: 1 when the field jumps at known instants (so a jump at
    phase 0 is always at a call's ends), else up to :data:`PERIODS_PER_CALL` within :data:`CHUNK_STEPS`."""
    if system.library.n_time_events:
        return 1
    return max(1, min(PERIODS_PER_CALL, CHUNK_STEPS // period_steps(system, settings)))


def _transient(system, y, count: int, settings: Settings, bound: float, *, ss: SweepSettings,
               cs: ClassifySettings) -> tuple[np.ndarray, int, np.ndarray | None]:
    """:func:`~gearsym.analysis.transient.run_transient` of ``count`` periods in calls of :func:`periods_per_call`,
    stopped early with ``ss.stop_early`` (:class:`~gearsym.analysis.transient.EarlyStop` of ``ss.record``
    samples): ``(state, periods run, the record of a stopped run or None)``."""
    return run_transient(system, y, count, per=periods_per_call(system, settings), settings=settings, bound=bound,
                         stop=EarlyStop.of(ss.record, cs) if ss.stop_early else None)


def stopped_early(point: SweepPoint, used: int, count: int) -> SweepPoint:
    """``point`` with its reason saying that its transient stopped after ``used`` of ``count`` periods."""
    if used >= count:
        return point
    m = point.motion
    return replace(point, motion=Motion(m.label, m.period, f"{m.reason} (transient stopped after {used} periods: "
                                                           "a block repeated)"))


RECORDING = "while recording ({done} periods)"
"""How the record's bound message says where it was (``{done}``: the periods recorded)."""


def _record(system, y, count, settings, bound) -> np.ndarray:
    """The state at the end of each of ``count`` forcing periods (the stroboscopic samples)."""
    return periods(system, y, count, per=periods_per_call(system, settings), settings=settings, bound=bound,
                   keep=True, what=RECORDING)[1]


def _settled(system, y, count: int, settings: Settings, bound: float, *, ss: SweepSettings,
             cs: ClassifySettings) -> tuple[np.ndarray, int, np.ndarray]:
    """``(state, periods run, record)``: :func:`_transient` of ``count`` periods, then ``ss.record`` recorded
    periods unless the transient stopped early (its window is the record)."""
    y, used, samples = _transient(system, y, count, settings, bound, ss=ss, cs=cs)
    return y, used, _record(system, y, ss.record, settings, bound) if samples is None else samples


def _exponent_of_orbit(system, y, n, T, settings) -> float:
    """``log |mu_max| / (n T)`` from the monodromy over ``n`` periods from ``y`` (a point of the orbit)."""
    M = periodic_flow(system, y, 0.0, n * T, steps=n * period_steps(system, settings), settings=settings,
                       variational=True)[1]
    return float(math.log(abs(multipliers(M)[0])) / (n * T))


def _exponent_by_tangent(system, y, T, periods, settings) -> tuple[float, float, np.ndarray]:
    y, _, logs = tangent_run(system, y, initial_vectors(system.n_state, system.n_state), intervals=periods, dt=T,
                             steps=period_steps(system, settings), settings=settings)
    mean, err = block_statistics(logs[:, :1], T, 20)
    return float(mean[0]), float(err[0]), y


def _measure(system, samples, T, settings, ss, cs):
    """``(motion, samples, lambda1, error, final state)`` of recorded samples."""
    nan = math.nan
    y = samples[-1]
    k = detect_period(samples, tol=cs.period_tol, max_period=cs.max_period)
    if k:
        lam, err = _exponent_of_orbit(system, y, k, T, settings), nan
    elif ss.lyapunov_periods:
        lam, err, y = _exponent_by_tangent(system, y, T, ss.lyapunov_periods, settings)
    else:
        lam, err = nan, nan
    motion = classify(samples, lambda1=None if math.isnan(lam) else lam, error=None if math.isnan(err) else err, cs=cs)
    return motion, samples, lam, err, y


def sweep_point(system: System, y0, *, sweep: str, value: float, settings: Settings, ss: SweepSettings,
                cs: ClassifySettings) -> SweepPoint:
    """Integrate, sample, measure and label one point (``system`` already at ``value``); never raises on failure."""
    n = system.n_state
    T = system.forcing_period
    empty = np.empty((0, n))
    nan = math.nan
    if T is None:
        return SweepPoint(sweep, value, Motion("failed", 0, "no forcing period at this value"), empty, nan, nan, nan,
                          np.full(n, nan))
    try:
        forcing_period_of(system)
    except AperiodicForcingError as err:
        return SweepPoint(sweep, value, Motion("failed", 0, str(err)), empty, nan, nan, T, np.full(n, nan))
    try:
        y, used, samples = _settled(system, np.array(y0, dtype=float), ss.transient, settings, ss.bound, ss=ss,
                                    cs=cs)
    except (Divergent, IntegrationError) as why:
        return failed_point(system, why, sweep=sweep, value=value)
    return stopped_early(point_of_samples(system, samples, sweep=sweep, value=value, settings=settings, ss=ss,
                                          cs=cs), used, ss.transient)


def failed_point(system: System, why: Exception, *, sweep: str, value: float) -> SweepPoint:
    """The point of a run that left the bound (``Divergent``) or failed (:class:`IntegrationError`)."""
    n, nan, T = system.n_state, math.nan, system.forcing_period
    empty = np.empty((0, n))
    if isinstance(why, IntegrationError):
        label = "divergent" if why.status == "diverged" else "failed"
        return SweepPoint(sweep, value, Motion(label, 0, f"{why.status or 'failed'}: {why}"), empty, nan, nan, T,
                          np.full(n, nan))
    return SweepPoint(sweep, value, Motion("divergent", 0, str(why)), empty, nan, nan, T, np.full(n, nan))


def point_of_samples(system: System, samples: np.ndarray, *, sweep: str, value: float, settings: Settings,
                     ss: SweepSettings, cs: ClassifySettings) -> SweepPoint:
    """The rest of :func:`sweep_point` from its recorded stroboscopic samples: measure, settle, label; never raises
    on failure. (The lanes of :mod:`gearsym.analysis.lanes` record many points' samples in one call.)"""
    T = system.forcing_period
    try:
        motion, samples, lam, err, y = _measure(system, samples, T, settings, ss, cs)
        extra, chunk = 0, max(ss.transient, ss.record)
        while motion.label in SETTLING and extra < ss.settle:
            # neither periodic nor chaotic: integrate on, doubling, until a period shows or settle is spent
            step = min(chunk, ss.settle - extra)
            y, used, samples = _settled(system, y, step, settings, ss.bound, ss=ss, cs=cs)
            y = samples[-1]
            extra += used
            chunk *= 2
            if detect_period(samples, tol=cs.period_tol, max_period=cs.max_period) or extra >= ss.settle:
                motion, samples, lam, err, y = _measure(system, samples, T, settings, ss, cs)
        if extra:
            motion = Motion(motion.label, motion.period, f"{motion.reason} (after {extra} more periods of transient)")
        quantities, over = (), ""
        if ss.mesh_quantities and system.mesh_names:
            quantities, over = motion_quantities(system, samples, motion.period, T, settings=settings)
        return SweepPoint(sweep, value, motion, samples, lam, err, T, y, quantities, over)
    except (Divergent, IntegrationError) as why:
        return failed_point(system, why, sweep=sweep, value=value)


__all__ = ["SweepPoint", "SweepSettings", "SweepTable", "failed_point", "parameter_values",
           "point_of_samples", "sweep_point", "table_meshes"]
