"""Faults of the command line: bad numbers, bad output paths, failing writes, signals, closed pipes.

Each fault must give its exit code, one line per problem on standard error,
no traceback, nothing on standard output, and no file written, destroyed or
left half-written. The in-process cases call :func:`gearsym.cli.main.main`;
signals and closed pipes need a real process.
"""

import csv
import errno
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import gearsym
from gearsym.cli.main import main
from gearsym.io import atomic
from tests.scenarios import INTERRUPTIBLE

ROOT = Path(__file__).parents[2]
LINEAR = str(ROOT / "tests" / "data" / "ode" / "linear_oscillator.toml")
RES = ["resonance", "neither_shaft", "--range", "0.5", "2.0"]
PER = ["periodic", "neither_shaft"]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A working directory with a good earlier result, a folder and a plain file in it."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "existing.csv").write_text("branch,omega\n0,1.0\n")
    (tmp_path / "existing.json").write_text('{"rows": 1}\n')
    (tmp_path / "adir").mkdir()
    (tmp_path / "side.json").mkdir()
    (tmp_path / "afile").write_text("not a folder\n")
    return tmp_path


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else "dir") for p in sorted(folder.rglob("*"))}


def problem_lines(err: str) -> list[str]:
    """The error report: one line, or a count line and one ``  - `` line per problem."""
    lines = err.strip().splitlines()
    if len(lines) == 1:
        assert lines[0].startswith("gearsym: error: "), lines
        return lines
    assert re.fullmatch(r"gearsym: error: (\d+) problems:", lines[0]), lines
    assert all(line.startswith("  - ") for line in lines[1:]), lines
    assert int(lines[0].split()[2]) == len(lines) - 1
    return lines[1:]


def assert_fault(capsys, argv, code, n_problems, snippets):
    before = snapshot(Path.cwd())
    result = main(argv)
    out, err = capsys.readouterr()
    assert result == code, err
    assert "Traceback" not in err
    assert out == "", "nothing is computed or printed before the inputs are known to be good"
    assert len(problem_lines(err)) == n_problems, err
    for snippet in snippets:
        assert snippet in err, err
    assert snapshot(Path.cwd()) == before, "a fault must not write, destroy or leave a file"


