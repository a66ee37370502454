"""The ``gearsym`` command: thin argument parsing over the Python API.

Exit codes (docs/cli.md): 0 success; 1 a stale ``--check`` or an internal
error (a gearsym bug); 2 a user error (bad input, an unusable output path, an
output that cannot be written); 3 no solution found; 130 interrupted (Ctrl-C
or SIGTERM); 141 standard output closed early (``gearsym models | head -1``).

Every :class:`~gearsym.errors.GearsymError` is printed as one line per
problem on standard error. No traceback is shown unless ``--debug`` is given,
before or after the command name. Every line, the traceback's included, is
written by :func:`gearsym.io.terminal.say`.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from gearsym.errors import GearsymError, Interrupted, OutputError, UsageError, printable
from gearsym.io.terminal import say

EXIT_INTERNAL = 1
EXIT_INTERRUPTED = 130
EXIT_PIPE = 141


NEGATIVE = re.compile(r"^-(\.?\d|inf|nan)", re.ASCII | re.IGNORECASE)
"""A word that is a value, not an option, though it begins with ``-``: a negative number in any form
(``-1e-3``, ``-.5``, ``-1,2`` for ``--y0``, ``-inf``, which the rules then refuse by name). argparse's own
test takes only ``-1`` and ``-1.5``, so ``--range -1e-3 1`` was "expected 2 arguments"."""


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors as one-line :class:`UsageError` instead of usage text and ``exit(2)``,
    and every negative number taken as a value (:data:`NEGATIVE`)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE
        self.help_of = self.prog   # whose --help an error points to (the command's, once one is chosen)

    def error(self, message: str):
        raise UsageError(f"{message} (see '{self.help_of} --help')")

    def _print_message(self, message: str, file=None) -> None:
        """``--help`` and ``--version`` text, through :func:`~gearsym.io.terminal.say` like every other line."""
        if message:
            say(message, stream=file if file is not None else sys.stderr, end="")


COMMANDS: dict[str, tuple[str, str]] = {
    "models": ("gearsym.cli.commands", "add_models"),
    "derive": ("gearsym.cli.commands", "add_derive"),
    "generate": ("gearsym.cli.commands", "add_generate"),
    "periodic": ("gearsym.cli.commands", "add_periodic"),
    "resonance": ("gearsym.cli.commands", "add_resonance"),
    "map": ("gearsym.cli.scale", "add_map"),
    "demo": ("gearsym.cli.commands", "add_demo"),
    "doc": ("gearsym.cli.commands", "add_doc"),
    "bifurcation": ("gearsym.cli.bifurcation", "add_bifurcation"),
    "poincare": ("gearsym.cli.chaos", "add_poincare"),
    "lyapunov": ("gearsym.cli.chaos", "add_lyapunov"),
    "timeseries": ("gearsym.cli.chaos", "add_timeseries"),
    "chart": ("gearsym.cli.charts", "add_chart"),
    "basins": ("gearsym.cli.charts", "add_basins"),
    "reproduce": ("gearsym.cli.reproduce", "add_reproduce"),
    "doctor": ("gearsym.cli.doctor", "add_doctor"),
}
"""Every command, in the order ``gearsym --help`` lists them: the module and the function that registers it.

A command line that names one of them builds (and imports) that command alone (:func:`build_parser`)."""


def chosen_command(argv: Sequence[str]) -> str | None:
    """The command ``argv`` names, if it is one of :data:`COMMANDS` and only ``--debug`` comes before it.

    Anything else before it (``--help``, ``--version``, an abbreviation, ``--``) gives ``None``: the full parser."""
    for word in argv:
        if word != "--debug":
            return word if word in COMMANDS else None
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of the ``gearsym`` command line: with every command, or with ``command`` alone.

    A parser with one command parses a command line naming it exactly as the full parser does (the other
    commands only add choices argparse never reaches), without importing or building the others: a cached
    command starts sooner (docs/performance.md). Anything else (``--help``, an unknown command) gets them all.
    """
    import importlib

    from gearsym._version import __version__
    from gearsym.cli import options as o

    parser = _Parser(prog="gearsym",
                     description="Derive, generate and analyse the equations of motion of gear trains.")
    parser.add_argument("--version", action="version", version=f"gearsym {__version__}")
    o.add(parser, o.DEBUG)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    if command is not None:   # what argparse leaves over (unrecognized arguments) is the command's
        parser.help_of = f"gearsym {command}"
    for name in [command] if command is not None else COMMANDS:
        module, function = COMMANDS[name]
        getattr(importlib.import_module(module), function)(sub)
    for name, parsed in sub.choices.items():
        o.add(parsed, o.DEBUG)   # --derive-budget SECONDS: every command that loads a model (docs/derivation.md)
        if name != "models":
            o.add(parsed, o.DERIVE_BUDGET)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    with _sigterm_as_interrupt(), _guarded_stdout():
        return _run(argv)


