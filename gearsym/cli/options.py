"""Every command-line option that more than one command takes, declared once.

Each :class:`Option` holds an option's flags, its rule (the parser and range
:mod:`gearsym.cli.validate` applies), its default, its help and the rest of
what argparse needs; a command takes it with :func:`add`, never with a copy.
So ``--steps`` is the same option, with the same range, default and help, in
every command that takes it (``tests/cli/test_options.py`` walks every
command's parser and checks this).

An option that only one command takes is declared beside that command, also
through :func:`gearsym.cli.validate.option`. A flag that means different
things in different commands (``--out`` is a table for the analyses and a
folder for ``generate``, ``demo`` and ``reproduce``; ``--step`` is an
arclength step in ``resonance`` and a parameter step in ``bifurcation``) is one
declaration per meaning, here as well: :data:`HOMONYMS` names them. docs/cli.md
lists the options and their ranges.

Where the analyses behind the commands have different defaults (the
transient of a bifurcation diagram is 1000 periods, of a basin map 300),
the option's default is ``None``, "the analysis's own", and its help lists the
defaults of :data:`ANALYSIS_DEFAULTS` (tested against the settings classes).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any

from gearsym.budget import BUDGET_ENV, DEFAULT_BUDGET, MAX_BUDGET
from gearsym.cli import validate as v
from gearsym.engine.executor import MAX_WORKERS, address_problems
from gearsym.io import paths
from gearsym.plot.style import STYLES

MAX_PERIODS = 10**8
"""Forcing periods of a transient, a settling run or tangent dynamics."""
MAX_RECORD = 10**6
"""Stroboscopic samples recorded at one point."""
MIN_LYAPUNOV_PERIODS = 20
"""Fewest periods of tangent dynamics: one per block of the error estimate."""

ANALYSIS_DEFAULTS: dict[str, dict[str, Any]] = {
    "bifurcation": {"transient": 1000, "record": 32, "settle": 10000, "lyapunov_periods": 1000},
    "chart": {"transient": 500, "record": 32, "settle": 10000, "lyapunov_periods": 500, "subharmonics": (2,)},
    "basins": {"transient": 300, "record": 32, "settle": 1000, "lyapunov_periods": 300},
    "map": {"transient": 500, "record": 100},
    "resonance": {"subharmonics": ()},
}
"""The defaults of the analyses behind the commands (``SweepSettings``, ``ChartSettings``, ``BasinSettings``,
``PlaneSettings``, ``ContinuationSettings``), for the help of the options whose default is ``None``."""


def _listed(name: str) -> str:
    """``bifurcation 1000, chart 500, ...``: the defaults of ``name`` in :data:`ANALYSIS_DEFAULTS`."""
    def shown(value) -> str:
        if isinstance(value, tuple):
            return ",".join(map(str, value)) or "none"
        return str(value)
    return ", ".join(f"{command} {shown(d[name])}" for command, d in ANALYSIS_DEFAULTS.items() if name in d)


@dataclass(frozen=True)
class Option:
    """One command-line option: what :func:`add` passes to argparse and the rule :func:`validate.check
    <gearsym.cli.validate.check>` applies to its raw text (``None``: a flag or a choice, taken as argparse
    gives it)."""

    flags: tuple[str, ...]
    help: str
    rule: v.Rule | None = None
    default: Any = None
    metavar: str | tuple[str, ...] | None = None
    nargs: int | str | None = None
    action: str | None = None
    choices: tuple[str, ...] | None = None
    required: bool = False

    def arguments(self) -> dict[str, Any]:
        """The keyword arguments of ``add_argument``."""
        out: dict[str, Any] = {"help": self.help}
        if self.action is not None:
            out["action"] = self.action
        if self.action != "store_true" or self.default is argparse.SUPPRESS:
            out["default"] = list(self.default) if self.action == "append" else self.default
        for key in ("metavar", "nargs", "choices"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.required:
            out["required"] = True
        return out


def add(parser: argparse.ArgumentParser, *options: Option) -> None:
    """Give ``parser`` each of ``options``; each action records the declaration it came from (``.declared``)."""
    for option in options:
        if option.rule is None:
            action = parser.add_argument(*option.flags, **option.arguments())
        else:
            action = v.option(parser, *option.flags, rule=option.rule, **option.arguments())
        action.declared = option


def given(args: argparse.Namespace, *names: str) -> dict[str, Any]:
    """The options among ``names`` that the user gave (not ``None``), as keywords of a settings value."""
    return {name: getattr(args, name) for name in names if getattr(args, name) is not None}


def resolved(args: argparse.Namespace, name: str) -> Any:
    """The value of option ``name``: as given, else the command's analysis default (:data:`ANALYSIS_DEFAULTS`)."""
    value = getattr(args, name)
    return ANALYSIS_DEFAULTS[args.command][name] if value is None else value