FAULTS = {
    # numbers that reach the model
    "set-omega-zero": ([*PER, "--set", "omega=0"], 2, 1, ["omega = 0.0 must be positive"]),
    "set-omega-zero-ode": (["periodic", LINEAR, "--set", "omega=0"], 2, 1, ["the forcing period 2*pi/omega is undefined at these parameters; it must be positive and finite"]),
    "set-omega-underflows": ([*PER, "--set", "omega=1e-320"], 2, 1,
                             ["gives a forcing period of inf; it must be finite and positive"]),
    "set-nan": ([*PER, "--set", "omega=nan"], 2, 1, ["--set 'omega=nan': the value must be a finite number"]),
    "set-inf": ([*PER, "--set", "zeta=-inf"], 2, 1, ["--set 'zeta=-inf': the value must be a finite number"]),
    "set-no-equals": ([*PER, "--set", "omega"], 2, 1, ["--set 'omega' is not of the form name=number"]),
    "set-not-a-number": ([*PER, "--set", "omega=fast"], 2, 1, ["the value must be a number, not 'fast'"]),
    "set-twice": ([*PER, "--set", "omega=1", "--set", "omega=2"], 2, 1, ["'omega' is set twice"]),
    "set-unknown-name": (["periodic", LINEAR, "--set", "gamma=1"], 2, 1, ["'gamma' is not a parameter"]),
    # continuation step
    "step-nan": ([*RES, "--step", "nan"], 2, 1, ["--step must be a finite number, not 'nan'"]),
    "step-zero": ([*RES, "--step", "0"], 2, 1, ["--step must be a positive number in [1e-05, 0.3], not '0'"]),
    "step-negative": ([*RES, "--step", "-0.02"], 2, 1, ["--step must be a positive number in [1e-05, 0.3]"]),
    "step-too-large": ([*RES, "--step", "5"], 2, 1, ["not '5'"]),
    "step-text": ([*RES, "--step", "small"], 2, 1, ["--step must be a number, not 'small'"]),
    # period multiples
    "subharmonics-zero-negative": ([*RES, "--subharmonics", "0,-2"], 2, 2,
                                   ["'0' is not a power of two", "'-2' is not a power of two"]),
    "subharmonics-odd": ([*RES, "--subharmonics", "2,3"], 2, 1, ["'3' is not a power of two in [2, 1024]"]),
    "subharmonics-gap": ([*RES, "--subharmonics", "4"], 2, 1, ["4 needs 2 as well"]),
    "subharmonics-one": ([*RES, "--subharmonics", "1"], 2, 1, ["'1' is not a power of two"]),
    "multiple-zero": ([*PER, "--multiple", "0"], 2, 1, ["--multiple must be a whole number in [1, 1024], not '0'"]),
    # an option no command has: the pointer names the command's own help
    "unknown-option": ([*PER, "--bogus"], 2, 1, ["unrecognized arguments: --bogus (see 'gearsym periodic --help')"]),
    "unknown-command": (["periodc"], 2, 1, ["invalid choice: 'periodc'", "(see 'gearsym --help')"]),
    "multiple-negative": ([*PER, "--multiple", "-2"], 2, 1, ["not '-2'"]),
    "multiple-fraction": ([*PER, "--multiple", "1.5"], 2, 1, ["--multiple must be a whole number"]),
    # step counts
    "steps-zero": ([*PER, "--steps", "0"], 2, 1, ["--steps must be a whole number in [16, 16777216], not '0'"]),
    "steps-too-few": ([*PER, "--steps", "8"], 2, 1, ["--steps must be a whole number in [16, 16777216], not '8'"]),
    "steps-wraps-c-int": ([*RES, "--steps", "4294967297"], 2, 1, ["not '4294967297'"]),
    "steps-times-multiple": ([*PER, "--steps", "1048576", "--multiple", "32"], 2, 1,
                             ["--steps * --multiple = 33554432 RK4 steps per orbit"]),
    "steps-times-subharmonic": ([*RES, "--steps", "8388608", "--subharmonics", "2,4"], 2, 1,
                                ["the largest --subharmonics = 33554432"]),
    # ranges
    "range-equal": (["resonance", "neither_shaft", "--range", "1", "1"], 2, 1, ["--range A and B must differ"]),
    "range-nan": (["resonance", "neither_shaft", "--range", "nan", "2"], 2, 1, ["--range A must be a finite number"]),
    "range-inf": (["resonance", "neither_shaft", "--range", "1", "inf"], 2, 1, ["--range B must be a finite number"]),
    "range-text": (["resonance", "neither_shaft", "--range", "a", "b"], 2, 2, ["A must be a number", "B must be"]),
    "range-end-outside-the-model": (["resonance", "neither_shaft", "--range", "0", "2"], 2, 1,
                                    ["--range: at omega = 0: omega = 0.0 must be positive"]),
    "range-end-no-period": (["resonance", LINEAR, "--range", "0", "1"], 2, 1,
                            ["--range: at omega = 0: the forcing period 2*pi/omega is undefined"]),
    "range-missing": (["resonance", "neither_shaft"], 2, 1, ["the following arguments are required: --range"]),
    "range-one-value": (["resonance", "neither_shaft", "--range", "1"], 2, 1, ["expected 2 arguments"]),
    "autonomous-model": (["resonance", str(ROOT / "tests" / "data" / "ode" / "lorenz.toml"), "--range", "1", "2",
                          "--param", "sigma"], 2, 1,
                         ["at these parameters, the model has no forcing period; periodic solutions need a forced model"]),
    "param-unknown": (["resonance", LINEAR, "--range", "0.5", "1.5", "--param", "nosuch"], 2, 1,
                      ["--param 'nosuch' is not a parameter of this model"]),
    # a --set name of 5000 characters is cut in its line, as every other echoed value is (it was printed whole)
    "set-name-very-long": ([*PER, "--set", "a" * 5000 + "=1"], 2, 1,
                           ["'" + "a" * 56 + "... is not a parameter of this model (parameters: omega,"]),
    # output paths, checked before computing
    "out-directory": ([*RES, "--out", "adir"], 2, 1, ["--out 'adir': is a directory"]),
    "out-parent-missing": ([*RES, "--out", "missing/x.csv"], 2, 1, ["the folder 'missing' does not exist"]),
    "out-parent-is-a-file": ([*RES, "--out", "afile/x.csv"], 2, 1, ["'afile' is not a directory"]),
    "out-suffix": ([*RES, "--out", "curve.txt"], 2, 1, ["--out 'curve.txt': the suffix must be .csv, not '.txt'"]),
    "out-sidecar-is-a-directory": ([*RES, "--out", "side.csv"], 2, 1, ["its sidecar 'side.json' is a directory"]),
    "out-device": ([*RES, "--out", "/dev/null"], 2, 2, ["needs the suffix .csv", "exists and is not a regular file"]),
    "plot-no-suffix": ([*RES, "--plot", "foo"], 2, 1, ["--plot 'foo': the name needs the suffix .png, .svg or .pdf"]),
    "plot-unknown-suffix": ([*RES, "--plot", "foo.jpg"], 2, 1, ["the suffix must be .png, .svg or .pdf, not '.jpg'"]),
    "plot-directory": ([*RES, "--plot", "adir"], 2, 1, ["--plot 'adir': is a directory"]),
    "bad-input-keeps-the-earlier-result": ([*RES, "--out", "existing.csv", "--step", "0"], 2, 1, ["--step"]),
    "generate-out-is-a-file": (["generate", "kahraman_sdof", "--out", "afile"], 2, 1,
                               ["--out 'afile': is an existing file, not a directory"]),
    "generate-unknown-models": (["generate", "nope1", "nope2"], 2, 2, ["'nope1' is neither", "'nope2' is neither"]),
    "demo-out-is-a-file": (["demo", "--out", "afile"], 2, 1, ["--out 'afile': is an existing file"]),
    "demo-out-under-a-file": (["demo", "--out", "afile/sub"], 2, 1, ["cannot create it: 'afile' is a file"]),
    "doc-out-directory": (["doc", "models", "--out", "adir"], 2, 1, ["--out 'adir': is a directory"]),
    "doc-out-parent-missing": (["doc", "models", "--out", "missing/models.md"], 2, 1, ["'missing' does not exist"]),
    "doc-out-suffix": (["doc", "models", "--out", "models.txt"], 2, 1, ["the suffix must be .md"]),
    # models, options and argparse's own errors
    "unknown-model-and-bad-step": (["resonance", "nosuch", "--range", "0.5", "2", "--step", "nan"], 2, 2,
                                   ["'nosuch' is neither a built-in model", "--step must be a finite number"]),
    "option-malformed": (["derive", "neither_shaft", "--option", "mesh_damping"], 2, 1,
                         ["--option 'mesh_damping' is not of the form key=value"]),
    "events-choice": ([*PER, "--events", "sometimes"], 2, 1, ["invalid choice: 'sometimes'"]),
    "format-choice": (["derive", "neither_shaft", "--format", "yaml"], 2, 1, ["invalid choice: 'yaml'"]),
    "unknown-flag": ([*PER, "--bogus"], 2, 1, ["unrecognized arguments: --bogus"]),
    "no-command": ([], 2, 1, ["the following arguments are required: COMMAND"]),
    "every-problem-at-once": (["resonance", "neither_shaft", "--range", "1", "1", "--step", "0", "--subharmonics",
                               "0,-2,4", "--steps", "4294967297", "--set", "omega=nan", "--out", "nodir/x.csv",
                               "--plot", "foo"], 2, 9, ["A and B must differ", "--plot 'foo'", "'nodir'"]),
}


