"""The frozen values of a reproduction: jobs, figure recipes, stated numbers, findings and verdicts.

A :class:`Job` is one computation (a resonance curve, a bifurcation diagram,
a Poincaré map, a time series or a spectrum map) with every setting that
changes its result; its :meth:`Job.key` hashes them, so a table computed once
is found again. A :class:`Figure` is a paper's figure: what it shows (in our
words) and the jobs of its quick and full grids. A :class:`Statement` is one
number in a paper's text with the measure that computes ours from the jobs'
tables and a tolerance; :func:`judge` turns the two into a :class:`Verdict`.
A :class:`Finding` is a qualitative claim judged from several results.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from gearsym._version import __version__

MATCH, CLOSE, NO_MATCH, NOT_COMPUTED = "match", "close", "no match", "not computed"
VERDICTS = (MATCH, CLOSE, NO_MATCH, NOT_COMPUTED)
GRIDS = ("quick", "full")
KINDS = ("resonance", "bifurcation", "strobe", "poincare", "timeseries", "spectra")

# Motion labels that are "no period": the papers' "unstable", "chaotic" and "unstable, even chaotic".
NONPERIODIC = frozenset({"chaotic", "quasi-periodic", "unresolved"})


@dataclass(frozen=True)
class Job:
    """One computation and every setting that changes its result.

    Attributes
    ----------
    id : str
        A short name, unique within a paper (``"neither_resonance"``); file names start with it.
    kind : str
        One of :data:`KINDS`. ``strobe`` is a bifurcation diagram from one continuous simulation per point
        (absolute time), for excitations whose period is not the mesh period (see runner.py).
    model : str
        A built-in model name.
    options : tuple of (str, str)
        Convention options (``--option``).
    params : tuple of (str, float)
        Parameters set on the compiled system.
    settings : tuple of (str, object)
        What the kind needs: range, step, sweep, transient, ... (see :mod:`gearsym.reproduce.runner`).
    """

    id: str
    kind: str
    model: str
    options: tuple[tuple[str, str], ...] = ()
    params: tuple[tuple[str, float], ...] = ()
    settings: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"job {self.id}: kind {self.kind!r} is not one of {', '.join(KINDS)}")

    def get(self, name: str, default: Any = None) -> Any:
        """One of :attr:`settings`."""
        return dict(self.settings).get(name, default)

    def recipe(self) -> dict[str, Any]:
        """Everything that changes the result (not the id), as plain data."""
        return {"kind": self.kind, "model": self.model, "options": dict(self.options),
                "params": dict(self.params), "settings": dict(self.settings), "gearsym": __version__}

    def key(self) -> str:
        """A hash of :meth:`recipe`: the same key means the same computation.

        Examples
        --------
        >>> a = Job("a", "resonance", "neither_shaft", settings=(("start", 0.5),))
        >>> b = Job("b", "resonance", "neither_shaft", settings=(("start", 0.5),))
        >>> a.key() == b.key(), a.key() == Job("a", "resonance", "one_shaft").key()
        (True, False)
        """
        text = json.dumps(self.recipe(), sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def stem(self) -> str:
        """File name stem of its outputs: ``<id>-<key>``."""
        return f"{self.id}-{self.key()}"

    def command_options(self) -> str:
        """The options and parameters in words, for captions."""
        parts = [f"{k}={v}" for k, v in self.options] + [f"{k}={v:g}" for k, v in self.params]
        return ", ".join(parts) or "the model's defaults"


@dataclass(frozen=True)
class Figure:
    """A paper's figure and how we redo it.

    Attributes
    ----------
    paper : str
        The paper's key (``"aihara2022"``).
    number : int
        The paper's figure number (``--figure N``).
    title : str
        Short title.
    shows : str
        What the paper's figure shows, in our own words.
    computes : str
        What we compute for it.
    quick, full : tuple of Job
        The jobs on the quick and the full grid.
    draw : str
        How the figure is drawn: ``"each"`` (one image per job, the job's own figure),
        ``"family"`` (resonance curves overlaid), ``"intervals"`` (Fig. 12 of Huang) or ``"spectra"``.
    uses : tuple of int
        Other figures whose jobs this one draws from (its own jobs may then be empty).
    """

    paper: str
    number: int
    title: str
    shows: str
    computes: str
    quick: tuple[Job, ...] = ()
    full: tuple[Job, ...] = ()
    draw: str = "each"
    uses: tuple[int, ...] = ()

    def jobs(self, grid: str) -> tuple[Job, ...]:
        if grid not in GRIDS:
            raise ValueError(f"grid {grid!r} is not one of {', '.join(GRIDS)}")
        return self.quick if grid == "quick" else self.full


@dataclass(frozen=True)
class Verdict:
    """``label`` is one of :data:`VERDICTS`; ``reason`` says why in a few words."""

    label: str
    reason: str = ""

    def __post_init__(self) -> None:
        if self.label not in VERDICTS:
            raise ValueError(f"verdict {self.label!r} is not one of {', '.join(VERDICTS)}")


@dataclass(frozen=True)
class Ours:
    """Our value of a statement: a number, an interval ``(lo, hi)``, a label, or ``None`` (not found), with a note."""

    value: Any
    note: str = ""


Measure = Callable[[dict], Ours]
"""A measure maps the loaded results (job id -> result) to :class:`Ours`."""


@dataclass(frozen=True)
class Statement:
    """One number in a paper's text.

    Attributes
    ----------
    id : str
        Unique within the paper (``"A4.1-main-unstable"``).
    paper : str
    where : str
        Where in the text (section and figure).
    claim : str
        The claim, quoted in short.
    value : str or tuple of str
        The paper's value as printed (``"1.06"``; an interval ``("1.06", "1.415")``; or a label
        such as ``"period-2"``, ``"chaotic"``, ``"nonperiodic"``, ``"decreasing"``).
    measure : Measure
        Computes ours from the results.
    how : str
        How we compute ours, in words.
    tol : float
        Tolerance of "close": absolute for numbers and interval ends, unless ``relative``.
    relative : bool
        ``tol`` is relative to the paper's value.
    jobs : tuple of str
        The job ids the measure reads (for "not computed" and for the report's links).
    """

    id: str
    paper: str
    where: str
    claim: str
    value: Any
    measure: Measure = field(repr=False, compare=False)
    how: str = ""
    tol: float = 0.02
    relative: bool = False
    jobs: tuple[str, ...] = ()


@dataclass(frozen=True)
class Finding:
    """A qualitative finding of a paper, judged from our figures.

    ``judge`` maps the loaded results to ``(verdict label, text)``; ``figures``
    lists the paper's figure numbers whose redone versions support it.
    """

    id: str
    paper: str
    claim: str
    figures: tuple[int, ...]
    judge: Callable[[dict], tuple[str, str]] = field(repr=False, compare=False)
    jobs: tuple[str, ...] = ()


# --- verdicts --------------------------------------------------------------------------------------

def resolution(printed: str) -> float:
    """Half a unit in the last printed digit: the rounding of a printed number.

    Examples
    --------
    >>> resolution("1.06"), resolution("0.0227"), resolution("3")
    (0.005, 5e-05, 0.5)
    """
    text = printed.strip().lower()
    mantissa, _, exponent = text.partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 0.5 * 10.0 ** (-decimals) * 10.0 ** (int(exponent) if exponent else 0)


def _is_number(text: Any) -> bool:
    try:
        return math.isfinite(float(text))
    except (TypeError, ValueError):
        return False


def _judge_number(printed: str, ours: Any, tol: float, relative: bool) -> tuple[int, str]:
    paper = float(printed)
    try:
        value = float(ours)
    except (TypeError, ValueError):
        return 2, f"ours is {ours!r}, not a number"
    if not math.isfinite(value):
        return 2, "ours is not finite"
    off = abs(value - paper)
    allowed = tol * abs(paper) if relative else tol
    if off <= resolution(printed) + 1e-12 * max(1.0, abs(paper)):
        return 0, f"within the paper's rounding ({resolution(printed):g})"
    if off <= allowed:
        return 1, f"off by {off:.3g}, within {allowed:.3g}"
    return 2, f"off by {off:.3g}, more than {allowed:.3g}"


def labels_agree(paper: str, ours: str) -> int:
    """0 if the labels are the same, 1 if both are "no period" (:data:`NONPERIODIC`), else 2.

    The paper's ``"nonperiodic"`` (Huang's "unstable or chaotic") matches any label of :data:`NONPERIODIC`.

    Examples
    --------
    >>> labels_agree("period-2", "period-2"), labels_agree("chaotic", "unresolved"), labels_agree("period-1", "chaotic")
    (0, 1, 2)
    >>> labels_agree("nonperiodic", "quasi-periodic")
    0
    """
    if paper == ours:
        return 0
    if paper == "nonperiodic" and ours in NONPERIODIC:
        return 0
    if paper in NONPERIODIC and ours in NONPERIODIC:
        return 1
    return 2


def judge(statement_value: Any, ours: Ours | None, *, tol: float, relative: bool = False) -> Verdict:
    """The verdict of ``ours`` against the paper's printed value.

    * a number: **match** within the paper's own rounding (:func:`resolution`), **close** within ``tol``
      (relative to the paper's value if ``relative``), else **no match**;
    * an interval ``(lo, hi)``: each end judged so; the verdict is the worse of the two;
    * a label: **match** if equal (see :func:`labels_agree`), **close** if both are "no period",
      else **no match**;
    * ours ``None``: **no match** if a note says why it was not found, **not computed** without results.

    Examples
    --------
    >>> judge("1.06", Ours(1.062), tol=0.02).label, judge("1.06", Ours(1.075), tol=0.02).label
    ('match', 'close')
    >>> judge(("1.06", "1.415"), Ours((0.818, 1.4006)), tol=0.02).label
    'no match'
    >>> judge("chaotic", Ours("unresolved"), tol=0).label
    'close'
    """
    if ours is None:
        return Verdict(NOT_COMPUTED, "the results it needs were not computed")
    if ours.value is None:
        return Verdict(NO_MATCH, ours.note or "not found in our results")
    if isinstance(statement_value, tuple):
        if not (isinstance(ours.value, tuple) and len(ours.value) == 2):
            return Verdict(NO_MATCH, f"ours is {ours.value!r}, not an interval")
        grades = [_judge_number(p, o, tol, relative) for p, o in zip(statement_value, ours.value)]
        worst = max(g for g, _ in grades)
        reason = "; ".join(f"{end}: {why}" for end, (_, why) in zip(("lower", "upper"), grades))
        return Verdict((MATCH, CLOSE, NO_MATCH)[worst], reason)
    if _is_number(statement_value):
        grade, why = _judge_number(statement_value, ours.value, tol, relative)
        return Verdict((MATCH, CLOSE, NO_MATCH)[grade], why)
    grade = labels_agree(str(statement_value), str(ours.value))
    return Verdict((MATCH, CLOSE, NO_MATCH)[grade], {0: "the same", 1: "both without a period",
                                                     2: "different"}[grade])


def shown(value: Any) -> str:
    """A paper's or our value as table text: ``1.06``, ``1.06–1.415``, a label.

    Examples
    --------
    >>> shown(("1.06", "1.415")), shown((0.81803, 1.40059)), shown(0.0306123), shown(None)
    ('1.06–1.415', '0.818–1.4006', '0.03061', '—')
    """
    if value is None:
        return "—"
    if isinstance(value, tuple) and len(value) == 2:
        return f"{shown(value[0])}–{shown(value[1])}"
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        return f"{value:.5g}" if abs(value) >= 1 or value == 0 else f"{value:.4g}"
    return str(value)


@dataclass(frozen=True)
class Paper:
    """One paper: its figures, its statement table and its findings."""

    key: str
    citation: str
    summary: str
    figures: tuple[Figure, ...]
    statements: tuple[Statement, ...]
    findings: tuple[Finding, ...]
    conventions: str
    notes: str = ""

    def figure(self, number: int) -> Figure:
        for f in self.figures:
            if f.number == number:
                return f
        raise KeyError(number)

    def jobs(self, grid: str, figures: tuple[int, ...] | None = None) -> dict[str, Job]:
        """Every job of the grid (of the figures listed, and the figures they use), by id."""
        wanted = {f.number for f in self.figures} if figures is None else set(figures)
        for f in self.figures:
            if f.number in wanted:
                wanted |= set(f.uses)
        out: dict[str, Job] = {}
        for f in self.figures:
            if f.number in wanted:
                for job in f.jobs(grid):
                    out[job.id] = job
        return out
