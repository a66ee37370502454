"""Impact-regime charts: a chart's regions labelled by the impact regime of every mesh.

A region of a stability chart (:func:`gearsym.analysis.chart.stability_chart`)
is labelled by the motion that its sample start settles to
(:func:`gearsym.analysis.basins.settle`). With
``ChartSettings(regimes=True)`` that motion is also measured per mesh
(:func:`gearsym.analysis.gear_quantities.run_quantities`): over one period
of the orbit shot from the end state when the motion is periodic, else over
the ``record`` forcing periods after the transient. Each mesh gets its regime,
``no-impact``, ``single-sided`` or ``double-sided``, from the contact states
that run visits (the event log's located crossings). The boundaries between
impact regimes are grazing loci (``loci`` containing ``grazing``), and the jumps
of a resonance are fold loci.

The engine never imports sympy; neither does this module.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gearsym.analysis.classify import FAILURES
from gearsym.analysis.gear_quantities import REGIMES, run_quantities
from gearsym.compile.system import System
from gearsym.engine.settings import Settings
from gearsym.errors import IntegrationError


def outcome_regimes(system: System, outcome, *, settings: Settings = Settings(),
                    record: int = 32) -> tuple[tuple[str, ...], np.ndarray | None, float]:
    """The impact regime of each mesh of the motion that :func:`~gearsym.analysis.basins.settle` found.

    Parameters
    ----------
    system : System
        The gear train at the region's parameters.
    outcome : gearsym.analysis.basins.Outcome
        Where the start went.
    settings : Settings
    record : int
        Forcing periods measured when the motion is not a shot periodic orbit.

    Returns
    -------
    (tuple of str, ndarray or None, float)
        One regime per mesh (``system.mesh_names``), the start (at time 0) and the length (model time) of the
        run they were measured on; ``((), None, 0.0)`` for a start that diverged or failed, or whose run could
        not be measured.
    """
    period = system.forcing_period
    if outcome.label in FAILURES or period is None or not np.all(np.isfinite(outcome.end_state)):
        return (), None, 0.0
    if outcome.shooting_state is not None and outcome.period:
        start, span = outcome.shooting_state, outcome.period * period
    else:   # chaos, a torus or an orbit not shot: the recorded span after the transient (whole forcing periods)
        start, span = outcome.end_state, record * period
    try:
        return run_quantities(system, start, 0.0, span, settings=settings).regimes, np.array(start), float(span)
    except IntegrationError:
        return (), None, 0.0


def probe_cells(region_map: np.ndarray, box, count: int) -> list[tuple[int, float, float]]:
    """``(region id, x, y)`` of the cells of a ``count`` x ``count`` lattice over the box that lie in a region
    (walls and slivers, id -1, are left out); ``[]`` for ``count = 0``.

    Examples
    --------
    >>> probe_cells(np.array([[0, 0], [1, -1]]), ((0.0, 2.0), (0.0, 2.0)), 2)
    [(0, 0.5, 0.5), (0, 1.5, 0.5), (1, 0.5, 1.5)]
    """
    if not count:
        return []
    ny, nx = region_map.shape
    (x0, x1), (y0, y1) = box
    out = []
    for j in range(count):
        iy = min(ny - 1, int((j + 0.5) * ny / count))
        for i in range(count):
            ix = min(nx - 1, int((i + 0.5) * nx / count))
            rid = int(region_map[iy, ix])
            if rid >= 0:
                out.append((rid, x0 + (ix + 0.5) * (x1 - x0) / nx, y0 + (iy + 0.5) * (y1 - y0) / ny))
    return out


def probe_note(regimes: Sequence[str], probes) -> str:
    """``" (probes: ...)"`` when a region's lattice probes found other regimes than its own start, else ``""``."""
    other = [tuple(r) for _, _, r in probes if r and tuple(r) != tuple(regimes)]
    if not other:
        return ""
    counts = {worst_regime(r): 0 for r in other}
    for r in other:
        counts[worst_regime(r)] += 1
    return (f" (also {', '.join(f'{k} at {n}' for k, n in counts.items())} of its {len(probes)} probe(s): "
            "a boundary that is no locus)")


def regime_cells(chart) -> np.ndarray:
    """Each raster cell's strongest regime over the meshes, as an index into
    :data:`~gearsym.analysis.gear_quantities.REGIMES` (-1: a wall, a sliver or no regime): the regime of the
    nearest of its region's starts (its own and its lattice probes), in cell units."""
    ny, nx = chart.region_map.shape
    (x0, x1), (y0, y1) = sorted(chart.x[1:]), sorted(chart.y[1:])
    out = np.full((ny, nx), -1, dtype=int)
    jj, ii = np.mgrid[0:ny, 0:nx]
    for r in chart.regions:
        points = [(r.x, r.y, r.regimes)] + list(r.probes)
        points = [(px, py, reg) for px, py, reg in points if reg]
        mask = chart.region_map == r.id
        if not points or not mask.any():
            continue
        cx = np.array([(px - x0) / (x1 - x0) * nx - 0.5 for px, _, _ in points])
        cy = np.array([(py - y0) / (y1 - y0) * ny - 0.5 for _, py, _ in points])
        d = (ii[mask][:, None] - cx[None, :]) ** 2 + (jj[mask][:, None] - cy[None, :]) ** 2
        codes = np.array([REGIMES.index(worst_regime(reg)) for _, _, reg in points])
        out[mask] = codes[np.argmin(d, axis=1)]
    return out


def regime_text(meshes: Sequence[str], regimes: Sequence[str]) -> str:
    """The regimes of a region in a few words: the regime alone for one mesh, else the meshes of each regime.

    Examples
    --------
    >>> regime_text(["m"], ["single-sided"])
    'single-sided'
    >>> regime_text(["m1", "m2"], ["no-impact", "no-impact"])
    'no-impact (every mesh)'
    >>> regime_text(["m1", "m2", "m3"], ["single-sided", "no-impact", "single-sided"])
    'single-sided: m1, m3; no-impact: m2'
    """
    if not regimes:
        return ""
    if len(regimes) == 1:
        return regimes[0]
    if len(set(regimes)) == 1:
        return f"{regimes[0]} (every mesh)"
    groups: dict[str, list[str]] = {}
    for mesh, regime in zip(meshes, regimes):
        groups.setdefault(regime, []).append(mesh)
    return "; ".join(f"{regime}: {', '.join(names)}" for regime, names in groups.items())


def worst_regime(regimes: Sequence[str]) -> str:
    """The strongest regime over the meshes (double-sided over single-sided over no-impact), ``""`` for none.

    Examples
    --------
    >>> worst_regime(["no-impact", "double-sided", "single-sided"])
    'double-sided'
    """
    return max(regimes, key=REGIMES.index) if regimes else ""


__all__ = ["outcome_regimes", "probe_cells", "probe_note", "regime_cells", "regime_text", "worst_regime"]