@pytest.mark.parametrize("argv, code, n_problems, snippets", FAULTS.values(), ids=FAULTS.keys())
def test_fault(workdir, capsys, argv, code, n_problems, snippets):
    assert_fault(capsys, argv, code, n_problems, snippets)


def test_unwritable_folder_simulated(workdir, capsys, monkeypatch):
    """The refusal of the working folder itself, simulated; the real refusal of another folder follows."""
    real = os.access
    monkeypatch.setattr(os, "access", lambda path, mode, **kw: False if Path(path) == Path(".") else real(path, mode))
    assert_fault(capsys, [*RES, "--out", "x.csv"], 2, 1, ["--out 'x.csv': the folder '.' is not writable"])


def test_unwritable_folder(workdir, capsys, unwritable_dir):
    """A folder nobody may write, root included (tests/conftest.py)."""
    assert_fault(capsys, [*RES, "--out", str(unwritable_dir / "x.csv")], 2, 1,
                 [f"the folder '{unwritable_dir}' is not writable"])


# --- writes that fail ------------------------------------------------------------------------------

def _full_disk(fd, data):
    os.write(fd, bytes(data)[: len(data) // 2])  # half of it lands, as on a disk that fills up
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_full_disk_keeps_the_earlier_table(workdir, capsys, monkeypatch):
    monkeypatch.setattr(atomic, "_write_fd", _full_disk)
    before = snapshot(workdir)
    code = main(["resonance", LINEAR, "--range", "0.5", "1.5", "--step", "0.1", "--out", "existing.csv"])
    out, err = capsys.readouterr()
    assert code == 2 and "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("gearsym")]
    assert errors == ["gearsym: error: cannot write existing.csv: No space left on device "
                      "(the previous file is unchanged)"]
    assert "branch 0 (1T)" in out  # the curve was computed; only the write failed
    assert snapshot(workdir) == before  # the old table and sidecar intact, no temporary file left


def test_full_disk_while_generating_leaves_no_file(workdir, capsys, monkeypatch):
    monkeypatch.setattr(atomic, "_write_fd", _full_disk)
    code = main(["generate", "kahraman_sdof", "--out", "gen"])
    out, err = capsys.readouterr()
    assert code == 2 and "Traceback" not in err
    assert [line for line in err.splitlines() if line.startswith("gearsym:")] == [
        f"gearsym: error: cannot write {Path('gen/kahraman_sdof/README.md')}: No space left on device "
        "(nothing was written)"]
    assert [p for p in (workdir / "gen").rglob("*") if p.is_file()] == []


def test_json_output_is_strict_json_with_null_for_non_finite(workdir, capsys):
    code = main([*PER, "--set", "T=1e308", "--json"])   # (at 1e300 the orbit is found: the norms do not overflow)
    out, err = capsys.readouterr()
    assert code == 3 and "Traceback" not in err
    assert err.strip().splitlines() == ["gearsym: error: no periodic solution found: diverged: the integration "
                                        "diverged near t = 0 (the state left the finite numbers)"]

    def refuse(name):
        raise AssertionError(f"{name} is not JSON")
    data = json.loads(out, parse_constant=refuse)
    assert data["converged"] is False and data["residual"] is None and data["amplitude"] is None
    assert data["state"] == [None, None]
    assert "NaN" not in out and "Infinity" not in out


# --- --debug and internal errors -------------------------------------------------------------------

@pytest.mark.parametrize("argv", [["--debug", *RES, "--step", "0"], [*RES, "--step", "0", "--debug"]],
                         ids=["before", "after"])
def test_debug_shows_the_traceback_of_a_user_error(workdir, capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "gearsym.errors.UsageError" in err
    assert err.strip().splitlines()[-1] == "gearsym: error: --step must be a positive number in [1e-05, 0.3], not '0'"


def _bug():
    raise RuntimeError("boom\nsecond line")


@pytest.mark.parametrize("debug", [False, True])
def test_an_internal_error_is_one_line_without_debug(workdir, capsys, monkeypatch, debug):
    import gearsym.models

    monkeypatch.setattr(gearsym.models, "builtin_models", _bug)
    assert main(["models", *(["--debug"] if debug else [])]) == 1
    err = capsys.readouterr().err
    if debug:
        assert "Traceback (most recent call last)" in err and "in _bug" in err
        assert err.strip().splitlines()[-1] == "gearsym: internal error: RuntimeError: boom"
    else:
        assert err.strip().splitlines() == [
            "gearsym: internal error: RuntimeError: boom (run with --debug for the traceback)"]


# --- real processes: signals and standard output ---------------------------------------------------

def gearsym_process(*args, cwd, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "gearsym.cli.main", *args], cwd=cwd, **INTERRUPTIBLE, **kwargs)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupt_saves_the_points_traced_so_far(tmp_path, sig):
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err_file:
        proc = gearsym_process("resonance", "neither_shaft", "--range", "0.5", "2.0", "--subharmonics", "2",
                               "--out", "X.csv", cwd=tmp_path, stdout=subprocess.PIPE, stderr=err_file, text=True,
                               env=dict(os.environ, GEARSYM_PROGRESS="lines"))
        try:
            deadline = time.monotonic() + 300
            while " points, " not in err_path.read_text() and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            assert proc.poll() is None, "the run ended before it could be interrupted"
            proc.send_signal(sig)
            out, _ = proc.communicate(timeout=300)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    err = err_path.read_text()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    match = re.fullmatch(r"gearsym: interrupted after (\d+) points on (\d+) branch\(es\); saved to X\.csv, X\.json",
                         last)
    assert match, last
    with open(tmp_path / "X.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == int(match.group(1)) >= 1
    assert all(float(r["omega"]) >= 0.5 and float(r["amplitude"]) > 0 for r in rows)
    meta = json.loads((tmp_path / "X.json").read_text())
    assert meta["complete"] is False and meta["rows"] == len(rows)
    assert "interrupted" in [b["end"]["reason"] for b in meta["branches"] if b["end"]]
    assert "interrupted" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X.csv", "X.json", "stderr.txt"]


@pytest.mark.parametrize("args", [("models",), ("derive", "both_shafts", "--format", "json")],
                         ids=["models", "derive-json"])
def test_a_closed_pipe_ends_quietly(tmp_path, args):
    proc = gearsym_process(*args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader goes away before anything is written, as `| head -1` may
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=300) in (0, 141)
    assert err == ""


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_standard_output_that_cannot_be_written(tmp_path):
    with open("/dev/full", "w") as full:
        proc = gearsym_process("models", cwd=tmp_path, stdout=full, stderr=subprocess.PIPE, text=True)
        _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2
    assert err.splitlines() == ["gearsym: error: cannot write to standard output: No space left on device"]


def test_version_and_help_exit_0(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"gearsym {gearsym.__version__}"
    assert main(["resonance", "--help"]) == 0
    assert "--subharmonics" in capsys.readouterr().out


def test_an_interrupt_while_the_command_line_imports_is_exit_130_without_a_traceback(monkeypatch, capsys):
    """SIGTERM 0.3 s after `gearsym map` started arrived while gearsym.cli.validate was being imported, outside
    the handler: a KeyboardInterrupt traceback and exit -2 (death by SIGINT). The import now runs inside it."""
    import builtins

    real_import = builtins.__import__

    def interrupted(name, globals=None, locals=None, fromlist=(), level=0):
        if name == "gearsym.cli" and fromlist and "validate" in fromlist:
            raise KeyboardInterrupt
        return real_import(name, globals, locals, fromlist, level)

    monkeypatch.setattr(builtins, "__import__", interrupted)
    assert main(["models"]) == 130
    captured = capsys.readouterr()
    assert captured.err.strip() == "gearsym: interrupted" and captured.out == ""


# --- a closed standard output, a figure that cannot be written ------------------------------------

def test_closed_standard_output_is_a_user_error(capsys, monkeypatch):
    import sys

    monkeypatch.setattr(sys, "stdout", None)
    assert main(["models"]) == 2
    assert "cannot write to standard output: it is closed" in capsys.readouterr().err


def test_a_figure_that_cannot_be_written_keeps_the_table_and_says_so(tmp_path, capsys, monkeypatch):
    import gearsym.plot.resonance as figure

    def full_disk(*args, **kwargs):
        raise gearsym.errors.OutputError("'curve.png': no space left on device")

    monkeypatch.setattr(figure, "plot_resonance", full_disk)
    out, plot = tmp_path / "curve.csv", tmp_path / "curve.png"
    model = Path(__file__).parents[1] / "data" / "ode" / "linear_oscillator.toml"
    code = main(["resonance", str(model), "--range", "0.8", "1.2", "--out", str(out), "--plot", str(plot)])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "no space left on device" in err and f"written all the same: {out}" in err
    assert out.exists() and out.with_suffix(".json").exists() and not plot.exists()