def record_covers(args: argparse.Namespace) -> list[str]:
    """``--record`` at least twice ``--max-period`` (a repeat is seen twice before it counts): one problem, or none."""
    record = resolved(args, "record")
    if 2 * args.max_period > record:
        return [f"--max-period {args.max_period} needs --record of at least {2 * args.max_period} "
                f"(each repeat is seen twice), not {record}"]
    return []


# --- rules of these options ------------------------------------------------------------------------

def lyapunov_periods(raw: Any) -> int:
    """0 (none), or a whole number of periods in [20, 1e8]: one per block of the error estimate at least."""
    value = v.whole(0, MAX_PERIODS)(raw)
    if 0 < value < MIN_LYAPUNOV_PERIODS:
        raise v.Invalid(f"must be 0 (none) or a whole number of periods in [{MIN_LYAPUNOV_PERIODS}, {MAX_PERIODS}] "
                        f"(one per block of the error estimate), not {v._shown(raw)}")
    return value


def arclength_step(raw: Any) -> float:
    """``resonance --step``: within the continuation's own step bounds (``min_step``, ``max_step``)."""
    from gearsym.analysis.continuation import ContinuationSettings

    defaults = ContinuationSettings()
    return v.positive_between(defaults.min_step, defaults.max_step)(raw)


def named_range(raw: Any) -> tuple[str, float, float]:
    """``NAME A B``: a parameter name and two different finite numbers (``chart --x``)."""
    if isinstance(raw, tuple):
        return raw
    name, a, b = raw
    problems = [] if name.isidentifier() else [f"NAME must be a parameter name, not {v._shown(name)}"]
    try:
        pair = v.distinct_pair([a, b])
    except v.Invalid as err:
        problems += list(err.problems)
    if problems:
        raise v.Invalid(*problems)
    return name, pair[0], pair[1]


MAX_AXIS = 10_000
"""Points along one axis of a map."""


def axis(raw: Any) -> tuple[str, float, float, int]:
    """``PARAM A B N``: a parameter name, two finite numbers (different unless N is 1) and a point count
    (``map --x``)."""
    if isinstance(raw, tuple):
        return raw
    name, *rest = raw
    problems = [] if name.isidentifier() else [f"PARAM must be a parameter name, not {v._shown(name)}"]
    values = []
    for which, item in zip(("A", "B"), rest[:2]):
        try:
            values.append(v.number(item))
        except v.Invalid as err:
            problems.append(f"{which} {err.problems[0]}")
    try:
        count = v.whole(1, MAX_AXIS)(rest[2])
    except v.Invalid as err:
        problems.append(f"N {err.problems[0]}")
        count = None
    if not problems and count > 1 and values[0] == values[1]:
        problems.append(f"A and B must differ for {count} points, not both {rest[0]}")
    if problems:
        raise v.Invalid(*problems)
    return name, values[0], values[1], count


def folder(raw: Any) -> Any:
    """An output directory: not empty, not a symbolic link, and one that exists or can be made."""
    if str(raw).strip() == "":
        raise v.Invalid(f"must name a directory, not {v._shown(raw)}")
    return v.output_directory(raw)


TABLE_SUFFIXES = (*paths.CSV, ".mat")
"""What a table's ``--out`` may end in: ``.csv`` (``--format csv``) or ``.mat`` (``--format mat``)."""


def _table_file() -> v.Rule:
    """A table file that can be written: ``X.csv`` and its sidecar ``X.json``, or ``X.mat`` (no sidecar)."""
    csv_rule = v.output_file(paths.CSV, sidecar=True)
    mat_rule = v.output_file((".mat",))

    def rule(raw: Any) -> Any:
        return (mat_rule if str(raw).lower().endswith(".mat") else csv_rule)(raw)   # .csv's message for a bad one

    def outputs(label: str, path) -> list[paths.Output]:
        return (mat_rule if str(path).lower().endswith(".mat") else csv_rule).outputs(label, path)
    rule.outputs = outputs
    return rule


def format_agrees(args: argparse.Namespace) -> list[str]:
    """Each table output (``--out``, ``--spectrum-out``) ends in the suffix of ``--format``: one problem each."""
    want = ".mat" if args.format == "mat" else ".csv"
    problems = []
    for flag, dest in (("--out", "out"), ("--spectrum-out", "spectrum_out")):
        path = getattr(args, dest, None)
        if path is not None and path.suffix.lower() != want:
            problems.append(f"{flag} {v._shown(str(path))}: --format {args.format} writes a {want} file; "
                            f"name it {v._shown(str(path.with_suffix(want)))}")
    return problems


