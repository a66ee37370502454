"""Time series and their amplitude spectra: the time history, phase portrait, Poincaré points and FFT.

:func:`timeseries` integrates past a transient and records the state on an
equal grid over whole forcing periods (:func:`gearsym.engine.simulate.simulate`,
every crossing located). :func:`amplitude_spectrum` is the single-sided FFT
amplitude of one coordinate, its mean removed, with a rectangular window:
over whole periods a period-n motion gives exact lines at multiples of
``1/n`` of the forcing frequency. The frequency axis is in units of the
forcing frequency ``1/T`` (the mesh frequency of the built-in gear models),
or in cycles per unit of model time for an autonomous model.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from gearsym.analysis.lyapunov import advance, start_state
from gearsym.compile.inputs import real_problem
from gearsym.compile.system import System
from gearsym.engine.arguments import real_array, require_system
from gearsym.engine.settings import Settings, check_fields, check_types
from gearsym.engine.simulate import Events, simulate, step_size, steps_over
from gearsym.errors import IntegrationError, ParameterError, SettingsError


@dataclass(frozen=True)
class Spectrum:
    """Single-sided amplitude spectrum of each state.

    Attributes
    ----------
    frequency : ndarray
        Shape ``(m,)``, in ``unit``.
    amplitude : ndarray
        Shape ``(n, m)``: ``2 |X_k| / N`` of each state, its mean removed.
    unit : str
        ``"forcing frequency"`` or ``"cycles per unit time"``.
    """

    frequency: np.ndarray
    amplitude: np.ndarray
    unit: str

    def to_frame(self, state_names=None):
        """The spectrum as a pandas DataFrame: ``frequency`` and one column per state (``state_names``, else
        ``y0``, ``y1``, ...), one row per frequency. Needs pandas (the ``export`` extra).

        Examples
        --------
        >>> s = Spectrum(np.array([0.0, 0.5]), np.array([[0.0, 2.0], [0.0, 1.0]]), "forcing frequency")
        >>> s.to_frame(["x", "v"]).to_dict("list")
        {'frequency': [0.0, 0.5], 'x': [0.0, 2.0], 'v': [0.0, 1.0]}
        """
        from gearsym.io.export import table_frame

        names = list(state_names) if state_names is not None else [f"y{k}" for k in range(len(self.amplitude))]
        return table_frame(["frequency", *names],
                           ([float(f), *[float(a) for a in amp]] for f, amp in zip(self.frequency, self.amplitude.T)))


def amplitude_spectrum(y, dt: float, *, unit_period: float | None = None) -> Spectrum:
    """The amplitude spectrum of the rows of ``y`` (one per state) sampled every ``dt``.

    ``unit_period``: express the frequency in units of ``1 / unit_period``
    (the forcing frequency); ``None`` gives cycles per unit time.

    Examples
    --------
    >>> t = np.arange(64) * (2 * np.pi / 16)          # 4 periods of 2 pi, 16 samples each
    >>> s = amplitude_spectrum(np.cos(3 * t)[None, :] + 0.5 * np.cos(t)[None, :], t[1], unit_period=2 * np.pi)
    >>> [(float(f), round(float(a), 12)) for f, a in zip(s.frequency, s.amplitude[0]) if a > 1e-9]
    [(1.0, 0.5), (3.0, 1.0)]
    """
    Y = np.atleast_2d(real_array("y (one row of samples per state)", y, ndim=(1, 2)))
    problems = []
    if Y.shape[1] < 2:
        problems.append(f"y must hold at least 2 samples per row, not {Y.shape[1]}")
    for name, value in (("dt", dt), ("unit_period", unit_period)):
        if (value is not None or name == "dt") and (real_problem(value) is not None or not value > 0):
            problems.append(f"{name} must be a positive finite number, not {value!r}"[:120])
    if problems:
        raise ParameterError(problems)
    N = Y.shape[1]
    X = np.fft.rfft(Y - Y.mean(axis=1, keepdims=True), axis=1)
    amp = np.abs(X) * (2.0 / N)
    if N % 2 == 0:
        amp[:, -1] /= 2.0   # the Nyquist bin has no mirror
    f = np.fft.rfftfreq(N, dt)
    if unit_period is not None:
        f = f * unit_period
    return Spectrum(f, amp, "forcing frequency" if unit_period is not None else "cycles per unit time")


@dataclass(frozen=True)
class TimeSeriesSettings:
    """What :func:`timeseries` records (validated).

    Attributes
    ----------
    transient : float
        Discarded first: reference periods (whole; one period of the first
        mesh, whatever the common period) for a forced model, model time for
        an autonomous one.
    duration : float
        Recorded: reference periods (whole) or model time. The spectrum's
        resolution is ``1 / duration`` of the reference frequency; the
        stroboscopic samples are one per common period.
    samples_per_period : int
        Output samples per reference period (per unit time if autonomous); the
        spectrum reaches half of it.
    """

    transient: float = 1000.0
    duration: float = 200.0
    samples_per_period: int = 128

    def __post_init__(self) -> None:
        problems: list[str] = []
        check_fields(problems, {f.name: getattr(self, f.name) for f in fields(self)}, {
            "duration": ("positive",), "samples_per_period": ("whole", 2, 2**20), "transient": ("nonnegative",)})
        if not problems and self.duration * self.samples_per_period > 2**26:
            problems.append(f"duration * samples_per_period = {self.duration * self.samples_per_period:g} samples, "
                            f"more than {2**26}")
        if problems:
            raise SettingsError(problems)


@dataclass(frozen=True)
class TimeSeries:
    """A recorded stretch of the attractor.

    Attributes
    ----------
    t : ndarray
        Times, shape ``(m,)``, from the end of the transient.
    y : ndarray
        States, shape ``(n, m)``.
    poincare : ndarray
        The samples at forcing phase 0 within the record, shape ``(k, n)`` (empty if autonomous): phase 0 of the
        common period, one sample per common period from the first one after the transient.
    spectrum : Spectrum
    events : Events
        Every switching crossing within the record.
    period : float or None
    mesh_names : tuple of str
        A gear train's meshes (empty for a model without meshes).
    forces, dtes : ndarray or None
        A gear train's mesh force and dynamic transmission error at each sample, shape ``(n_mesh, m)``, in the
        model's units (:meth:`~gearsym.compile.system.System.mesh_series`); ``None`` without meshes.
    force_spectrum : Spectrum or None
        The amplitude spectrum of each mesh force (rows as ``forces``), as :attr:`spectrum` is of the states.
    time_unit : str
        The unit of ``t`` and ``period``: empty for the model's own time, ``"s"`` for :meth:`in_seconds`.
    spectrum_span : float or None
        What the spectra are over, in the record's counts (reference periods, or model time): the whole record,
        or with a common period of ``Q > 1`` reference periods its last whole common periods (a record of 40
        reference periods at ``Q = 25``: the last 25), so that every line is exact.
    """

    t: np.ndarray
    y: np.ndarray
    poincare: np.ndarray
    spectrum: Spectrum
    events: Events = field(repr=False)
    period: float | None
    state_names: tuple[str, ...] = ()
    params: dict = field(default_factory=dict)
    mesh_names: tuple[str, ...] = ()
    forces: np.ndarray | None = field(default=None, repr=False)
    dtes: np.ndarray | None = field(default=None, repr=False)
    force_spectrum: Spectrum | None = field(default=None, repr=False)
    time_unit: str = ""
    spectrum_span: float | None = None

    def in_seconds(self, scales: dict[str, float]) -> "TimeSeries":
        """The record with its time in s and its spectra's frequency in Hz, the mesh forces in N and the DTE in
        um (``scales``: :meth:`~gearsym.compile.system.System.physical_scales`); the states as they are."""
        from dataclasses import replace

        if self.time_unit:
            raise ParameterError("this time series is already in seconds")
        hz = 1.0 / ((self.period or 1.0) * scales["time"])   # one unit of the spectra's frequency, in Hz

        def spectrum(s: Spectrum | None, factor: float) -> Spectrum | None:
            return None if s is None else Spectrum(s.frequency * hz, s.amplitude * factor, "Hz")
        return replace(self, t=self.t * scales["time"], period=None if self.period is None else
                       self.period * scales["time"], spectrum=spectrum(self.spectrum, 1.0),
                       forces=None if self.forces is None else self.forces * scales["force"],
                       dtes=None if self.dtes is None else self.dtes * scales["length"] * 1e6,
                       force_spectrum=spectrum(self.force_spectrum, scales["force"]), time_unit="s")

    def _names(self) -> list[str]:
        return list(self.state_names) if len(self.state_names) == len(self.y) else [f"y{k}" for k in range(len(self.y))]

    def to_frame(self):
        """The record as a pandas DataFrame: ``t`` and one column per state, one row per sample. Needs pandas (the
        ``export`` extra); the spectrum's own is ``series.spectrum.to_frame(series.state_names)``.

        Examples
        --------
        >>> import gearsym
        >>> s = gearsym.load_system("tests/data/ode/duffing.toml", backend="c")
        >>> ts = gearsym.timeseries(s, ts=gearsym.TimeSeriesSettings(transient=10, duration=4))
        >>> frame = ts.to_frame()
        >>> list(frame.columns), bool((frame["xd"].to_numpy() == ts.y[1]).all())
        (['t', 'x', 'xd'], True)
        """
        from gearsym.io.export import table_frame

        return table_frame(["t", *self._names()], ([float(t), *[float(x) for x in y]] for t, y in zip(self.t, self.y.T)))

    def to_xarray(self):
        """The record as an xarray Dataset: one variable per state along the dimension ``t``. Needs xarray (the
        ``export`` extra); ``series.to_xarray()["x"].sel(t=slice(0, 2))`` is state ``x`` over ``0 <= t <= 2``."""
        from gearsym.io.export import require

        xr = require("xarray")
        return xr.Dataset({n: ("t", self.y[k]) for k, n in enumerate(self._names())}, coords={"t": self.t},
                          attrs={"period": -1.0 if self.period is None else float(self.period)})


def timeseries(system: System, y0=None, *, settings: Settings = Settings(),
               ts: TimeSeriesSettings = TimeSeriesSettings()) -> TimeSeries:
    """Record ``ts.duration`` of the attractor reached from ``y0`` (rest when ``None``) after ``ts.transient``.

    Raises
    ------
    IntegrationError
        The trajectory diverged, slid or chattered.

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> r = timeseries(s, ts=TimeSeriesSettings(transient=200, duration=10, samples_per_period=32))
    >>> r.y.shape, r.poincare.shape
    ((2, 321), (11, 2))
    >>> float(r.spectrum.frequency[np.argmax(r.spectrum.amplitude[0])])   # the response is at the forcing frequency
    1.0
    """
    require_system(system)
    problems: list[str] = []
    check_types(problems, [("ts", ts, TimeSeriesSettings), ("settings", settings, Settings)])
    if problems:
        raise SettingsError(problems)
    T = system.forcing_period
    if T is not None:
        bad = [f"{k} = {v!r}" for k, v in (("transient", ts.transient), ("duration", ts.duration)) if v != round(v)]
        if bad:
            raise SettingsError(f"{', '.join(bad)}: for a forced model these count forcing periods and must be whole "
                                "numbers")
    if T is not None:   # counts in reference periods (one mesh period), whatever the common period
        T = system.reference_period
    unit = T if T is not None else 1.0
    q = (system.period_multiple or 1) if T is not None else 1
    every = ts.samples_per_period * q   # the stroboscopic samples: each common period
    # a common period of q reference periods: the Poincare points at its phase 0 (the first one after the
    # transient), and the spectrum over whole common periods (the last ones of the record), so that its lines are
    # exact; a record shorter than one common period has none
    first = (-int(round(ts.transient))) % q * ts.samples_per_period
    whole = int(round(ts.duration)) // q * q
    if whole == 0:
        raise SettingsError(f"duration = {ts.duration:g} reference periods holds no whole common period of "
                            f"{system.name} ({q} reference periods), so its spectrum has no exact lines; record at "
                            f"least {q}")
    y = start_state(system, y0)
    t0 = ts.transient * unit
    # the transient at the record's step (simulate's: settings.steps per reference period, whatever Q is)
    y = advance(system, y, 0.0, t0, steps=max(1, steps_over(t0, step_size(system, settings))) if t0 else 1,
                settings=settings)
    m = int(round(ts.duration * ts.samples_per_period))
    grid = t0 + (unit / ts.samples_per_period) * np.arange(m + 1)
    sim = simulate(system, y, (t0, float(grid[-1])), t_eval=grid, settings=settings)
    if not sim.success:
        raise IntegrationError(sim.message, status=sim.status)
    window = slice(m - whole * ts.samples_per_period, m) if q > 1 else slice(0, m)
    spec = amplitude_spectrum(sim.y[:, window], unit / ts.samples_per_period, unit_period=T)
    strobe = sim.y[:, first::every].T.copy() if T is not None else np.empty((0, system.n_state))
    forces = dtes = force_spec = None
    if system.mesh_names:
        forces, dtes, _ = system.mesh_series(sim.t, sim.y)
        force_spec = amplitude_spectrum(forces[:, window], unit / ts.samples_per_period, unit_period=T)
    return TimeSeries(sim.t, sim.y, strobe, spec, sim.events, T, system.state_names, dict(system.params),
                      tuple(system.mesh_names), forces, dtes, force_spec,
                      spectrum_span=float(whole) if q > 1 else float(ts.duration))


__all__ = ["Spectrum", "TimeSeries", "TimeSeriesSettings", "amplitude_spectrum", "timeseries"]
