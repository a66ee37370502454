"""Validated run settings of the integrators.

A :class:`Settings` value is checked when it is made: an unknown method or
event mode, a step count that is not a whole number in range, or a tolerance
that is not a positive finite number raises :class:`~gearsym.errors.SettingsError`
listing every problem. Nothing falls back silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from numbers import Integral, Real

from gearsym.errors import SettingsError, TypeProblem
from gearsym.io.terminal import shown

METHODS = ("rk4", "dp45")
EVENT_MODES = ("locate", "paper")
MAX_STEPS = 2**24  # steps per forcing period; far above any useful value, well inside a C int
MIN_STEPS = 16     # fewer RK4 steps per period resolve no forced orbit, nor a crossing inside a step


def _problem(value, kind, text: str) -> str:
    """``text``, a :class:`~gearsym.errors.TypeProblem` if ``value`` is not of ``kind`` (a bool is no number)."""
    return TypeProblem(text) if isinstance(value, bool) or not isinstance(value, kind) else text


def _whole(problems: list[str], name: str, value, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, Integral) or not lo <= value <= hi:
        problems.append(_problem(value, Integral, f"{name} must be a whole number in [{lo}, {hi}], not {value!r}"))


def _finite(value) -> bool:
    """A real number (not a bool) whose double is finite: ``10**400`` is no step length."""
    if isinstance(value, bool) or not isinstance(value, Real):
        return False
    try:
        return math.isfinite(float(value))
    except (OverflowError, ValueError):
        return False


def _positive(problems: list[str], name: str, value, *, below: float = math.inf) -> None:
    if not _finite(value) or not (0 < value < below):
        bound = "" if below == math.inf else f" below {below:g}"
        problems.append(_problem(value, Real,
                                 f"{name} must be a positive finite number{bound}, not {shown(value, 40)}"))


def _choice(problems: list[str], name: str, value, choices: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in choices:
        problems.append(_problem(value, str, f"{name} = {shown(value, 40)} is not one of {', '.join(choices)}"))


def _flag(problems: list[str], name: str, value) -> None:
    if not isinstance(value, bool):
        problems.append(TypeProblem(f"{name} must be True or False, not {value!r}"))


@dataclass(frozen=True)
class Settings:
    """Run settings of an integration.

    Attributes
    ----------
    steps : int
        RK4 steps per forcing period (default 1024, the papers' value; at
        least 16, below which RK4 resolves no forced orbit). For ``dp45`` it
        sets only the recording grid and the event budget.
    events : {"locate", "paper"}
        ``locate``: find every switching crossing to 1e-12 in time, step to it
        exactly and switch the field there. ``paper``: the papers' method, a
        step in which a surface is crossed is redone as ten steps of a tenth,
        with the sides read again before each; no location, no saltation.
    saltation : bool
        Apply the saltation matrix at state-dependent switches (default on).
    method : {"rk4", "dp45"}
        Fixed-step RK4, or adaptive Dormand-Prince 5(4) with ``rtol``/``atol``
        and the same event location.
    rtol, atol : float
        Tolerances of ``dp45``.
    max_events_per_step : int
        Event budget: more crossings than this inside one grid step is
        chattering, and the integration stops with an ``IntegrationError``.
        The budget of a whole span is this times its number of grid steps.
    grazing_tol : float
        A crossing with ``|n.F| < grazing_tol * |n| |F|`` is counted as
        near-grazing in :attr:`Flow.grazing`.

    Examples
    --------
    >>> Settings(steps=512, events="paper").steps
    512
    >>> Settings(method="rk45")
    Traceback (most recent call last):
    ...
    gearsym.errors.SettingsError: method = 'rk45' is not one of rk4, dp45
    """

    steps: int = 1024
    events: str = "locate"
    saltation: bool = True
    method: str = "rk4"
    rtol: float = 1e-10
    atol: float = 1e-12
    max_events_per_step: int = 64
    grazing_tol: float = 1e-6

    def __post_init__(self) -> None:
        problems: list[str] = []
        _whole(problems, "steps", self.steps, MIN_STEPS, MAX_STEPS)
        _choice(problems, "events", self.events, EVENT_MODES)
        _flag(problems, "saltation", self.saltation)
        _choice(problems, "method", self.method, METHODS)
        _positive(problems, "rtol", self.rtol, below=1.0)
        _positive(problems, "atol", self.atol)
        _whole(problems, "max_events_per_step", self.max_events_per_step, 1, 10**6)
        _positive(problems, "grazing_tol", self.grazing_tol, below=1.0)
        if not problems and self.method == "dp45" and self.events == "paper":
            problems.append("events = 'paper' is a fixed-step method; use it with method = 'rk4'")
        if problems:
            raise SettingsError(problems)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _nonnegative(problems: list[str], name: str, value) -> None:
    if not _finite(value) or not 0 <= value:
        problems.append(_problem(value, Real, f"{name} must be a finite number >= 0, not {shown(value, 40)}"))


def check_types(problems: list[str], values) -> None:
    """Append a problem for each ``(name, value, kind)`` whose value is not a ``kind``; a ``kind`` given as
    ``(kind, None)`` also allows ``None``. Shared by the analyses' keyword checks.

    Examples
    --------
    >>> problems = []
    >>> check_types(problems, [("settings", "fast", Settings), ("executor", None, (Settings, None))])
    >>> problems
    ["settings must be a Settings value, not 'fast'"]
    """
    for name, value, kind in values:
        optional = isinstance(kind, tuple)
        kind = kind[0] if optional else kind
        if not (isinstance(value, kind) or (optional and value is None)):
            article = "an" if kind.__name__[0] in "AEIOU" else "a"
            problems.append(TypeProblem(f"{name} must be {article} {kind.__name__} value, not {value!r}"))


def check_fields(problems: list[str], values: dict, spec: dict) -> None:
    """Check ``values`` against ``spec`` (name -> ``("whole", lo, hi)``, ``("positive", below)``,
    ``("nonnegative",)`` (a finite number >= 0), ``("flag",)``, ``("choice", names)``).

    Shared by the analyses' settings, so every settings value is validated the same way.
    """
    for name, rule in spec.items():
        kind, *args = rule
        if kind == "whole":
            _whole(problems, name, values[name], *args)
        elif kind == "positive":
            _positive(problems, name, values[name], below=args[0] if args else math.inf)
        elif kind == "nonnegative":
            _nonnegative(problems, name, values[name])
        elif kind == "flag":
            _flag(problems, name, values[name])
        elif kind == "choice":
            _choice(problems, name, values[name], args[0])
        else:  # pragma: no cover - a programming error in a spec
            raise ValueError(f"unknown rule {kind!r} for {name}")