def scheduler(raw: Any) -> str:
    """A Dask scheduler address, ``tcp://HOST:PORT`` or ``HOST:PORT`` (reached before the model loads)."""
    problems = address_problems(str(raw))
    if problems:
        raise v.Invalid(*problems)
    return str(raw)


def figure_size(raw: Any) -> tuple[float, float]:
    """``W H``: a figure's width and height in inches, two finite numbers within the bounds of
    :func:`gearsym.plot.style.length_problem` (the rule of the plot functions' ``size``)."""
    from gearsym.plot.style import length_problem

    if isinstance(raw, tuple):
        return raw
    problems, values = [], []
    for which, item in zip(("width", "height"), raw):
        try:
            values.append(v.number(item))
        except v.Invalid as err:
            problems.append(f"{which} {err.problems[0]}")
            continue
        problems += [p for p in [length_problem(which, values[-1])] if p]
    if problems:
        raise v.Invalid(*problems)
    return values[0], values[1]


def figure_title(raw: Any) -> str:
    """A figure's title: one line of printable text (:func:`gearsym.plot.style.title_problem`); ``''`` for none."""
    from gearsym.plot.style import title_problem

    problem = title_problem(raw)
    if problem:
        raise v.Invalid(problem)
    return raw


def add_figure(parser: argparse.ArgumentParser, *, plot: bool = True) -> None:
    """Give ``parser`` the figure options :data:`FIGURE` (``--title``, ``--size``, ``--style``); with ``plot``
    (the figure is the ``--plot`` file, not always written) each of them given without ``--plot`` is refused."""
    add(parser, *FIGURE)
    if plot:
        v.cross(parser, lambda a: [f"{opt.flags[0]} has no effect without --plot" for opt in FIGURE
                                   if getattr(a, opt.flags[0][2:]) is not None and a.plot is None],
                needs=("plot",))


def figure(args: argparse.Namespace, title: str) -> dict[str, Any]:
    """The figure options of the command's plot function: ``--title`` (else ``title``, the command's own), ``--size``
    and ``--style`` (else paper)."""
    return {"title": title if args.title is None else args.title, "size": args.size, "style": args.style or "paper"}


# --- the model and its values ----------------------------------------------------------------------

MODEL = Option(("model",), "a built-in model name or a model file path", v.model, metavar="MODEL_OR_FILE")
OPTION = Option(("--option",), "override a convention option (repeatable)", v.options, default=(),
                metavar="KEY=VALUE", action="append")
SET = Option(("--set",), "set a parameter to a finite number (repeatable)", v.assignments, default=(),
             metavar="NAME=VALUE", action="append")
STEPS = Option(("--steps",), f"RK4 steps per forcing period (per unit time if the model is autonomous), "
               f"{v.MIN_STEPS} to {v.MAX_STEPS} (default 1024)", v.whole(v.MIN_STEPS, v.MAX_STEPS), default="1024",
               metavar="N")
Y0 = Option(("--y0",), "start state, one number per state (default: rest, all zeros)", v.numbers,
            metavar="A,B,...")
COORDINATE = Option(("--coordinate",), "the state plotted (default: the first); its phase portrait is against the "
                    "next state", metavar="STATE")
PARAM = Option(("--param",), "the parameter varied over --range (default omega)", default="omega")
RANGE = Option(("--range",), "the range of --param: two different finite numbers", v.distinct_pair, nargs=2,
               metavar=("A", "B"), required=True)
DERIVE_BUDGET = Option(("--derive-budget",), f"seconds a model's derivation, and then its code generation, may "
                       f"take (default ${BUDGET_ENV}, else {DEFAULT_BUDGET:g})",
                       v.positive_between(1e-3, MAX_BUDGET), metavar="SECONDS")

# --- long-time motion: bifurcation, chart, basins, map ---------------------------------------------

TRANSIENT_PERIODS = Option(("--transient",), "forcing periods integrated from each start before its motion is "
                           f"recorded (default: {_listed('transient')})", v.whole(0, MAX_PERIODS), metavar="N")
RECORD = Option(("--record",), "stroboscopic samples recorded and classified at each point, at least twice "
                f"--max-period (default: {_listed('record')})", v.whole(2, MAX_RECORD), metavar="N")
MAX_PERIOD = Option(("--max-period",), "the longest period looked for, in forcing periods (default 16)",
                    v.whole(1, 10**4), default="16", metavar="N")
