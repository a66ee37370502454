"""Each option that several commands take is one declaration (gearsym/cli/options.py), the same everywhere.

The parser of every sub-command is walked: an option that appears in two
commands must come from a declaration of gearsym.cli.options, with the same
kind, type, range (its rule, one object), default, help and metavar in each;
a flag with several meanings is one of the listed homonyms. The ranges are
then checked against what the engine and the analyses accept, and the
defaults in the help against the settings classes.
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import pytest

from gearsym.cli import options as o
from gearsym.cli import validate as v
from gearsym.cli.main import COMMANDS, build_parser, chosen_command

ATTRIBUTES = ("dest", "nargs", "const", "default", "type", "choices", "required", "help", "metavar")


def commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def uses() -> dict[str, list[tuple[str, argparse.Action, object]]]:
    """Each flag (or positional's name) -> (command, its action, the rule the command applies to it)."""
    found = defaultdict(list)
    for name, parser in commands().items():
        rules = {dest: rule for dest, _, rule in parser.get_default("_rules") or ()}
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for flag in action.option_strings or [action.dest]:
                found[flag].append((name, action, rules.get(action.dest)))
    return found


def _comparable(value):
    """A parser's value with each function (a rule, a check, a ``run_*``; lambdas are made anew per parser)
    replaced by its code, so that two builds of one command compare equal exactly when they declare the same."""
    if callable(value) and hasattr(value, "__code__"):
        return ("function", value.__code__)
    if isinstance(value, (list, tuple)):
        return tuple(_comparable(v) for v in value)
    if isinstance(value, dict):
        return {k: _comparable(v) for k, v in value.items()}
    return value


def _declared(parser: argparse.ArgumentParser) -> tuple:
    actions = [(tuple(a.option_strings), type(a).__name__, *(_comparable(getattr(a, k)) for k in ATTRIBUTES))
               for a in parser._actions]
    return parser.prog, parser.description, actions, _comparable(parser._defaults)


def test_a_command_line_naming_one_command_builds_exactly_that_command():
    full = commands()
    assert list(full) == list(COMMANDS), "COMMANDS lists every command, in the help's order"
    for name in COMMANDS:
        sub = next(a for a in build_parser(name)._actions if isinstance(a, argparse._SubParsersAction))
        assert list(sub.choices) == [name]
        assert _declared(sub.choices[name]) == _declared(full[name]), name
    argv = ["--debug", "periodic", "planetary", "--steps", "64", "--set", "omega=0.9", "--json"]
    one, every = (vars(build_parser(c).parse_args(argv)) for c in (chosen_command(argv), None))
    assert _comparable(one) == _comparable(every) and one["model"] == "planetary"


@pytest.mark.parametrize("argv, command", [
    (["periodic", "x"], "periodic"), (["--debug", "poincare"], "poincare"), (["lyapunov", "--debug"], "lyapunov"),
    ([], None), (["--debug"], None), (["perio"], None), (["--help", "periodic"], None), (["-h", "periodic"], None),
    (["--version", "periodic"], None), (["--deb", "periodic"], None), (["--", "periodic"], None)])
def test_only_a_command_named_first_or_after_debug_gets_its_own_parser(argv, command):
    """Anything else before the command (help, version, an abbreviation) takes the full parser, whose help
    lists every command."""
    assert chosen_command(argv) == command


def test_the_help_without_a_command_lists_every_command(capsys):
    with pytest.raises(SystemExit):
        build_parser(chosen_command(["--help"])).parse_args(["--help"])
    captured = capsys.readouterr()
    text = captured.out + captured.err
    assert all(f"    {name}" in text for name in COMMANDS)


def shared() -> dict[str, list]:
    return {flag: found for flag, found in uses().items() if len({c for c, _, _ in found}) > 1}


def test_an_option_of_several_commands_comes_from_one_declaration():
    local = [f"{flag} in {command}" for flag, found in shared().items() for command, action, _ in found
             if not isinstance(getattr(action, "declared", None), o.Option)]
    assert local == [], "declare these in gearsym/cli/options.py: " + ", ".join(local)


def test_a_shared_declaration_is_the_same_option_in_every_command():
    groups = defaultdict(list)
    for flag, found in shared().items():
        for command, action, rule in found:
            groups[id(action.declared)].append((command, action, rule))
    assert len(groups) >= 20
    for found in groups.values():
        first_command, first, first_rule = found[0]
        declared = first.declared
        assert first_rule is declared.rule, f"{declared.flags} in {first_command} applies another rule"
        for command, action, rule in found[1:]:
            assert type(action) is type(first), f"{declared.flags}: {command} and {first_command} differ in kind"
            for key in ATTRIBUTES:
                assert getattr(action, key) == getattr(first, key), \
                    f"{declared.flags}: {key} differs between {command} and {first_command}"
            assert rule is first_rule, f"{declared.flags}: {command} and {first_command} apply different rules"


def test_a_flag_with_several_declarations_is_a_listed_homonym():
    for flag, found in shared().items():
        declarations = {id(action.declared) for _, action, _ in found}
        if len(declarations) > 1:
            assert flag in o.HOMONYMS, f"{flag} is declared {len(declarations)} ways: one option, or a listed homonym"
    several = {flag for flag, found in shared().items() if len({id(a.declared) for _, a, _ in found}) > 1}
    assert set(o.HOMONYMS) == several   # and no homonym listed that is not one


def test_every_declaration_is_used_by_a_command():
    declared = {id(value): name for name, value in vars(o).items() if isinstance(value, o.Option)}
    seen = {id(action.declared) for found in uses().values() for _, action, _ in found if hasattr(action, "declared")}
    assert [name for key, name in declared.items() if key not in seen] == []


def test_the_walk_sees_a_copied_declaration():
    """The check is not blind: a command that copies --steps with another range is found."""
    parser = argparse.ArgumentParser()
    v.option(parser, "--steps", rule=v.whole(1, v.MAX_STEPS), default="1024", help=o.STEPS.help)
    copy = parser._actions[-1]
    assert not isinstance(getattr(copy, "declared", None), o.Option)
    other = argparse.ArgumentParser()
    o.add(other, o.STEPS)
    assert other._actions[-1].declared is o.STEPS and other.get_default("_rules")[0][2] is o.STEPS.rule


# --- the ranges and the defaults ------------------------------------------------------------------

def _accepts(rule, raw) -> bool:
    try:
        rule(raw)
    except v.Invalid:
        return False
    return True


def test_steps_take_exactly_what_the_integrators_take():
    from gearsym.engine.settings import Settings
    from gearsym.errors import SettingsError

    lo, hi = v.MIN_STEPS, v.MAX_STEPS
    for steps in (lo - 1, lo, hi, hi + 1):
        try:
            Settings(steps=steps)
            engine = True
        except SettingsError:
            engine = False
        assert _accepts(o.STEPS.rule, str(steps)) is engine, steps
    assert f"{lo} to {hi}" in o.STEPS.help and lo == 16


@pytest.mark.parametrize("declaration, good, bad", [
    (o.WORKERS, ["1", "256"], ["0", "257", "1.5"]),
    (o.LYAPUNOV_PERIODS, ["0", "20", "100000000"], ["1", "19", "100000001", "-1"]),
    (o.RECORD, ["2", "1000000"], ["1", "1000001"]),
    (o.TRANSIENT_PERIODS, ["0", "100000000"], ["-1", "2.5", "100000001"]),
    (o.TRANSIENT, ["0", "2.5"], ["-1", "inf", "nan"]),
    (o.MAX_PERIOD, ["1", "10000"], ["0", "10001"]),
    (o.DERIVE_BUDGET, ["0.001", "1e6"], ["0", "1e7"]),
])
def test_each_range_is_the_one_its_help_and_docs_give(declaration, good, bad):
    assert all(_accepts(declaration.rule, x) for x in good)
    assert not any(_accepts(declaration.rule, x) for x in bad)


def test_the_defaults_listed_in_the_help_are_the_analyses_own():
    from gearsym.analysis.basins import BasinSettings
    from gearsym.analysis.chart import ChartSettings
    from gearsym.analysis.continuation import ContinuationSettings
    from gearsym.analysis.plane import PlaneSettings
    from gearsym.analysis.sweep import SweepSettings

    settings = {"bifurcation": SweepSettings(), "chart": ChartSettings(), "basins": BasinSettings(),
                "map": PlaneSettings(), "resonance": ContinuationSettings()}
    assert set(settings) == set(o.ANALYSIS_DEFAULTS)
    for command, defaults in o.ANALYSIS_DEFAULTS.items():
        for name, value in defaults.items():
            assert getattr(settings[command], name) == value, (command, name)
    assert "bifurcation 1000, chart 500, basins 300, map 500" in o.TRANSIENT_PERIODS.help
    assert "chart 2, resonance none" in o.SUBHARMONICS.help


def test_an_option_left_out_takes_the_analysis_default(tmp_path):
    """--transient, --record, ... left out: the command's settings hold the analysis's own default."""
    parser = build_parser()
    args = parser.parse_args(["map", "neither_shaft", "--x", "omega", "1", "2", "2", "--y", "zeta", "0.1", "0.2", "2"])
    v.check(args)
    assert args.transient is None and o.resolved(args, "transient") == 500 and o.resolved(args, "record") == 100
    args = parser.parse_args(["basins", "neither_shaft", "--grid", "x_m", "0", "1", "2", "--grid", "x_m_d", "0", "1",
                              "2", "--record", "40"])
    v.check(args)
    assert o.given(args, "transient", "record") == {"record": 40} and o.resolved(args, "transient") == 300


# --- blanks around numbers ------------------------------------------------------------------------

def test_every_number_option_reads_a_number_with_blanks_around_it_as_the_number_itself():
    # `--regime-probes " 3"` is 3, as `--steps " 64"` is 64: a number's surrounding blanks are no part of it, in
    # every option of every command (names and choices are taken as written: `--param " zeta"` is no parameter)
    checked = 0
    for name, parser in commands().items():
        actions = {a.dest: a for a in parser._actions}
        for dest, label, rule in parser.get_default("_rules") or ():
            if actions[dest].nargs is not None or getattr(rule, "outputs", None) is not None:
                continue
            for raw in ("3", "0.5", "-1"):
                if not _accepts(rule, raw) or not isinstance(rule(raw), (int, float)):   # a number rule
                    continue
                for spaced in (f" {raw}", f"{raw} ", f"\t{raw}\n"):
                    assert _accepts(rule, spaced) and rule(spaced) == rule(raw), (name, label, spaced)
                    checked += 1
    assert checked > 100
    assert o.RANGE.rule([" 0.5", "0.6 "]) == (0.5, 0.6)
    assert v.numbers(" 1.1, 0 ") == (1.1, 0.0)
