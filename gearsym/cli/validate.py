"""The command line's one validation layer.

Every option that carries a number, a list of numbers, a model or an output
path is declared with :func:`option` and a *rule* (the options several
commands share once, in :mod:`gearsym.cli.options`). argparse keeps the raw
text; :func:`check` then applies every rule of the chosen command (and its
cross-checks), replaces each raw value by the checked one, and raises one
:class:`~gearsym.errors.UsageError` listing every problem, before anything is
derived, compiled or computed.

A rule takes the raw value and returns the checked value, or raises
:class:`Invalid` with one phrase per problem. The phrase follows the option's
name: ``--step must be a positive finite number, not '0'``.

Numbers are plain decimals (:mod:`gearsym.io.plain`: no ``1_0``, no hex, no
non-ASCII digits). Every output of the command (the files of the output
rules, their sidecars, and what :func:`plan` declares: partial tables,
folders below an output root) makes one *plan of outputs*, checked as a whole
by :func:`gearsym.io.paths.plan_problems`: no link below an output root and
no two outputs that are one file.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from gearsym.errors import GearsymError, ParameterError, UsageError
from gearsym.io import paths
from gearsym.io.plain import plain_number, plain_whole

MAX_STEPS = 2**24  # RK4 steps per orbit; the engine's Settings bound, well inside a C int
MIN_STEPS = 16     # RK4 steps per forcing period, the engine's Settings bound
MAX_MULTIPLE = 1024  # period multiples (--multiple, --subharmonics)

Rule = Callable[[Any], Any]


def _shown(raw: Any) -> str:
    """``raw`` quoted for a message line: control and other unprintable characters escaped, long text cut."""
    text = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in str(raw))
    return f"'{text[:80]}{'...' if len(text) > 80 else ''}'"


class Invalid(Exception):
    """A rule's verdict: one phrase per problem. ``bare`` phrases are printed without the option's name."""

    def __init__(self, *problems: str, bare: bool = False):
        super().__init__(*problems)
        self.problems = problems
        self.bare = bare


def option(parser: argparse.ArgumentParser, *flags: str, rule: Rule, **kwargs) -> argparse.Action:
    """``parser.add_argument(*flags, **kwargs)`` whose value :func:`check` passes through ``rule``."""
    action = parser.add_argument(*flags, **kwargs)
    label = action.option_strings[0] if action.option_strings else action.metavar or action.dest
    _registry(parser, "_rules").append((action.dest, str(label), rule))
    return action


def cross(parser: argparse.ArgumentParser, check_: Callable[[argparse.Namespace], Iterable[str]],
          *, needs: Sequence[str]) -> None:
    """A check across several options, run once the options named in ``needs`` passed their own rules."""
    _registry(parser, "_cross").append((tuple(needs), check_))


def plan(parser: argparse.ArgumentParser, outputs: Callable[[argparse.Namespace], Iterable[paths.Output]],
         *, needs: Sequence[str]) -> None:
    """Outputs of the command beyond its output options' own files (a partial table, the files and folders it
    names below an output root), added to the plan of outputs once the options in ``needs`` passed their rules."""
    _registry(parser, "_plans").append((tuple(needs), outputs))


def check(args: argparse.Namespace) -> None:
    """Apply every rule, cross-check and the plan of outputs of the parsed command; raise
    :class:`UsageError` listing all problems."""
    problems: list[str] = []
    failed: set[str] = set()
    planned: list[paths.Output] = []
    for dest, label, rule in getattr(args, "_rules", ()):
        raw = getattr(args, dest)
        if raw is None:
            continue
        try:
            setattr(args, dest, rule(raw))
        except Invalid as err:
            failed.add(dest)
            problems += list(err.problems) if err.bare else [f"{label} {p}" for p in err.problems]
            continue
        if hasattr(rule, "outputs"):
            planned += rule.outputs(label, getattr(args, dest))
    for needs, check_ in getattr(args, "_cross", ()):
        if not failed.intersection(needs):
            problems += list(check_(args))
    for needs, outputs in getattr(args, "_plans", ()):
        if not failed.intersection(needs):
            planned += list(outputs(args))
    problems += paths.plan_problems(planned) + _over_the_model(args, planned)
    if problems:
        raise UsageError(list(dict.fromkeys(problems)))


def _over_the_model(args: argparse.Namespace, planned: Sequence[paths.Output]) -> list[str]:
    """One problem for each planned file that is the command's model file (``timeseries m.csv --out m.csv``
    would replace the model with its own time series)."""
    models = getattr(args, "model", None)
    models = models if isinstance(models, list) else [models]
    files = [m for m in models if isinstance(m, (str, os.PathLike)) and os.path.isfile(m)]
    problems = []
    for model in files:
        name, inode = paths.same_file_key(model)
        for out in planned:
            if out.folder:
                continue
            other, other_inode = paths.same_file_key(out.path)
            if other == name or (inode is not None and inode == other_inode):
                problems.append(f"{out.shown()} is the model file '{model}' itself; give the output another name")
    return problems


def refuse(outputs: Iterable[paths.Output]) -> None:
    """Raise :class:`UsageError` with the problems of a plan of outputs known only once the model is loaded
    (the folder of a model file's model, named after it): still before anything is written."""
    problems = paths.plan_problems(list(outputs))
    if problems:
        raise UsageError(problems)


def swept(args: argparse.Namespace, varied: dict[str, str]) -> list[str]:
    """``--set`` of a parameter the command varies itself (``varied``: parameter -> the option varying it)
    would be silently overridden: one problem for each."""
    return [f"--set {name}={value:g} has no effect: {name} is the parameter {varied[name]} varies; "
            f"drop one of them" for name, value in (args.set or {}).items() if name in varied]


def steps_per_orbit(steps: int, multiple: int, names: str) -> list[str]:
    """The RK4 steps of one orbit, ``--steps`` times its period ``multiple`` (given by the options ``names``),
    more than :data:`MAX_STEPS`: one problem."""
    if steps * multiple > MAX_STEPS:
        return [f"--steps * {names} = {steps * multiple} RK4 steps per orbit, more than {MAX_STEPS}"]
    return []


def _registry(parser: argparse.ArgumentParser, key: str) -> list:
    found = parser.get_default(key)
    if found is None:
        found = []
        parser.set_defaults(**{key: found})
    return found


# --- numbers ---------------------------------------------------------------------------------------

def _float(raw: Any) -> float:
    if isinstance(raw, str):
        value = plain_number(raw)
    elif isinstance(raw, (int, float)) and not isinstance(raw, bool):
        value = float(raw)
    else:
        value = None
    if value is None:
        hint = " (plain decimals only: no _ in numbers)" if "_" in str(raw) else ""
        raise Invalid(f"must be a number, not {_shown(raw)}{hint}")
    if not math.isfinite(value):
        raise Invalid(f"must be a finite number, not {_shown(raw)}")
    return value


def number(raw: Any) -> float:
    """A finite number."""
    return _float(raw)


def nonnegative(raw: Any) -> float:
    """A finite number >= 0."""
    value = _float(raw)
    if value < 0:
        raise Invalid(f"must be a number >= 0, not {_shown(raw)}")
    return value


def positive(raw: Any) -> float:
    """A finite number > 0."""
    value = _float(raw)
    if not value > 0:
        raise Invalid(f"must be a positive number, not {_shown(raw)}")
    return value


def fraction(raw: Any) -> float:
    """A number in the open interval (0, 1) (a relative tolerance)."""
    value = _float(raw)
    if not 0 < value < 1:
        raise Invalid(f"must be a number in (0, 1), not {_shown(raw)}")
    return value


def numbers(raw: Any) -> tuple[float, ...]:
    """``a,b,c``: comma-separated finite numbers (``--y0``)."""
    if isinstance(raw, tuple):
        return raw
    out, problems = [], []
    for item in (x.strip() for x in str(raw).split(",")):
        try:
            out.append(_float(item))
        except Invalid as err:
            problems.append(f"entry {_shown(item)} {err.problems[0]}")
    if problems:
        raise Invalid(*problems)
    return tuple(out)


def positive_between(lo: float, hi: float) -> Rule:
    """A finite number in ``[lo, hi]``, ``lo > 0``."""
    def rule(raw: Any) -> float:
        value = _float(raw)
        if not lo <= value <= hi:
            raise Invalid(f"must be a positive number in [{lo:g}, {hi:g}], not {_shown(raw)}")
        return value
    return rule


def whole(lo: int, hi: int) -> Rule:
    """A whole number in ``[lo, hi]``."""
    def rule(raw: Any) -> int:
        value = raw if isinstance(raw, int) and not isinstance(raw, bool) else plain_whole(str(raw))
        if value is None or not lo <= value <= hi:
            raise Invalid(f"must be a whole number in [{lo}, {hi}], not {_shown(raw)}")
        return value
    return rule


def distinct_pair(raw: Sequence[Any]) -> tuple[float, float]:
    """Two finite, different numbers (a parameter range ``A B``)."""
    problems, values = [], []
    for which, item in zip(("A", "B"), raw):
        try:
            values.append(_float(item))
        except Invalid as err:
            problems.append(f"{which} {err.problems[0]}")
    if not problems and values[0] == values[1]:
        problems.append(f"A and B must differ, not both {raw[0]}")
    if problems:
        raise Invalid(*problems)
    return values[0], values[1]


def doubling_multiples(raw: Any) -> tuple[int, ...]:
    """Comma-separated period multiples for period doubling: powers of two >= 2, each with its half.

    A doubled branch starts from the branch of half its period, so ``4`` needs
    ``2``. An empty text means none.
    """
    if isinstance(raw, tuple):
        return raw
    items = [x.strip() for x in str(raw).split(",")]
    if items == [""]:
        return ()
    problems, values = [], set()
    for item in items:
        m = plain_whole(item)
        if m is None or m < 2 or m > MAX_MULTIPLE or m & (m - 1):
            problems.append(f"{_shown(item)} is not a power of two in [2, {MAX_MULTIPLE}] (2, 4, 8, ...)")
        else:
            values.add(m)
    for m in sorted(values):
        if m > 2 and m // 2 not in values:
            problems.append(f"{m} needs {m // 2} as well (a {m}T branch starts on the {m // 2}T branch)")
    if problems:
        raise Invalid(*problems)
    return tuple(sorted(values))


def assignments(raw: Sequence[str]) -> dict[str, float]:
    """``name=number`` pairs (``--set``), each number finite, each name once."""
    if isinstance(raw, dict):
        return raw
    out, problems = {}, []
    for item in raw:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            problems.append(f"{_shown(item)} is not of the form name=number")
            continue
        try:
            number_ = _float(value)
        except Invalid as err:
            problems.append(f"{_shown(item)}: the value {err.problems[0]}")
            continue
        if key in out:
            problems.append(f"{_shown(item)}: {_shown(key)} is set twice")
        out[key] = number_
    if problems:
        raise Invalid(*problems)
    return out


# --- models, options and outputs -------------------------------------------------------------------

def model(raw: Any) -> str:
    """A built-in model name or an existing model file."""
    from gearsym.models.registry import resolve

    try:
        resolve(raw)
    except GearsymError as err:
        raise Invalid(*err.problems, bare=True) from None
    return raw


def models(raw: Sequence[str]) -> list[str]:
    """Every name a model (see :func:`model`); all unknown ones reported."""
    problems = []
    for name in raw:
        try:
            model(name)
        except Invalid as err:
            problems += err.problems
    problems += [f"the model {_shown(name)} is named twice" for name in dict.fromkeys(raw) if raw.count(name) > 1]
    if problems:
        raise Invalid(*problems, bare=True)
    return list(raw)


def options(raw: Sequence[str]) -> dict[str, str] | None:
    """``--option key=value`` pairs (values are checked when the model is loaded)."""
    from gearsym.models.options import parse_option_args

    if isinstance(raw, dict):
        return raw
    try:
        return parse_option_args(list(raw)) or None
    except GearsymError as err:
        raise Invalid(*err.problems, bare=True) from None


def output_file(suffixes: Sequence[str], *, sidecar: bool = False) -> Rule:
    """A file that can be written (:func:`gearsym.io.paths.file_problems`), plus its JSON sidecar if ``sidecar``."""
    def rule(raw: Any) -> Path:
        path = Path(raw)
        if isinstance(raw, str) and raw.endswith(("/", os.sep)):   # Path("a.csv/") would quietly be a.csv
            raise Invalid(f"{_shown(raw)}: ends with '/', so it names a folder; a file is written here")
        problems = [f"{_shown(raw)}: {p}" for p in paths.file_problems(path, suffixes=suffixes)]
        if sidecar and not problems:
            from gearsym.io.tables import sidecar_path   # here: a command without an output never needs the tables

            side = sidecar_path(path)
            problems += [f"{_shown(raw)}: its sidecar {_shown(side)} {p}" for p in paths.file_problems(side, suffixes=paths.JSON)]
        if problems:
            raise Invalid(*problems)
        return path

    def outputs(label: str, path: Path) -> list[paths.Output]:
        from gearsym.io.tables import sidecar_path

        return [paths.Output(label, path)] + ([paths.Output(label, sidecar_path(path), "its sidecar")]
                                              if sidecar else [])
    rule.outputs = outputs
    return rule


def output_directory(raw: Any) -> Path:
    """A directory that exists and is writable, or can be made; not a symbolic link."""
    problems = paths.directory_problems(raw)
    if problems:
        raise Invalid(*[f"{_shown(raw)}: {p}" for p in problems])
    return Path(raw)


# --- values that reach a compiled system -----------------------------------------------------------

def configure(system, values: dict[str, float], *, param: str | None = None, ends: Sequence[float] = ()):
    """``system`` with ``values`` set, checked before any computation.

    The parameter names and values must be accepted by the model, the
    forcing period must be a positive finite number and a common period of
    the field (else :class:`~gearsym.errors.AperiodicForcingError`), and with ``param`` each
    of ``ends`` must be a valid value of ``param`` with a finite forcing
    period. Every problem is gathered into one
    :class:`~gearsym.errors.ParameterError`.
    """
    system = system.with_params(**values)
    if system.forcing_period is not None:
        from gearsym.analysis.shooting import forcing_period_of

        forcing_period_of(system)   # a ratio beyond the denominator limit: AperiodicForcingError, before any work
    problems = _period_problems(system, "at these parameters")
    if param is not None and not problems:
        if param not in system.param_names:
            problems.append(f"--param '{param}' is not a parameter of this model "
                            f"(parameters: {', '.join(system.param_names)})")
        else:
            for end in ends:
                try:
                    at = system.with_params(**{param: end})
                except ParameterError as err:
                    problems += [f"--range: at {param} = {end:g}: {p}" for p in err.problems]
                    continue
                problems += _period_problems(at, f"--range: at {param} = {end:g}")
    if problems:
        raise ParameterError(list(dict.fromkeys(problems)))
    return system


def _period_problems(system, where: str) -> list[str]:
    period = system.forcing_period
    if period is None:
        return [f"{where}, the model has no forcing period; periodic solutions need a forced model"]
    if not (math.isfinite(period) and period > 0):
        return [f"{where}, the forcing period is {period!r}, not a positive finite number"]
    return []
