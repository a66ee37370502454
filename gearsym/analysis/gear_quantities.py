"""What a gear engineer reads off a run, per mesh: forces, dynamic factor, contact loss and the impact regime.

Everything here is computed from the generated code's per-mesh outputs
(:meth:`gearsym.compile.system.System.mesh_state`: the mesh force, the DTE and
the contact state, derived with the equations) and from the integrator's
event log (every located crossing of a switching surface), never rebuilt from
the equations in Python.

Along a run (an orbit, or any span of a time series), for each mesh:

* the fraction of time in each contact state (drive side, separated, back side),
  from the located crossings;
* the separations (drive contact lost: the drive surface crossed to its
  negative side), the back contacts (the back surface crossed to its negative
  side), the impacts (a contact begun: either of the two entering crossings)
  and the impact velocities (the rate of the surface function there, in the
  model's units);
* the largest mesh force and the dynamic factor ``K_v = max W / W_static``
  (:meth:`~gearsym.compile.system.System.static_forces`);
* the impact-regime label, as in the gear-rattle literature (Kahraman & Singh
  1990): ``no-impact`` (the teeth stay in drive contact), ``single-sided``
  (they separate, but never reach the back side) or ``double-sided`` (back
  contact). The label is read from the contact states the run visits, so a
  run that starts separated is not ``no-impact``.

The engine never imports sympy; neither does this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gearsym.compile.system import System
from gearsym.engine.integrate import flow, steps_for
from gearsym.engine.settings import Settings
from gearsym.errors import IntegrationError, ParameterError, SettingsError

REGIMES = ("no-impact", "single-sided", "double-sided")
"""The impact regimes, from the mildest."""
CONTACT_STATES = {1: "drive", 0: "separated", -1: "back"}
"""The contact state codes of the generated code and their names."""
LOG_ROWS = 4096
"""Crossings logged by the first attempt of a run; a run with more is run again with room for all of them."""


@dataclass(frozen=True)
class MeshSummary:
    """The quantities of one mesh along a run (see the module's text)."""

    mesh: str
    regime: str
    separations: int
    back_contacts: int
    impacts: int
    impact_velocities: tuple[float, ...]
    fractions: dict[str, float]
    max_force: float
    min_force: float
    static_force: float
    dynamic_factor: float
    max_dte: float
    min_dte: float

    @property
    def contact_loss(self) -> float:
        """The fraction of the run out of drive contact (separated or on the back side)."""
        return self.fractions["separated"] + self.fractions["back"]

    def as_dict(self) -> dict:
        return {"mesh": self.mesh, "regime": self.regime, "separations": self.separations,
                "back_contacts": self.back_contacts, "impacts": self.impacts,
                "impact_velocities": list(self.impact_velocities), "fractions": dict(self.fractions),
                "contact_loss": self.contact_loss, "max_force": self.max_force, "min_force": self.min_force,
                "static_force": self.static_force, "dynamic_factor": self.dynamic_factor,
                "max_dte": self.max_dte, "min_dte": self.min_dte}


@dataclass(frozen=True)
class RunQuantities:
    """The :class:`MeshSummary` of every mesh over ``[t0, t1]``, and the force history on the run's grid."""

    t0: float
    t1: float
    meshes: tuple[MeshSummary, ...]
    times: np.ndarray = field(repr=False)
    forces: np.ndarray = field(repr=False)
    """Shape ``(len(times), n_mesh)``: the mesh forces at the grid points."""

    def __getitem__(self, mesh: str) -> MeshSummary:
        for m in self.meshes:
            if m.mesh == mesh:
                return m
        raise KeyError(mesh)

    @property
    def regimes(self) -> tuple[str, ...]:
        return tuple(m.regime for m in self.meshes)

    def as_dict(self) -> dict:
        return {"t0": self.t0, "t1": self.t1, "meshes": [m.as_dict() for m in self.meshes]}


def regime_of(visited: set[int]) -> str:
    """The impact regime of a run that visits these contact states (+1 drive, 0 separated, -1 back)."""
    if -1 in visited:
        return "double-sided"
    if 0 in visited:
        return "single-sided"
    return "no-impact"


def _sides(system: System, t: float, y: np.ndarray) -> np.ndarray:
    return np.where(system.switching(t, y) >= 0.0, 1, -1).astype(np.intc)


def _peak(times: np.ndarray, values: np.ndarray, k: int) -> float:
    """The largest value near grid point ``k``: the vertex of the parabola through its neighbours, when it lies
    between them (a smooth maximum), else the grid value."""
    if 0 < k < len(values) - 1:
        a, b, c = values[k - 1], values[k], values[k + 1]
        curvature = a - 2 * b + c
        if curvature < 0:
            shift = 0.5 * (a - c) / curvature
            if abs(shift) <= 1:
                return float(b - 0.25 * (a - c) * shift)
    return float(values[k])


def run_quantities(system: System, y0, t0: float, t1: float, *, steps: int | None = None,
                   settings: Settings = Settings()) -> RunQuantities:
    """Integrate from ``(t0, y0)`` to ``t1`` and summarise every mesh (see the module's text).

    Parameters
    ----------
    system : System
        A gear train's compiled system.
    y0 : array_like
        The start state.
    t0, t1 : float
        The span (an orbit: one period).
    steps : int, optional
        Grid steps over the span; default ``settings.steps`` per reference period (one period of the first
        mesh: a common period of ``Q`` of them gets ``Q`` times as many), as :func:`~gearsym.engine.integrate.steps_for`;
        ``settings.steps`` over the span for an autonomous model.
    settings : Settings

    Raises
    ------
    NoMeshError
        The model has no meshes (a ``kind = "ode"`` model).
    IntegrationError
        The run fails (divergence, sliding, chattering ...).
    """
    system.require_meshes("impact regime")
    if not isinstance(settings, Settings):
        raise SettingsError(f"settings must be a gearsym Settings value, not {settings!r}")
    if steps is None:   # settings.steps per reference period, as the orbit was shot (a common period of Q has Q x)
        steps = steps_for(system, t1 - t0, settings) if system.reference_period else settings.steps
    run = flow(system, y0, t0, t1, steps=steps, settings=settings, record=True, log_events=LOG_ROWS)
    if run.events > LOG_ROWS:   # every crossing is counted: again, with a row for each (the count is known now)
        run = flow(system, y0, t0, t1, steps=steps, settings=settings, record=True, log_events=run.events)
    if run.event_log is not None and len(run.event_log) != run.events:
        raise IntegrationError(f"{system.name}: {run.events} crossings, but {len(run.event_log)} logged; the "
                               "contact states cannot be followed")
    names = system.switching_names
    times = np.linspace(t0, t1, steps + 1)
    forces, dtes, _ = system.mesh_series(times, np.asarray(run.samples).T)   # shape (grid points, n_mesh) below
    forces, dtes = forces.T, dtes.T
    try:
        static = system.static_forces()
    except ParameterError:
        static = np.full(len(system.mesh_names), np.nan)
    log = run.event_log if run.event_log is not None else np.empty((0, 3 + system.n_state))
    sides = _sides(system, t0, np.asarray(y0, dtype=float))
    out = []
    for j, mesh in enumerate(system.mesh_names):
        drive, back = names.index(f"h_{mesh}_drive"), names.index(f"h_{mesh}_back")
        side = sides.copy()

        def state(s):
            return 1 if s[drive] > 0 else (-1 if s[back] < 0 else 0)

        current, last = state(side), t0
        visited, time_in = {current}, {1: 0.0, 0: 0.0, -1: 0.0}
        separations = back_contacts = impacts = 0
        velocities, event_forces = [], []
        for row in log:
            t, k, new = float(row[0]), int(row[1]), int(row[2])
            side[k] = new
            if k not in (drive, back):
                continue
            y = row[3:]
            if (k, new) == (drive, -1):
                separations += 1
            elif (k, new) == (back, -1):
                back_contacts += 1
            if (k, new) in ((drive, 1), (back, -1)):
                impacts += 1
                dhdy, dhdt = system.switching_gradient(t, y)
                velocities.append(float(abs(dhdy[k] @ system.rhs(t, y, sides=side) + dhdt[k])))
            event_forces.append(system.mesh_state(t, y, sides=side)[0][j])
            time_in[current] += t - last
            current, last = state(side), t
            visited.add(current)
        time_in[current] += t1 - last
        span = t1 - t0
        k_max = int(np.argmax(forces[:, j]))
        peak = max([_peak(times, forces[:, j], k_max), *event_forces])
        out.append(MeshSummary(
            mesh=mesh, regime=regime_of(visited), separations=separations, back_contacts=back_contacts,
            impacts=impacts, impact_velocities=tuple(velocities),
            fractions={CONTACT_STATES[c]: time_in[c] / span for c in (1, 0, -1)},
            max_force=peak, min_force=float(min([forces[:, j].min(), *event_forces])),
            static_force=float(static[j]),
            dynamic_factor=float(peak / static[j]) if static[j] > 0 else float("nan"),
            max_dte=float(dtes[:, j].max()), min_dte=float(dtes[:, j].min())))
    return RunQuantities(float(t0), float(t1), tuple(out), times, forces)


def orbit_quantities(system: System, orbit, *, settings: Settings = Settings()) -> RunQuantities:
    """:func:`run_quantities` over one period of a converged periodic orbit (:func:`gearsym.analysis.shooting.shoot`)."""
    if not getattr(orbit, "converged", False):
        raise ParameterError("the orbit did not converge, so it has no gear quantities")
    return run_quantities(system, orbit.state, 0.0, float(orbit.period), settings=settings)


def motion_quantities(system: System, samples: np.ndarray, period: int, T: float, *,
                      settings: Settings = Settings()) -> tuple[tuple[MeshSummary, ...], str]:
    """The mesh quantities of a long-time motion sampled once per forcing period, and what they are over.

    ``samples`` are the stroboscopic states at forcing phase 0 (a sweep point's record), ``period`` the motion's
    period in forcing periods (0: none found), ``T`` the forcing period. A periodic motion is measured over one
    period of its orbit, from the last sample (``"orbit (n T)"``). A motion with no period has no orbit: it is
    measured over the recorded window, from the first sample to the last (``"window (k T, no period)"``), and the
    values are those of that stretch only. With no samples, or a run that fails, there is nothing to measure: no
    summaries, and the reason. A model without meshes gets ``((), "")``.
    """
    if not system.mesh_names:
        return (), ""
    samples = np.asarray(samples, dtype=float)
    if period > 0 and len(samples):
        start, span, over = samples[-1], period * T, f"orbit ({period} T)"
    elif len(samples) >= 2:
        start, span = samples[0], (len(samples) - 1) * T
        over = f"window ({len(samples) - 1} T, no period)"
    else:
        return (), "not measured: no recorded motion"
    try:
        return run_quantities(system, start, 0.0, span, settings=settings).meshes, over
    except IntegrationError as err:
        return (), f"not measured: {err.problems[0]}"


def mesh_value(quantities, quantity: str) -> float:
    """A map's value of a mesh quantity (:mod:`gearsym.analysis.plane`) from a point's :class:`MeshSummary` of
    each mesh: the largest ``K_v`` or contact loss, or the index of the most severe regime; ``nan`` with none
    (a ``K_v`` that is ``nan`` for a mesh, its static force not positive, counts as none)."""
    if quantity == "regime":
        values = [float(REGIMES.index(q.regime)) for q in quantities]
    elif quantity == "dynamic_factor":
        values = [q.dynamic_factor for q in quantities if math.isfinite(q.dynamic_factor)]
    else:
        values = [q.contact_loss for q in quantities]
    return max(values) if values else math.nan


UNITS = ("model", "physical")
"""The units a result is given in: the model's own (dimensionless for a derived train) or SI-derived."""


def frequency_hz(omega: float, scales: dict[str, float]) -> float:
    """A model angular frequency (``omega``, per unit of model time) in Hz."""
    return float(omega) / scales["time"] / (2.0 * np.pi)


RPM_MISSING = ("the model file names no operating.rpm_of (the member whose shaft speed a frequency in rpm is "
               "of), so the frequency is given in Hz only")
"""Why a physical result has no frequency in rpm."""


def frequency_rpm(omega: float, scales: dict[str, float]) -> float | None:
    """A model angular frequency (``omega``, the first mesh's) as the shaft speed in rpm of the member that the
    model file's ``operating.rpm_of`` names (``scales["rpm"]``); ``None`` when it names none."""
    return None if "rpm" not in scales else float(omega) * scales["rpm"]


def physical_frequency(system: System, scales: dict[str, float]) -> dict:
    """The physical block's frequencies of ``system`` at its ``omega`` (none without one): ``omega_hz``, and
    ``omega_rpm`` with ``rpm_of`` (:func:`frequency_rpm`), or ``rpm_missing`` saying why not."""
    if "omega" not in system.params:
        return {}
    omega = system.params["omega"]
    rpm = frequency_rpm(omega, scales)
    return {"omega_hz": frequency_hz(omega, scales)} | (
        {"rpm_missing": RPM_MISSING} if rpm is None else {"omega_rpm": rpm, "rpm_of": system.rpm_of})


def summary_in_units(mesh: MeshSummary, scales: dict[str, float] | None) -> dict:
    """:meth:`MeshSummary.as_dict` in the model's units (``scales`` ``None``) or physical ones: forces in N, the
    DTE in um, impact velocities in m/s; fractions, counts and the dynamic factor have no unit."""
    out = mesh.as_dict()
    if scales is None:
        return out | {"units": {"force": "model", "dte": "model", "impact_velocity": "model"}}
    force, um, speed = scales["force"], scales["length"] * 1e6, scales["length"] / scales["time"]
    out |= {key: out[key] * force for key in ("max_force", "min_force", "static_force")}
    out |= {key: out[key] * um for key in ("max_dte", "min_dte")}
    out["impact_velocities"] = [v * speed for v in out["impact_velocities"]]
    return out | {"units": {"force": "N", "dte": "um", "impact_velocity": "m/s"}}


FREQUENCY = "omega"
"""The parameter that is a frequency (the first mesh's, per unit of model time): in physical units it gets Hz and,
with ``operating.rpm_of``, rpm columns."""


def table_in_units(columns: list[str], rows, scales: dict[str, float], *, frequencies=(), forces=(),
                   rates=()) -> tuple[list[str], object, dict[str, str]]:
    """A table's ``(columns, rows, column_units)`` in physical units, as ``periodic`` and ``timeseries`` give them.

    After each column of ``frequencies`` (kept in the model's units, as the run was asked) come
    ``<column>_hz`` (:func:`frequency_hz`) and, when the model file names ``rpm_of``, ``<column>_rpm``
    (:func:`frequency_rpm`); the columns of ``forces`` are converted in place to N and those of ``rates`` (per
    unit of model time, as ``lambda1``) to 1/s; every other column is as the model gives it (``"model"``).
    ``rows`` is any iterable of rows; the rows returned are converted one at a time (empty cells stay empty).
    """
    index = {c: k for k, c in enumerate(columns)}
    freq = {index[c] for c in frequencies}
    factor = {index[c]: scales["force"] for c in forces} | {index[c]: 1.0 / scales["time"] for c in rates}
    unit = {index[c]: "N" for c in forces} | {index[c]: "1/s" for c in rates}
    out, units = [], {}
    for k, c in enumerate(columns):
        out.append(c)
        units[c] = unit.get(k, "model")
        if k in freq:
            extra = [(f"{c}_hz", "Hz")] + ([(f"{c}_rpm", "rpm")] if "rpm" in scales else [])
            for name, u in extra:
                out.append(name)
                units[name] = u

    def scaled(v, k):
        return None if v is None else float(v) * factor[k]

    def convert(row):
        cells = []
        for k, v in enumerate(row):
            cells.append(scaled(v, k) if k in factor else v)
            if k in freq:
                cells.append(None if v is None else frequency_hz(v, scales))
                if "rpm" in scales:
                    cells.append(None if v is None else frequency_rpm(v, scales))
        return cells

    return out, (convert(r) for r in rows), units
