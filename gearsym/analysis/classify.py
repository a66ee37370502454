"""Motion labels: period-n from the Poincaré points, quasi-periodic, chaotic, divergent, failed.

The rules (docs/chaos.md maps each label to the papers' words):

* ``period-n``: the smallest ``n <= max_period`` with
  ``|P[k+n] - P[k]| <= period_tol (1 + max |P|)`` for every recorded
  stroboscopic point ``P[k]`` (max norm). It needs at least ``2n`` points,
  so that every point is compared at least once with the next repeat.
* ``chaotic``: no period, and the largest Lyapunov exponent is positive
  beyond its error: ``lambda1 > sigmas * error``.
* ``quasi-periodic``: no period, ``|lambda1| <= sigmas * error`` (a zero
  exponent: motion on a torus), and the points neither close in on a
  period-n orbit nor sit within ``near_tol`` of one.
* ``unresolved``: no period up to ``max_period``, and either ``lambda1 < 0``
  beyond its error (a longer period, or a transient not yet over), or the
  points still close in on a period-n orbit, or they repeat every ``n``
  periods to within ``near_tol`` of the attractor's size but not to
  ``period_tol``: slow convergence next to a bifurcation, where a multiplier
  is close to the unit circle.
* ``divergent``: the state grew past the bound, or left the finite numbers.
* ``failed``: the integration stopped for another reason (sliding,
  chattering, ...), given with the label.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from numbers import Real

import numpy as np

from gearsym.engine.settings import check_fields, check_types
from gearsym.errors import SettingsError

LABELS = ("period-n", "quasi-periodic", "chaotic", "unresolved", "divergent", "failed")
FAILURES = ("divergent", "failed")
"""The labels of a point with no motion to measure (a run that diverged or failed)."""


def label_period(text: object, *, max_period: int | None = None) -> int | None:
    """The period ``n`` of the motion label ``text`` (0 for a label without one), or ``None`` if it is no label.

    A table read back (a resumed map, a cached reproduction) keeps only the
    labels this module can give: ``period-n`` with ``1 <= n <= max_period``
    (written as :func:`classify` writes it, no sign, no leading zero) and
    the named ones.

    Examples
    --------
    >>> [label_period(t, max_period=4) for t in ("period-3", "chaotic", "period-5", "period-03", "Chaotic")]
    [3, 0, None, None, None]
    """
    if not isinstance(text, str):
        return None
    if text in LABELS[1:]:
        return 0
    digits = text[len("period-"):]
    if not text.startswith("period-") or not digits.isascii() or not digits.isdigit() or digits.startswith("0"):
        return None
    n = int(digits) if len(digits) <= 9 else None
    if n is None or (max_period is not None and n > max_period):
        return None
    return n


@dataclass(frozen=True)
class ClassifySettings:
    """Tolerances of the motion labels (validated).

    Attributes
    ----------
    period_tol : float
        Relative tolerance of a repeat of the Poincaré points.
    max_period : int
        Largest period ``n`` looked for.
    sigmas : float
        How many standard errors ``lambda1`` must be from zero to count as
        positive (chaotic) or negative (unresolved).
    near_tol : float
        A motion with no exponent away from zero whose points repeat every
        ``n`` periods to within this fraction of the attractor's size is
        ``unresolved`` (nearly period-n), not quasi-periodic.

    Examples
    --------
    >>> ClassifySettings().max_period
    16
    """

    period_tol: float = 1e-6
    max_period: int = 16
    sigmas: float = 3.0
    near_tol: float = 0.05

    def __post_init__(self) -> None:
        problems: list[str] = []
        check_fields(problems, {f.name: getattr(self, f.name) for f in fields(self)}, {
            "period_tol": ("positive", 1.0), "max_period": ("whole", 1, 10**4), "sigmas": ("positive",),
            "near_tol": ("positive", 1.0)})
        if problems:
            raise SettingsError(problems)


@dataclass(frozen=True)
class Motion:
    """A motion label: ``label`` (``period-3``, ``chaotic``, ...), the period ``n`` (0 if none) and why."""

    label: str
    period: int = 0
    reason: str = ""


def detect_period(points, *, tol: float = 1e-6, max_period: int = 16) -> int:
    """The smallest period ``n`` of a sequence of Poincaré points, or 0 if none up to ``max_period``.

    Examples
    --------
    >>> detect_period([[1.0, 0.0], [2.0, 0.5]] * 8)
    2
    >>> detect_period([[k, 0.0] for k in range(16)])
    0
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or len(P) < 2 or not np.all(np.isfinite(P)):
        return 0
    scale = tol * (1.0 + float(np.max(np.abs(P))))
    for n in range(1, min(max_period, len(P) // 2) + 1):
        if float(np.max(np.abs(P[n:] - P[:-n]))) <= scale:
            return n
    return 0


def converging(points, *, max_period: int = 16) -> int:
    """The period ``n`` whose repeat distances ``|P[k+n] - P[k]|`` still shrink (last third below half the first), or 0.

    Examples
    --------
    >>> converging([[0.5 ** k * (-1) ** k, 0.0] for k in range(24)])
    1
    >>> converging([[np.cos(k), np.sin(k)] for k in range(24)])
    0
    """
    P = np.asarray(points, dtype=float)
    for n in range(1, min(max_period, len(P) // 4) + 1):
        d = np.max(np.abs(P[n:] - P[:-n]), axis=1)
        third = max(1, len(d) // 3)
        if np.mean(d[-third:]) < 0.5 * np.mean(d[:third]):
            return n
    return 0


def nearly_periodic(points, *, tol: float = 0.05, max_period: int = 16) -> int:
    """The smallest ``n`` with ``|P[k+n] - P[k]| <= tol * (size of the point set)`` for every ``k``, or 0.

    Examples
    --------
    >>> nearly_periodic([[1.0 + 0.001 * (-1) ** k, 0.0] if k % 2 else [-1.0, 0.0] for k in range(16)])
    2
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or len(P) < 2:
        return 0
    size = float(np.max(np.ptp(P, axis=0)))
    for n in range(1, min(max_period, len(P) // 2) + 1):
        if float(np.max(np.abs(P[n:] - P[:-n]))) <= tol * size:
            return n
    return 0


def classify(points, *, lambda1: float | None = None, error: float | None = None,
             cs: ClassifySettings = ClassifySettings()) -> Motion:
    """The label of a motion from its stroboscopic points and, if not periodic, its largest exponent.

    Examples
    --------
    >>> classify([[0.3, 0.1]] * 8).label
    'period-1'
    >>> classify([[k, 0.0] for k in range(8)], lambda1=0.05, error=0.001).label
    'chaotic'
    """
    from gearsym.engine.arguments import real_array

    problems: list[str] = []
    check_types(problems, [("cs", cs, ClassifySettings)])
    for name, value in (("lambda1", lambda1), ("error", error)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, Real)):
            problems.append(f"{name} must be a number or None, not {value!r}")
    if problems:
        raise SettingsError(problems)
    points = real_array("points (one row per Poincaré point)", points, ndim=(2,), finite=False)
    n = detect_period(points, tol=cs.period_tol, max_period=cs.max_period)
    if n:
        return Motion(f"period-{n}", n, f"the Poincaré points repeat every {n} to {cs.period_tol:g} (relative)")
    if lambda1 is None or error is None or not np.isfinite(lambda1):
        return Motion("unresolved", 0, f"no period up to {cs.max_period} and no Lyapunov exponent to judge by")
    margin = cs.sigmas * error
    text = f"lambda1 = {lambda1:.4g} +- {error:.2g} per unit time"
    if lambda1 > margin:
        return Motion("chaotic", 0, f"no period up to {cs.max_period}; {text} > 0")
    if lambda1 >= -margin:
        closing = converging(points, max_period=cs.max_period)
        near = nearly_periodic(points, tol=cs.near_tol, max_period=cs.max_period)
        if near and not closing:
            return Motion("unresolved", 0, f"no period up to {cs.max_period} to {cs.period_tol:g}, but the points "
                                           f"repeat every {near} to within {cs.near_tol:g} of the attractor's size "
                                           f"({text}): nearly period-{near}, next to a bifurcation")
        if closing:
            return Motion("unresolved", 0, f"no period up to {cs.max_period} to {cs.period_tol:g} yet, but the points "
                                           f"still close in on a period-{closing} orbit ({text}): a multiplier near "
                                           "the unit circle, next to a bifurcation")
        return Motion("quasi-periodic", 0, f"no period up to {cs.max_period}; {text}, zero within {cs.sigmas:g} errors")
    return Motion("unresolved", 0, f"no period up to {cs.max_period}; {text} < 0: a longer period, or a transient "
                                   "not yet over")


__all__ = ["ClassifySettings", "LABELS", "Motion", "classify", "converging", "detect_period", "label_period",
           "nearly_periodic"]