SETTLE = Option(("--settle",), "forcing periods, at most, that a start with neither a period nor chaos after the "
                "transient is integrated further, doubling, until a period shows (0: none; slow shaft modes need "
                f"it; default: {_listed('settle')})", v.whole(0, MAX_PERIODS), metavar="N")
LYAPUNOV_PERIODS = Option(("--lyapunov-periods",), "periods of tangent dynamics for a start with no period: 0 "
                          f"(none) or at least {MIN_LYAPUNOV_PERIODS} (default: {_listed('lyapunov_periods')})",
                          lyapunov_periods, metavar="N")
FULL_TRANSIENT = Option(("--full-transient",), "always integrate the whole --transient (and each settle chunk); by "
                        "default a point's transient stops once its last --record stroboscopic samples repeat to a "
                        "thousandth of the period tolerance", action="store_true")
SUBHARMONICS = Option(("--subharmonics",), "period multiples of the branches switched onto at period doubling: "
                      "powers of two, e.g. 2 or 2,4; '' for none (default: " f"{_listed('subharmonics')})",
                      v.doubling_multiples, metavar="M,...")

# --- trajectories: poincare, lyapunov, timeseries --------------------------------------------------

TRANSIENT = Option(("--transient",), "discarded first: forcing periods (whole), or model time if the model is "
                   "autonomous (default 1000)", v.nonnegative, default="1000", metavar="T")

# --- running ---------------------------------------------------------------------------------------

WORKERS = Option(("--workers",), f"worker processes, 1 to {MAX_WORKERS} (default 1: this process)",
                 v.whole(1, MAX_WORKERS), default="1", metavar="N")
SCHEDULER = Option(("--scheduler",), "run the points on the Dask cluster of this scheduler (tcp://host:port; the "
                   "dask extra)", scheduler, metavar="ADDRESS")
RESUME = Option(("--resume",), "continue the run whose partial table --out names, computing only the missing points",
                action="store_true")
OVERWRITE = Option(("--overwrite",), "discard the partial table of an unfinished run of --out and start afresh",
                   action="store_true")
QUIET = Option(("--quiet",), "no progress lines or bar on standard error", action="store_true")
MAX_POINTS = Option(("--max-points",), "stop cleanly once this many points are done (parameter values, map points, "
                    "basin cells, continuation steps), save the partial result, say why and exit with 5",
                    v.whole(1, 10**9), metavar="N")
TIME_LIMIT = Option(("--time-limit",), "stop cleanly at the first point done after this many seconds, save the "
                    "partial result, say why and exit with 5", v.positive, metavar="SECONDS")
DEBUG = Option(("--debug",), "show the full traceback of an error", default=argparse.SUPPRESS, action="store_true")

# --- outputs ---------------------------------------------------------------------------------------

TABLE = Option(("--out",), "table of the results: X.csv (its metadata goes to the sidecar X.json), or X.mat with "
               "--format mat", _table_file(), metavar="X.csv")
FORMAT = Option(("--format",), "the format of the --out table: csv (default; with a JSON sidecar) or mat (MATLAB, one "
                "variable per column and the metadata as JSON text in 'meta'; --out X.mat)", default="csv",
                choices=("csv", "mat"))
PLOT = Option(("--plot",), "figure file (.png, .svg or .pdf)", v.output_file(paths.PLOT), metavar="FIGURE")
UNITS = Option(("--units",), "units of the results: the model's own (default), or physical (Hz, s, um, N, from the "
               "derived scales at the model file's physical values)", default="model", choices=("model", "physical"))
FIGURE_TITLE = Option(("--title",), "the figure's title (default: the model's title, with the values drawn at where "
                      "the figure shows them); '' for none", figure_title, metavar="TEXT")
FIGURE_SIZE = Option(("--size",), "the figure's width and height in inches, each a number in [1, 20] (default: the "
                     "figure type's own)", figure_size, nargs=2, metavar=("W", "H"))
FIGURE_STYLE = Option(("--style",), "paper (default: for print, type sized for a journal page) or screen (larger "
                      "type and lines, the figure a quarter larger, 100 dots per inch)", choices=tuple(STYLES))
FIGURE = (FIGURE_TITLE, FIGURE_SIZE, FIGURE_STYLE)
"""The figure options of every command that draws a figure (:func:`add_figure`); the plot functions take the same
keyword-only ``title``, ``size`` and ``style`` (:mod:`gearsym.plot.style`)."""
JSON = Option(("--json",), "print the result as JSON (non-finite numbers as null)", action="store_true")
CHECK = Option(("--check",), "write nothing: compare with a fresh rendering and exit 1, naming each stale file, if "
               "anything differs", action="store_true")

