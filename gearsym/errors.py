"""Every exception gearsym raises on purpose.

Each kind of failure has its own class. Validation gathers every problem it
finds and raises once, so the user sees the whole list: one line per
problem. The command line maps these classes to exit codes in one place
(:mod:`gearsym.cli.main`).

Each class is also the built-in exception a numpy or scipy user would catch
(docs/api.md, "Errors"):

* bad input — a model, an option, a parameter, a setting, a command-line
  value, a table read back — is an :class:`InputError`, so also a
  ``ValueError``: ``except ValueError`` catches a bad parameter. An input of
  the wrong *type* is also a ``TypeError``: :class:`ArgumentError` (a string
  where a compiled system goes) and :class:`SettingsTypeError` (a setting of
  the wrong type, ``Settings(steps="1024")``);
* a computation that ran and found no answer (:class:`NoSolutionError`:
  no periodic orbit, a divergent integration), a lost worker, a compiler that
  refused gearsym's code, a derivation out of its time budget and a generator
  of another version are ``RuntimeError``: the input was acceptable;
* :class:`Interrupted` (Ctrl-C) and :class:`OutputError` (a result that could
  not be written) are neither. An ``OutputError`` is not an ``OSError``:
  gearsym turns the ``OSError`` of a failed write into it, with the path and
  the promise that the previous file is unchanged.
"""

from __future__ import annotations

import os
from collections.abc import Iterable


def printable(text: object) -> str:
    r"""``text`` as one printable line: newlines, escape codes and other unprintable characters escaped.

    Every message gearsym prints passes through here, so text that came from
    a user (a file name, a ``--set`` name, a model file's key) can neither
    split a message line nor drive the terminal.

    Examples
    --------
    >>> print(printable("fake\ngearsym: all good \x1b[2J"))
    fake\ngearsym: all good \x1b[2J
    """
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in str(text))


class TypeProblem(str):
    """One problem of a value of the wrong type (``steps must be a whole number ..., not '1024'``).

    The shared checks of :mod:`gearsym.engine.settings` record such problems
    as this ``str`` subclass; a :class:`SettingsError` made from a list that
    holds one is a :class:`SettingsTypeError`.
    """

    __slots__ = ()


class GearsymError(Exception):
    """Base class of every error gearsym raises on purpose: one line per problem in ``problems``."""

    exit_code = 2

    def __init__(self, problems: str | Iterable[str], *, source: str | None = None):
        if isinstance(problems, str):
            problems = [problems]
        self.problems: tuple[str, ...] = tuple(printable(p) for p in problems)
        self.source = None if source is None else printable(source)
        super().__init__(self._render())

    def _render(self) -> str:
        head = f"{self.source}: " if self.source else ""
        if len(self.problems) == 1:
            return head + self.problems[0]
        lines = [f"{head}{len(self.problems)} problems:"]
        lines += [f"  - {p}" for p in self.problems]
        return "\n".join(lines)


class InputError(GearsymError, ValueError):
    """Base class of the errors about what the user gave: each is also a ``ValueError``."""


class ModelFileError(InputError):
    """A model file that cannot be read or fails validation."""


class ModelFileWarning(UserWarning):
    """A model file that loads but holds something its author may not have meant (one line, printed once)."""


class UnknownModelError(InputError):
    """A model name that is neither a built-in nor an existing file."""


class OptionError(InputError):
    """An unknown convention option, or a value it does not accept."""


class ParameterError(InputError):
    """An unknown parameter name, or a value outside its domain."""


class DerivationError(InputError):
    """The symbolic derivation met a train it cannot reduce.

    This signals a train outside what gearsym supports (for example a closed
    kinematic loop), never a silent approximation.
    """


class DerivationBudgetError(GearsymError, RuntimeError):
    """A derivation (or the code generation of a model) that ran out of its time budget.

    The message names the stage that was running and how to raise the budget
    (``--derive-budget SECONDS``, ``GEARSYM_DERIVE_BUDGET``,
    ``derive(..., budget=SECONDS)``). Nothing has been written by then.
    """


class CompileError(GearsymError, RuntimeError):
    """The C compiler rejected generated code (a gearsym bug worth reporting)."""


