"""A stability chart's seeds and loci (steps 1 and 2 of :mod:`gearsym.analysis.chart`).

The seeds are the fold, period-doubling, Neimark-Sacker and grazing points of
resonance curves in ``x`` at a few values of ``y``; each is corrected onto its
own locus, tested against the loci traced already, and continued both ways in
``(x, y)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
from gearsym.analysis.loci import LocusPoint, LocusSettings, continue_locus, locus_point
from gearsym.compile.system import System
from gearsym.engine.settings import Settings
from gearsym.errors import GearsymError, Interrupted

if TYPE_CHECKING:
    from gearsym.analysis.chart import ChartLocus, ChartSettings


@dataclass(frozen=True)
class Seed:
    """A bifurcation (or grazing) point of a seeding resonance curve and what became of it (``note``).

    ``surface`` is the switching surface a grazing seed touches (empty for the other kinds).
    """

    kind: str
    multiple: int
    x: float
    y: float
    state: np.ndarray = field(repr=False)
    locus: int | None = None
    note: str = ""
    surface: str = ""



def _shows(kind: str, multipliers: np.ndarray, tol: float) -> bool:
    mu = np.asarray(multipliers)
    if kind == "fold":
        return bool(np.min(np.abs(mu - 1)) < tol)
    if kind == "period-doubling":
        return bool(np.min(np.abs(mu + 1)) < tol)
    pair = [z for z in mu if abs(z.imag) > 1e-8]
    return bool(pair) and min(abs(abs(z) - 1) for z in pair) < max(10 * tol, 0.05)


def seeds_of(system: System, xname: str, lo: float, hi: float, yname: str, yv: float, kinds, cs: ChartSettings,
              settings: Settings) -> list[Seed]:
    at = system.with_params(**{yname: yv})
    cont = ContinuationSettings(subharmonics=cs.subharmonics, grazing="grazing" in kinds)
    try:
        branches = resonance_curve(at, param=xname, start=lo, stop=hi, settings=settings, cont=cont)
    except Interrupted:
        raise
    except GearsymError as err:
        return [Seed("none", 1, math.nan, yv, np.empty(0), None, f"the resonance curve failed: {err}")]
    seeds = []
    for br in branches:
        for p in br.points:
            if p.label in kinds and _shows(p.label, p.multipliers, cs.multiplier_tol):
                seeds.append(Seed(p.label, br.multiple, p.value, yv, p.state))
            elif p.label.startswith("grazing ") and "grazing" in kinds:   # "grazing <surface>"
                seeds.append(Seed("grazing", br.multiple, p.value, yv, p.state, surface=p.label.split(" ", 1)[1]))
    return seeds


def _corrected(system: System, kind: str, multiple: int, names: tuple[str, str], start: tuple[float, float],
               state, settings: Settings, surface: str = "") -> float | None:
    """The ``x`` of the locus point corrected from ``start`` at its ``y``, or ``None`` when the correction fails."""
    try:
        P = locus_point(system, kind=kind, x=names[0], y=names[1], start=start, state=state, multiple=multiple,
                        settings=settings, surface=surface or None)
    except Interrupted:
        raise
    except GearsymError:
        return None
    return float(P.x)


def corrected_x(system: System, seed: Seed, names: tuple[str, str], settings: Settings) -> float:
    """The seed's ``x`` corrected onto its own locus at its ``y`` (a resonance curve locates a bifurcation
    less tightly than the locus equations do); the seed's own ``x`` when the correction fails."""
    x = _corrected(system, seed.kind, seed.multiple, names, (seed.x, seed.y), seed.state, settings, seed.surface)
    return x if x is not None and abs(x - seed.x) <= 0.01 * (1 + abs(seed.x)) else seed.x


def on_locus(system: System, L: ChartLocus, names: tuple[str, str], seed: Seed, settings: Settings, tol: float,
        seed_x: float | None = None) -> bool:
    """Whether ``seed`` lies on ``L``: the locus read at the seed's ``y``, each crossing corrected onto it and
    compared with ``seed_x`` (the seed corrected onto its own locus; ``seed.x`` if not given)."""
    if L.kind != seed.kind or L.multiple != seed.multiple or L.surface != seed.surface:
        return False
    sx = seed.x if seed_x is None else seed_x
    for a, b in zip(L.points, L.points[1:]):
        if (a.y - seed.y) * (b.y - seed.y) > 0 or a.y == b.y:
            continue
        w = (seed.y - a.y) / (b.y - a.y)
        guess = a.x + w * (b.x - a.x)
        if abs(guess - sx) > 0.05 * (1 + abs(sx)):
            continue
        x = _corrected(system, L.kind, L.multiple, names, (guess, seed.y), a.state + w * (b.state - a.state),
                       settings, L.surface)
        if x is not None and abs(x - sx) <= tol * (1 + abs(sx)):
            return True
    return False


def duplicate(system: System, traced: Sequence[ChartLocus], seed: Seed, points: Sequence[LocusPoint],
               names: tuple[str, str], settings: Settings, tol: float) -> ChartLocus | None:
    """The traced locus that a newly continued one runs along, if any: its middle point (an exact locus
    point, so no seed correction is needed) is tested against each traced locus of its kind and period."""
    if len(points) < 3:
        return None
    mid = points[len(points) // 2]
    probe = Seed(seed.kind, seed.multiple, float(mid.x), float(mid.y), mid.state, surface=seed.surface)
    return next((L for L in traced if on_locus(system, L, names, probe, settings, tol)), None)


def trace(system: System, seed: Seed, xname: str, yname: str, box, settings: Settings,
           ls: LocusSettings) -> tuple[list[LocusPoint], tuple[str, str]]:
    kwargs = dict(kind=seed.kind, x=xname, y=yname, start=(seed.x, seed.y), state=seed.state, multiple=seed.multiple,
                  bounds=box, settings=settings, locus=ls, surface=seed.surface or None)
    down = continue_locus(system, direction=-1.0, **kwargs)
    up = continue_locus(system, direction=1.0, **kwargs)
    return down.points[::-1] + up.points[1:], (str(down.end), str(up.end))


__all__ = ["Seed"]
