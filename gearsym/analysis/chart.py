"""Stability charts: every fold, period-doubling, Neimark-Sacker and grazing locus in a box of two parameters.

The chart of ``system`` over ``x in [a, b]``, ``y in [c, d]`` is built in
four steps:

1. **Seeds.** Resonance curves in ``x`` over ``[a, b]``
   (:func:`~gearsym.analysis.continuation.resonance_curve`, with the
   period-doubled branches of ``subharmonics``) at ``seeds`` values of ``y``
   spread inside ``[c, d]``. Their fold, period-doubling and Neimark-Sacker
   points are the seeds, and their grazing points when ``grazing`` is among
   the kinds (one locus per orbit that touches several surfaces at once); a
   labelled point whose multipliers do not show the
   bifurcation (a doubled branch closing at its parent's period doubling,
   where the doubled orbit has a multiplier at +1) is dropped.
2. **Loci.** Each seed is continued both ways in ``(x, y)``
   (:func:`~gearsym.analysis.loci.continue_locus`), clipped to the box. A
   seed that lies on a locus already traced (same kind and period: the
   locus, read at the seed's ``y`` and corrected onto itself there, passes
   through the seed's ``x`` within ``same_tol``) is not traced again, so
   each curve is drawn once.
3. **Regions.** The box is rasterised (``resolution`` cells a side); the
   cells that a locus passes through are walls, and the connected sets of
   the other cells (side neighbours) are the regions. Regions smaller than
   ``min_region`` of the box are slivers along a locus and get no label.
4. **Labels.** One start per region, at its deepest cell (farthest from
   walls and edges), is integrated from ``y0`` (rest by default),
   classified and, if periodic, shot
   (:func:`gearsym.analysis.basins.settle`, which uses the sweep's
   classification and Lyapunov exponent). Where several attractors coexist
   the label is that of the one reached from ``y0``. The starts run through
   :class:`~gearsym.engine.executor.Executor`. With
   ``ChartSettings(regimes=True)`` each start's motion is also measured per
   mesh (:mod:`gearsym.analysis.chart_regimes`): an impact-regime chart.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from numbers import Real
from dataclasses import dataclass, field, fields, replace

import numpy as np

from gearsym.analysis.basins import BasinSettings, settle, settle_lanes
from gearsym.analysis.chart_raster import regions_of
from gearsym.analysis.chart_regimes import outcome_regimes, probe_cells, probe_note, regime_text
from gearsym.analysis.chart_seeds import Seed, corrected_x, duplicate, on_locus, seeds_of, trace
from gearsym.analysis.classify import ClassifySettings
from gearsym.analysis.lanes import task_blocks, uses_lanes
from gearsym.analysis.lyapunov import start_state
from gearsym.analysis.continuation import ContinuationSettings
from gearsym.analysis.loci import KINDS, LocusPoint, LocusSettings
from gearsym.analysis.plane import Axis, check_plane
from gearsym.compile.system import System
from gearsym.engine.arguments import require_system
from gearsym.engine.executor import Executor
from gearsym.engine.settings import Settings, check_fields, check_types
from gearsym.errors import GearsymError, Interrupted, ParameterError, SettingsError

MAX_RESOLUTION = 2000
"""Raster cells a side at most: 4 million cells, a few hundred MB while the regions are found."""
CHART_LOCUS = LocusSettings(max_points=300)
"""The chart's locus settings: fewer points than a single locus run, so that a locus that cannot get past a
corner of a non-smooth system stops early."""
ALIASES = {"fold": "fold", "pd": "period-doubling", "ns": "neimark-sacker", "grazing": "grazing",
           "period-doubling": "period-doubling", "neimark-sacker": "neimark-sacker"}
"""Short and long names of the locus kinds."""
SHORT = {"fold": "fold", "period-doubling": "pd", "neimark-sacker": "ns", "grazing": "grazing"}
KIND_NAMES = "fold, pd, ns, grazing"
"""The locus kinds a chart draws, as a message lists them."""


@dataclass(frozen=True)
class ChartSettings:
    """What a chart computes (validated).

    Attributes
    ----------
    seeds : int
        Resonance curves (values of ``y``) that seed the loci (default 3).
    subharmonics : tuple of int
        Period multiples of the seeding curves' doubled branches (default ``(2,)``).
    resolution : int
        Raster cells along each axis for the regions (default 160).
    min_region : float
        Regions smaller than this fraction of the box get no label (default 0.002).
    same_tol : float
        A seed within ``same_tol (1 + |x|)`` of a traced locus of its kind and period is on it (default 1e-5).
    multiplier_tol : float
        A fold or period-doubling seed needs a multiplier within this of +1 or -1 (default 1e-3); a
        Neimark-Sacker seed a complex pair within 10 times this of the unit circle... or 0.05, the larger.
    transient, record, lyapunov_periods : int
        The region starts' work (see :class:`~gearsym.analysis.basins.BasinSettings`).
    settle : int
        Forcing periods (at most) that a region's start with neither a period nor
        chaos is integrated further (default 10000, as for a bifurcation diagram:
        trains with soft shafts have slow shaft modes that 500 periods do not settle).
    regimes : bool
        Label each region by the impact regime of every mesh as well
        (:mod:`gearsym.analysis.chart_regimes`; default False): a gear train's
        impact-regime chart.
    regime_probes : int
        With ``regimes``: also start on a lattice of ``regime_probes`` x
        ``regime_probes`` cells over the box (default 0: none), each measured
        the same way. A region whose probes disagree with its own start holds
        motions of several regimes (a boundary that is no locus: the grazing of
        a chaotic attractor); the figure shades each cell as its nearest start
        in its region.
    """

    seeds: int = 3
    subharmonics: tuple[int, ...] = (2,)
    resolution: int = 160
    min_region: float = 0.002
    same_tol: float = 1e-5
    multiplier_tol: float = 1e-3
    transient: int = 500
    record: int = 32
    lyapunov_periods: int = 500
    settle: int = 10000
    regimes: bool = False
    regime_probes: int = 0

    def __post_init__(self) -> None:
        problems: list[str] = []
        check_fields(problems, {f.name: getattr(self, f.name) for f in fields(self)}, {
            "seeds": ("whole", 1, 1000), "resolution": ("whole", 8, MAX_RESOLUTION), "min_region": ("positive", 1.0),
            "same_tol": ("positive", 1.0), "multiplier_tol": ("positive", 1.0), "transient": ("whole", 0, 10**8),
            "record": ("whole", 2, 10**6), "lyapunov_periods": ("whole", 0, 10**8),
            "settle": ("whole", 0, 10**8), "regime_probes": ("whole", 0, 100)})
        if self.regimes is not True and self.regimes is not False:
            problems.append(f"regimes must be True or False, not {self.regimes!r}")
        try:
            ContinuationSettings(subharmonics=self.subharmonics)
        except SettingsError as err:
            problems += list(err.problems)
        if problems:
            raise SettingsError(problems)

    def basin(self) -> BasinSettings:
        return BasinSettings(transient=self.transient, record=self.record, lyapunov_periods=self.lyapunov_periods,
                             settle=self.settle)

    def as_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v) for f in fields(self)}


@dataclass(frozen=True)
class ChartLocus:
    """One locus of a chart: its kind, the orbit's period (forcing periods), its points in order, how its ends ended."""

    id: int
    kind: str
    multiple: int
    points: tuple[LocusPoint, ...] = field(repr=False)
    ends: tuple[str, str] = ("", "")
    surface: str = ""
    """The switching surface of a grazing locus (empty for the other kinds)."""

    @property
    def xy(self) -> np.ndarray:
        return np.array([(p.x, p.y) for p in self.points]).reshape(-1, 2)

    @property
    def codim2(self) -> tuple[LocusPoint, ...]:
        """The labelled codimension-2 points (cusp, fold-flip, 1:2 and 1:1 resonance)."""
        return tuple(p for p in self.points if p.label)

    @property
    def label(self) -> str:
        """The kind as tables and summaries write it: ``grazing <surface>`` for a grazing locus."""
        return f"grazing {self.surface}" if self.surface else self.kind

    @property
    def name(self) -> str:
        return f"{self.label} ({self.multiple}T)"