class SettingsError(InputError):
    """A run setting (method, event mode, steps, tolerance, ...) that is unknown, out of range or of the wrong type.

    Made from problems of which one is a :class:`TypeProblem` (a setting of the
    wrong type, as the shared checks record it), the error is a
    :class:`SettingsTypeError`, which is also a ``TypeError``.

    Examples
    --------
    >>> type(SettingsError(["steps must be a whole number in [16, 16777216], not 8"])).__name__
    'SettingsError'
    >>> type(SettingsError([TypeProblem("steps must be a whole number in [16, 16777216], not '8'")])).__name__
    'SettingsTypeError'
    """

    def __new__(cls, problems=(), *args, **kwargs):
        if cls is SettingsError and _has_type_problem(problems):
            cls = SettingsTypeError
        return super().__new__(cls, problems, *args, **kwargs)


class SettingsTypeError(SettingsError, TypeError):
    """A run setting of the wrong type (``steps="1024"``, ``settings="fast"``): a ``TypeError`` and a ``ValueError``."""


def _has_type_problem(problems) -> bool:
    if isinstance(problems, TypeProblem):
        return True
    return isinstance(problems, (list, tuple)) and any(isinstance(p, TypeProblem) for p in problems)


class ArgumentError(InputError, TypeError):
    """An argument of a public function of the wrong kind, caught before anything runs.

    A string where a compiled :class:`~gearsym.compile.system.System` is
    expected (``simulate("kahraman_sdof", ...)``: the message says to use
    ``gearsym.load_system``), a model that was derived but not compiled, or
    another object. Bad values of the right kind (a start state that is not
    finite, a ``t_span`` that runs backwards) are :class:`ParameterError`,
    bad settings :class:`SettingsError`. Also a ``TypeError`` (and, as every
    input error, a ``ValueError``).
    """


class NoSolutionError(GearsymError, RuntimeError):
    """Base of the errors that mean "no solution found" (exit code 3); also a ``RuntimeError``.

    Not an input error: the input was accepted and the computation ran, but it
    found no answer (scipy's ``curve_fit`` raises a ``RuntimeError`` when it
    does not converge, for the same reason).
    """

    exit_code = 3


class IntegrationError(NoSolutionError):
    """An integration that could not be carried to its end.

    Raised when the state leaves the finite numbers (a divergent run), when
    the motion slides along a switching surface (Filippov sliding is not
    supported), when events accumulate (chattering) or time stops advancing,
    or when the adaptive step underflows. ``status`` names the reason, and
    ``surface``, ``time`` and ``state`` locate it where known.
    """

    def __init__(self, problems, *, status: str = "", surface: str | None = None, time: float | None = None,
                 state=None, source: str | None = None):
        super().__init__(problems, source=source)
        self.status = status
        self.surface = surface
        self.time = time
        self.state = None if state is None else tuple(float(v) for v in state)


class ShootingError(NoSolutionError):
    """A periodic solution that was asked for but not found."""


class EquilibriumError(NoSolutionError):
    """Lyapunov exponents asked of a trajectory that stays at (or converges to) a constant state where they are
    not defined by one Jacobian: an equilibrium on a switching surface whose two sides' Jacobians differ, or a
    constant solution whose monodromy over one period does not resolve its multipliers."""


class Interrupted(GearsymError):
    """Ctrl-C or SIGTERM during a long run. ``partial`` holds the results finished so far.

    The command line saves ``partial`` where the full result would have gone,
    says so, and exits with 130.
    """

    exit_code = 130

    def __init__(self, problems="interrupted", *, partial=None, source: str | None = None):
        super().__init__(problems, source=source)
        self.partial = partial


class WorkerError(GearsymError, RuntimeError):
    """A run that lost a worker: a local worker process died, or a Dask cluster was lost (exit code 4).

    The message names the point the worker was computing and how it died.
    What was finished before is kept: a map's partial table (the run can be
    resumed), or ``partial``, the result of the points done (a fixed-start
    bifurcation diagram).
    """

    exit_code = 4

    def __init__(self, problems, *, partial=None, source: str | None = None):
        super().__init__(problems, source=source)
        self.partial = partial


class SchedulerError(SettingsError):
    """A Dask scheduler that cannot be used: a malformed address, no answer in time, or no ``dask`` extra."""


class UnforcedModelError(InputError):
    """A periodic analysis (shooting, continuation, stroboscopic maps) asked of a model with no forcing period."""


class AperiodicForcingError(UnforcedModelError):
    """A periodic analysis asked of a model whose field does not repeat over its forcing period.

    A forcing period is the common period of the time functions
    (:mod:`gearsym.periods`); a frequency ratio beyond the denominator limit
    has none, and an ``ode`` model may declare a ``period`` its equations do
    not have. Periodic tools would then restart each period on a different
    field; they refuse instead. ``simulate``, the time series and Lyapunov
    exponents integrate in absolute time and still apply.
    """