# --- one flag, several meanings (HOMONYMS) ---------------------------------------------------------

DERIVE_FORMAT = Option(("--format",), "how the equations are printed (default text)", default="text",
                       choices=("text", "latex", "json"))
GENERATE_OUT = Option(("--out",), "output directory (default ./generated)", default="generated", metavar="DIR")
DOC_OUT = Option(("--out",), "file to write, .md (default docs/models.md)", default="docs/models.md", metavar="FILE")
DEMO_OUT = Option(("--out",), "output directory (default ./gearsym-out)", folder, default="gearsym-out", metavar="DIR")
REPRODUCE_OUT = Option(("--out",), "directory of the tables, figures and reproduction.md (default ./reproduction-out)",
                       folder, default="reproduction-out", metavar="DIR")
GRAZING = Option(("--grazing",), "also locate grazing points: where the orbit just touches a switching surface "
                 "(labelled 'grazing <surface>'; one more recorded period per point)", action="store_true")
MESH_QUANTITIES = Option(("--mesh-quantities",), "also measure each orbit per mesh: the table gets max_force_<mesh>, "
                         "K_v_<mesh>, contact_loss_<mesh> and regime_<mesh> columns (a gear train's only)",
                         action="store_true")
ARCLENGTH_STEP = Option(("--step",), "initial arclength step, within the continuation's step bounds [1e-05, 0.3] "
                        "(default 0.02)", arclength_step)
PARAM_STEP = Option(("--step",), "parameter step, a positive number", v.positive, required=True)
CHART_X = Option(("--x",), "the horizontal parameter and its range", named_range, nargs=3,
                 metavar=("PARAM", "A", "B"), required=True)
CHART_Y = Option(("--y",), "the vertical parameter and its range", named_range, nargs=3,
                 metavar=("PARAM", "C", "D"), required=True)
MAP_X = Option(("--x",), "the horizontal axis: NX values of PARAM from A to B", axis, nargs=4,
               metavar=("PARAM", "A", "B", "NX"), required=True)
MAP_Y = Option(("--y",), "the vertical axis: NY values of PARAM from A to B", axis, nargs=4,
               metavar=("PARAM", "A", "B", "NY"), required=True)

LYAPUNOV_DURATION = Option(("--duration",), "averaged over: forcing periods (whole), or model time if autonomous "
                           "(default 5000)", v.positive, default="5000", metavar="T")
TIMESERIES_DURATION = Option(("--duration",), "recorded: forcing periods (whole), or model time if autonomous "
                             "(default 200)", v.positive, default="200", metavar="T")
LYAPUNOV_INTERVAL = Option(("--interval",), "renormalisation interval: forcing periods (whole), or model time if "
                           "autonomous (default: 1 forcing period; autonomous 1, halved for --spectrum until the "
                           "logs' spread per interval is at most -log(eps)/2); a given one is refused beyond that "
                           "spread", v.positive, default=None, metavar="T")
POINCARE_INTERVAL = Option(("--interval",), "integration and renormalisation interval of an autonomous model, model "
                           "time (default 1)", v.positive, default="1", metavar="T")

HOMONYMS: dict[str, str] = {
    "--out": "a CSV table (TABLE) for the analyses; a folder for generate, demo and reproduce; a page for doc",
    "--step": "an arclength step in resonance (ARCLENGTH_STEP), a parameter step in bifurcation (PARAM_STEP)",
    "--x": "PARAM A B in chart (CHART_X), PARAM A B NX in map (MAP_X)",
    "--y": "PARAM C D in chart (CHART_Y), PARAM A B NY in map (MAP_Y)",
    "--transient": "whole forcing periods in the long-time analyses (TRANSIENT_PERIODS), a time in poincare, "
                   "lyapunov and timeseries (TRANSIENT)",
    "--duration": "the span averaged over in lyapunov (LYAPUNOV_DURATION), the span recorded in timeseries "
                  "(TIMESERIES_DURATION)",
    "--format": "how derive prints the equations (DERIVE_FORMAT), the format of the analyses' --out table (FORMAT)",
    "--interval": "the renormalisation interval of lyapunov (LYAPUNOV_INTERVAL), the integration interval of an "
                  "autonomous model in poincare (POINCARE_INTERVAL)",
}
"""The flags that are several options, one per meaning, and what each means."""

__all__ = ["ANALYSIS_DEFAULTS", "FIGURE", "HOMONYMS", "Option", "add", "add_figure", "figure", "given", "resolved"]