@dataclass(frozen=True)
class Region:
    """A region between the loci: its sample point and the motion found there."""

    id: int
    x: float
    y: float
    label: str
    period: int
    reason: str
    cells: int
    stable: bool | None = None
    regimes: tuple[str, ...] = ()
    """The impact regime of each mesh (``System.mesh_names``) of the motion found there, when the chart was asked
    for them (:attr:`ChartSettings.regimes`); empty otherwise or where the motion has none (a divergent start)."""
    state: np.ndarray | None = field(default=None, repr=False)
    """The start (at time 0) of the run the regimes were measured on: the shot orbit's state, else the state after
    the transient."""
    span: float = 0.0
    """That run's length in model time: the orbit's period, else the recorded forcing periods."""
    probes: tuple[tuple[float, float, tuple[str, ...]], ...] = ()
    """``(x, y, regimes)`` of the region's lattice probes (:attr:`ChartSettings.regime_probes`)."""


@dataclass(frozen=True)
class Chart:
    """A stability chart: the box, the loci, the labelled regions and the seeds they came from.

    ``region_map[iy, ix]`` is the region id of each raster cell (``-1``: a
    wall or an unlabelled sliver), ``x``, ``y`` are ``(name, lo, hi)``;
    ``meshes`` names the meshes of the regions' regimes (an impact-regime chart).
    """

    x: tuple[str, float, float]
    y: tuple[str, float, float]
    loci: tuple[ChartLocus, ...]
    regions: tuple[Region, ...]
    seeds: tuple[Seed, ...]
    region_map: np.ndarray = field(repr=False)
    complete: bool = True
    meshes: tuple[str, ...] = ()

    def columns(self) -> list[str]:
        names = [self.x[0], self.y[0]]
        if names[0] == names[1]:   # pragma: no cover - refused earlier
            names = [f"{names[0]}_x", f"{names[1]}_y"]
        for k, n in enumerate(names):
            if n in ("locus", "kind", "multiple", "point", "codim2"):
                names[k] = f"{n}_param"
        return ["locus", "kind", "multiple", "point", *names, "codim2"]

    def rows(self) -> list[list]:
        return [[L.id, L.label, L.multiple, k, p.x, p.y, p.label] for L in self.loci for k, p in enumerate(L.points)]

    def to_frame(self):
        """The loci's points as a pandas DataFrame, one row per point (:meth:`columns`; the regions are in
        :meth:`to_xarray`). Needs pandas (the ``export`` extra)."""
        from gearsym.io.export import table_frame

        return table_frame(self.columns(), self.rows())

    def to_xarray(self):
        """The raster of regions as an xarray Dataset on the dimensions (``y`` name, ``x`` name), the cell
        centres as coordinates: ``region`` (the region id, -1 on a wall) and ``label`` (its motion, empty on a
        wall). Needs xarray (the ``export`` extra).

        Examples
        --------
        >>> c = Chart(("omega", 1.0, 2.0), ("F", 0.0, 1.0), (), (Region(0, 1.25, 0.5, "period-1", 1, "repeats", 2),),
        ...           (), np.array([[0, -1], [0, -1]]))
        >>> ds = c.to_xarray()
        >>> ds["omega"].values.tolist(), ds["label"].sel(omega=1.25, F=0.75).item()
        ([1.25, 1.75], 'period-1')
        """
        from gearsym.io.export import require

        xr = require("xarray")
        ny, nx = self.region_map.shape
        (xlo, xhi), (ylo, yhi) = sorted(self.x[1:]), sorted(self.y[1:])
        xs = xlo + (np.arange(nx) + 0.5) * (xhi - xlo) / nx
        ys = ylo + (np.arange(ny) + 0.5) * (yhi - ylo) / ny
        names = {r.id: r.label for r in self.regions}
        labels = np.array([[names.get(int(k), "") for k in row] for row in self.region_map], dtype=str).reshape(ny, nx)
        dims = (self.y[0], self.x[0])
        return xr.Dataset({"region": (dims, self.region_map), "label": (dims, labels)},
                          coords={self.y[0]: ys, self.x[0]: xs})

    def meta(self) -> dict:
        return {"x": {"param": self.x[0], "start": self.x[1], "stop": self.x[2]},
                "y": {"param": self.y[0], "start": self.y[1], "stop": self.y[2]}, "complete": self.complete,
                "loci": [{"id": L.id, "kind": L.kind, "multiple": L.multiple, "points": len(L.points),
                          "ends": list(L.ends)} | ({"surface": L.surface} if L.surface else {}) for L in self.loci],
                "regions": [{"id": r.id, self.x[0]: r.x, self.y[0]: r.y, "label": r.label, "period": r.period,
                             "stable": r.stable, "cells": r.cells, "reason": r.reason}
                            | ({"regimes": list(r.regimes), "state": r.state.tolist(), "span": r.span}
                               if r.regimes else {})
                            | ({"probes": [{self.x[0]: px, self.y[0]: py, "regimes": list(pr)} for px, py, pr in r.probes]}
                               if r.probes else {}) for r in self.regions],
                "seeds": [{"kind": s.kind, "multiple": s.multiple, self.x[0]: s.x, self.y[0]: s.y, "locus": s.locus,
                           "note": s.note} | ({"surface": s.surface} if s.surface else {}) for s in self.seeds]}