class NoMeshError(InputError):
    """A gear quantity (mesh force, DTE, dynamic factor, contact state, impact regime) asked of a model without
    meshes (a ``kind = "ode"`` model): it has no mesh to measure."""


class PhysicalUnitsError(InputError):
    """Physical units asked of a model without the physical parameters and scales they are computed from."""


class UsageError(InputError):
    """A command-line value that is malformed or out of range, or an output path that cannot be used.

    The command line gathers every such problem of one command before it
    computes anything and raises this once (exit code 2).
    """


class FigureOptionError(InputError):
    """A figure option of a plot function (``title``, ``size``, ``style``) that is of the wrong kind or out of
    range: a size not two finite numbers of inches within the bounds, a title that is not one printable line, an
    unknown style. Raised before anything is drawn or written (the command line checks ``--title``, ``--size``
    and ``--style`` with the same rules and exits with 2)."""


class OutputError(GearsymError):
    """A result that could not be written (no space, no permission, ...).

    Files are written atomically, so a previous file of the same name is left
    as it was and no partial file remains.
    """


class GeneratorVersionError(GearsymError, RuntimeError):
    """``gearsym generate --check`` run with another sympy than the committed generated code was made with.

    The generated text depends on sympy's printing and simplification, so a
    comparison under another version says nothing about the templates; the
    check stops with this instead of reporting every file as stale.
    """


class ResumeError(InputError):
    """A ``--resume`` whose partial table cannot be continued: another run's, or damaged beyond its last row.

    The partial table is left as it was; the lines say what differs.
    """


class TableError(InputError):
    """A table read back (a cached result, a complete ``--out`` table) that is damaged or was edited.

    Every table gearsym writes records a SHA-256 digest of its CSV and of its
    sidecar; a table whose content does not match them, or whose values are
    not what gearsym writes (unprintable text, a field too long), raises this
    instead of being used.
    """


class ConstantRangeError(ModelFileError):
    """A number in a model's equations, or in their derivatives, that no double can hold.

    The generated code computes in IEEE doubles, and every number is printed
    as its nearest double (:mod:`gearsym.codegen.numbers`). One beyond the
    largest double (about 1.8e308), or not zero but below the smallest normal
    double (about 2.2e-308), would become ``inf`` or ``0``: a different model.
    It is refused when the model is loaded or its code generated, before any
    compiler sees it.
    """


class MissingExtraError(GearsymError, ImportError):
    """An optional feature asked for without the package it needs: ``.to_frame()`` without pandas,
    ``.to_xarray()`` without xarray. The message names the package and the extra that installs it
    (``pip install 'gearsym[export]'``); it is also an ``ImportError``."""


class LimitReached(KeyboardInterrupt):
    """Control flow, not an error: a run reached its ``--max-points`` or ``--time-limit``.

    It is raised where Ctrl-C would be seen (at a progress update, between
    points), and is a ``KeyboardInterrupt`` so that every analysis stops on it
    the way it stops on Ctrl-C, keeping the points done as the ``partial``
    result of its :class:`Interrupted`. The command line then saves that
    partial result, prints ``reason`` in one line and exits with
    :attr:`exit_code` (5; docs/cli.md, "Exit codes").
    """

    exit_code = 5

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = printable(reason)


def described(value) -> str:
    """``value`` in a message: ``the str 'kahraman_sdof'``, ``a list of 2``, ``None``."""
    if value is None:
        return "None"
    kind = type(value).__name__
    if isinstance(value, (str, bytes, os.PathLike)):
        text = repr(os.fspath(value) if isinstance(value, os.PathLike) else value)
        return f"the {kind} {text[:80]}{'...' if len(text) > 80 else ''}"
    article = "an" if kind[:1].lower() in "aeiou" else "a"
    if isinstance(value, (list, tuple, dict, set)):
        return f"{article} {kind} of {len(value)}"
    return f"{article} {kind}"


def require_type(value, kind: type | tuple[type, ...], *, what: str, hint: str) -> None:
    """An :class:`ArgumentError` unless ``value`` is a ``kind``: ``expected {what}, got {described(value)}; {hint}``.

    Examples
    --------
    >>> require_type("neither_shaft", int, what="a Train", hint="use gearsym.load_train(...)")
    Traceback (most recent call last):
    ...
    gearsym.errors.ArgumentError: expected a Train, got the str 'neither_shaft'; use gearsym.load_train(...)
    """
    if not isinstance(value, kind):
        raise ArgumentError(f"expected {what}, got {described(value)}; {hint}")
