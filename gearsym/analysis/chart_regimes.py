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
    if outcome.label in ("divergent", "failed") or period is None or not np.all(np.isfinite(outcome.end_state)):
        return (), None, 0.0
    if outcome.shooting_state is not None and outcome.period:
        start, span = outcome.shooting_state, outcome.period * period
    else:   # chaos, a torus or an orbit not shot: the recorded span after the transient (whole forcing periods)
        start, span = outcome.end_state, record * period
    try:
        return run_quantities(system, start, 0.0, span, settings=settings).regimes, np.array(start), float(span)
    except IntegrationError:
        return (), None, 0.0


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


__all__ = ["outcome_regimes", "regime_text", "worst_regime"]