def kinds_of(names: Sequence[str]) -> tuple[str, ...]:
    """Locus kinds from their short (``fold``, ``pd``, ``ns``) or long names; :class:`SettingsError` if unknown.

    Examples
    --------
    >>> kinds_of(["pd", "fold"])
    ('fold', 'period-doubling')
    """
    unknown = [n for n in names if n not in ALIASES]
    if unknown:
        raise SettingsError([f"{n!r} is not a locus kind ({KIND_NAMES})" for n in unknown])
    if not names:
        raise SettingsError(f"at least one locus kind is needed ({KIND_NAMES})")
    wanted = {ALIASES[n] for n in names}
    return tuple(k for k in KINDS if k in wanted)


def seed_values(lo: float, hi: float, count: int) -> list[float]:
    """``count`` values spread inside ``[lo, hi]``: the midpoints of ``count`` equal parts.

    Examples
    --------
    >>> seed_values(0.0, 1.0, 2)
    [0.25, 0.75]
    """
    return [lo + (hi - lo) * (k + 0.5) / count for k in range(count)]


def _region_task(shared: tuple, item: tuple):
    system, xname, yname, y0, settings, bs, cs, regimes = shared
    xv, yv = item
    at = system.with_params(**{xname: xv, yname: yv})
    outcome = settle(at, y0, settings=settings, bs=bs, cs=cs)
    return outcome, (outcome_regimes(at, outcome, settings=settings, record=bs.record) if regimes else ((), None, 0.0))