def _run(argv: list[str]) -> int:
    debug = "--debug" in argv
    try:
        from gearsym.cli import validate   # inside: a Ctrl-C or SIGTERM during the imports is "interrupted" too

        try:
            args = build_parser(chosen_command(argv)).parse_args(argv)
        except SystemExit as done:  # --help, --version
            return done.code if isinstance(done.code, int) else 0
        debug = bool(getattr(args, "debug", False))
        validate.check(args)
        args.argv = ["gearsym", *argv]
        from gearsym.budget import derivation_settings

        with _warnings_as_lines(debug), derivation_settings(budget=getattr(args, "derive_budget", None),
                                                            progress=not getattr(args, "quiet", False),
                                                            environment=True):
            code = int(args.run(args) or 0)
        sys.stdout.flush()
        return code
    except _StdoutClosed:
        return EXIT_PIPE
    except Interrupted as err:
        _traceback(debug)
        _report(str(err), prefix="gearsym: ")
        return EXIT_INTERRUPTED
    except GearsymError as err:
        _traceback(debug)
        _report(str(err))
        return err.exit_code
    except KeyboardInterrupt:
        _traceback(debug)
        _report("interrupted", prefix="gearsym: ")
        return EXIT_INTERRUPTED
    except Exception as err:
        _traceback(debug)
        detail = f"{type(err).__name__}: {err}".splitlines()[0] if str(err) else type(err).__name__
        _report(f"internal error: {detail}" + ("" if debug else " (run with --debug for the traceback)"),
                prefix="gearsym: ")
        return EXIT_INTERNAL


def _report(text: str, *, prefix: str = "gearsym: error: ") -> None:
    try:
        say(prefix + text, err=True)
    except OSError:
        pass


@contextmanager
def _warnings_as_lines(debug: bool) -> Iterator[None]:
    """A warning that reaches the command line is one printable line, once per message, never Python's raw
    two-line form with a source path.

    The analyses handle or silence the warnings they expect (an overflow the integrator reports as a
    divergence, say); this is the net under them. With ``--debug`` warnings show as Python shows them.
    """
    if debug:
        yield
        return
    seen: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = f"{category.__name__}: {message}"
        if text not in seen:
            seen.add(text)
            _report(f"{printable(text)} (run with --debug to see where)", prefix="gearsym: warning: ")

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def _traceback(debug: bool) -> None:
    if debug:
        _report(traceback.format_exc().rstrip("\n"), prefix="")


# --- signals ---------------------------------------------------------------------------------------

def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM takes the path of Ctrl-C (KeyboardInterrupt) while the command runs."""
    if not hasattr(signal, "SIGTERM") or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


# --- standard output -------------------------------------------------------------------------------

class _StdoutClosed(Exception):
    """Control flow, not an error: the reader of standard output went away (EPIPE), so stop quietly."""


class _GuardedStream:
    """``sys.stdout`` whose write errors say what they are.

    EPIPE (``gearsym models | head -1``) becomes :class:`_StdoutClosed`; any
    other failure (a full disk behind ``> file``) an :class:`OutputError`. In
    both cases file descriptor 1 is first pointed at the null device, so the
    interpreter's final flush cannot fail again: the recipe of the Python
    documentation for SIGPIPE (``signal`` module, "Note on SIGPIPE").
    """

    def __init__(self, stream) -> None:
        self._stream = stream

    def _call(self, name: str, *args):
        try:
            return getattr(self._stream, name)(*args)
        except BrokenPipeError:
            self._silence()
            raise _StdoutClosed from None
        except OSError as err:
            self._silence()
            raise OutputError(f"cannot write to standard output: {err.strerror or err}") from None

    def _silence(self) -> None:
        try:
            fd = self._stream.fileno()
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, fd)
            os.close(devnull)
        except (AttributeError, OSError, ValueError):  # no file descriptor (e.g. captured in tests)
            pass

    def write(self, text: str) -> int:
        return self._call("write", text)

    def flush(self) -> None:
        self._call("flush")

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


class _ClosedStream:
    """Standard output that was closed before gearsym started (``gearsym models >&-``)."""

    def write(self, text: str) -> int:
        raise OutputError("cannot write to standard output: it is closed")

    def flush(self) -> None:
        pass


@contextmanager
def _guarded_stdout() -> Iterator[None]:
    original = sys.stdout
    sys.stdout = _GuardedStream(original) if original is not None else _ClosedStream()
    try:
        yield
    finally:
        sys.stdout = original


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