def _region_block(shared: tuple, block: tuple) -> list:
    """:func:`_region_task` of each of a block of region starts, their transients and records in lanes
    (:func:`~gearsym.analysis.basins.settle_lanes`: the same outcomes)."""
    system, xname, yname, y0, settings, bs, cs, regimes = shared
    ats = [system.with_params(**{xname: xv, yname: yv}) for xv, yv in block]
    outcomes = settle_lanes(ats, [y0] * len(ats), settings=settings, bs=bs, cs=cs)
    return [(o, outcome_regimes(at, o, settings=settings, record=bs.record) if regimes else ((), None, 0.0))
            for at, o in zip(ats, outcomes)]


def _seed_name(seed: Seed) -> str:
    return f"grazing {seed.surface}" if seed.surface else seed.kind


def stability_chart(system: System, *, x: tuple[str, float, float], y: tuple[str, float, float],
                    loci: Sequence[str] = ("fold", "pd", "ns"), y0=None, settings: Settings = Settings(),
                    chart: ChartSettings = ChartSettings(), locus: LocusSettings = CHART_LOCUS,
                    cs: ClassifySettings = ClassifySettings(), executor: Executor | None = None,
                    log: Callable[[str], None] | None = None) -> Chart:
    """The stability chart of ``system`` in the box ``x = (name, a, b)``, ``y = (name, c, d)``.

    Parameters
    ----------
    system : System
        A forced model; its other parameters stay as they are.
    x, y : (str, float, float)
        The two parameters and their ranges.
    loci : sequence of str
        The kinds drawn: ``fold``, ``pd`` (period doubling), ``ns`` (Neimark-Sacker), or their long names.
    y0 : array_like, optional
        The start of each region's sample simulation (rest by default).
    settings, chart, locus, cs
        Integration; seeds, regions and region starts; locus continuation; motion labels.
    executor : Executor, optional
        Where the region starts run.
    log : callable, optional
        Called with one line of text per step done (progress).

    Returns
    -------
    Chart

    Raises
    ------
    Interrupted
        Ctrl-C: ``partial`` holds the chart of the loci traced so far (no regions).

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/duffing.toml", backend="c")
    >>> c = stability_chart(s, x=("omega", 0.8, 2.2), y=("F", 0.2, 0.4), loci=["fold"],
    ...                     chart=ChartSettings(seeds=1, subharmonics=(), resolution=40))
    >>> [L.name for L in c.loci], [r.label for r in c.regions]
    (['fold (1T)', 'fold (1T)'], ['period-1', 'period-1', 'period-1'])
    """
    require_system(system)
    problems: list[str] = []
    check_types(problems, [("settings", settings, Settings), ("chart", chart, ChartSettings),
                           ("locus", locus, LocusSettings), ("cs", cs, ClassifySettings),
                           ("executor", executor, (Executor, None))])
    if not problems and chart.regimes:
        system.require_meshes("impact regime chart")
    if log is not None and not callable(log):
        problems.append(f"log must be a function of one line of text, not {log!r}")
    if isinstance(loci, str):
        loci = [k.strip() for k in loci.split(",")]
    try:
        kinds = kinds_of(list(loci))
    except SettingsError as err:
        problems += list(err.problems)
    except TypeError:
        problems.append(f"loci must be a sequence of locus kinds ({KIND_NAMES}), not {loci!r}")
    specs = []
    for spec, which in ((x, "x"), (y, "y")):
        if isinstance(spec, (str, bytes)) or not isinstance(spec, Sequence) or len(spec) != 3 or not isinstance(
                spec[0], str):
            problems.append(f"{which} must be (name, start, stop), not {spec!r}")
        elif not all(isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v) for v in spec[1:]):
            problems.append(f"{which}: the range must be two finite numbers, not {tuple(spec[1:])!r}")
        elif spec[1] == spec[2]:
            problems.append(f"{which}: the range must not be empty ({spec[1]} to {spec[2]})")
        else:
            specs.append((spec[0], float(spec[1]), float(spec[2])))
    settings_problems = len(problems)
    if len(specs) == 2:
        try:
            check_plane(system, Axis(*specs[0], 2), Axis(*specs[1], 2))
        except ParameterError as err:
            problems += list(err.problems)
    try:
        start_state(system, y0)
    except ParameterError as err:
        problems += [f"y0: {p}" for p in err.problems]
    if problems:   # all of them at once; ParameterError when they are all about parameter or state values
        raise (SettingsError if settings_problems else ParameterError)(problems)
    x, y = specs
    xname, yname = x[0], y[0]
    xlo, xhi = sorted(map(float, x[1:]))
    ylo, yhi = sorted(map(float, y[1:]))
    box = {xname: (xlo, xhi), yname: (ylo, yhi)}
    say = log or (lambda text: None)
    seeds: list[Seed] = []
    traced: list[ChartLocus] = []
    empty = np.full((chart.resolution, chart.resolution), -1, dtype=int)

    def partial() -> Chart:
        return Chart((xname, float(x[1]), float(x[2])), (yname, float(y[1]), float(y[2])), tuple(traced), (),
                     tuple(seeds), empty, False)

    try:
        for yv in seed_values(ylo, yhi, chart.seeds):
            found = seeds_of(system, xname, xlo, xhi, yname, yv, kinds, chart, settings)
            say(f"resonance curve at {yname} = {yv:.6g}: {len(found)} seed(s) "
                + ", ".join(f"{_seed_name(s)} ({s.multiple}T) at {s.x:.6g}" for s in found if s.kind != "none"))
            touched: list[tuple[Seed, int]] = []   # this curve's grazing seeds traced and their locus
            for seed in found:
                if seed.kind == "none":
                    seeds.append(seed)
                    continue
                with_ = next((k for t, k in touched if seed.kind == "grazing" and t.multiple == seed.multiple
                              and abs(t.x - seed.x) <= chart.same_tol * (1 + abs(seed.x))), None)
                if with_ is not None:   # several surfaces touched at one orbit (symmetric meshes): one locus drawn
                    seeds.append(replace(seed, locus=with_, note=f"grazes at the point of locus {with_}, its orbit "
                                                                 "touching several surfaces at once: not traced again"))
                    continue
                same = [L for L in traced if (L.kind, L.multiple, L.surface) == (seed.kind, seed.multiple, seed.surface)]
                sx = corrected_x(system, seed, (xname, yname), settings) if same else seed.x
                on = next((L for L in same if on_locus(system, L, (xname, yname), seed, settings, chart.same_tol, sx)),
                          None)
                if on is not None:
                    seeds.append(replace(seed, locus=on.id, note=f"on locus {on.id}, already traced"))
                    touched.append((seed, on.id))
                    continue
                try:
                    points, ends = trace(system, seed, xname, yname, box, settings, locus)
                except Interrupted:
                    raise
                except GearsymError as err:
                    seeds.append(replace(seed, note=f"not continued: {err}"))
                    say(f"  {_seed_name(seed)} ({seed.multiple}T) at {xname} = {seed.x:.6g}: not continued ({err})")
                    continue
                same_as = duplicate(system, traced, seed, points, (xname, yname), settings, chart.same_tol)
                if same_as is not None:   # the continuation from this seed ran onto a locus already traced
                    seeds.append(replace(seed, locus=same_as.id, note=f"continued onto locus {same_as.id}, already "
                                                                       "traced"))
                    continue
                L = ChartLocus(len(traced), seed.kind, seed.multiple, tuple(points), ends, seed.surface)
                traced.append(L)
                seeds.append(replace(seed, locus=L.id, note=f"traced as locus {L.id}"))
                if seed.kind == "grazing":
                    touched.append((seed, L.id))
                marks = ", ".join(f"{p.label} at ({p.x:.6g}, {p.y:.6g})" for p in L.codim2)
                say(f"  locus {L.id}: {L.name}, {len(points)} points; ends: {ends[0]}; {ends[1]}"
                    + (f"; {marks}" if marks else ""))
        region_map, samples = regions_of(traced, ((xlo, xhi), (ylo, yhi)), resolution=chart.resolution,
                                         min_region=chart.min_region)
        say(f"{len(samples)} region(s); labelling one start in each")
        executor = executor or Executor()
        shared = (system, xname, yname, y0, settings, chart.basin(), cs, chart.regimes)
        regions = []
        probes = probe_cells(region_map, ((xlo, xhi), (ylo, yhi)), chart.regime_probes if chart.regimes else 0)
        starts = [s[:2] for s in samples] + [q[1:] for q in probes]
        if uses_lanes(system):   # blocks of starts per task, in lanes
            outcomes = [o for block in executor.map(_region_block, task_blocks(starts, executor.workers),
                                                    shared=shared) for o in block]
        else:
            outcomes = list(executor.map(_region_task, starts, shared=shared))
        found: dict[int, list] = {}
        for (rid, px, py), (_, (regimes, _, _)) in zip(probes, outcomes[len(samples):]):
            found.setdefault(rid, []).append((float(px), float(py), regimes))
        for rid, ((o, (regimes, start, span)), (xv, yv, cells)) in enumerate(zip(outcomes, samples)):
            regions.append(Region(rid, float(xv), float(yv), o.label, o.period, o.reason, cells, o.stable, regimes,
                                  start, span, tuple(found.get(rid, ()))))
            say(f"  region {rid} at {xname} = {xv:.6g}, {yname} = {yv:.6g}: {o.label}"
                + (f"; {regime_text(system.mesh_names, regimes)}" if regimes else "")
                + probe_note(regimes, found.get(rid, ())))
    except (KeyboardInterrupt, Interrupted):
        raise Interrupted(f"interrupted: {len(traced)} loci traced", partial=partial()) from None
    return Chart((xname, float(x[1]), float(x[2])), (yname, float(y[1]), float(y[2])), tuple(traced),
                 tuple(regions), tuple(seeds), region_map, True, system.mesh_names if chart.regimes else ())


__all__ = ["ALIASES", "Chart", "ChartLocus", "ChartSettings", "Region", "Seed", "kinds_of", "regions_of",
           "seed_values", "stability_chart"]
