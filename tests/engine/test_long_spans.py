"""Long spans run in pieces of the same grid: the pieces join exactly where it matters, and Ctrl-C is seen."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import gearsym
import gearsym.engine.integrate as integrate
from gearsym.engine.integrate import flow
from gearsym.engine.settings import Settings
from tests.scenarios import INTERRUPTIBLE

ROOT = Path(__file__).parents[2]
ODE = ROOT / "tests" / "data" / "ode"


def test_a_span_in_pieces_equals_one_piece(monkeypatch):
    """A stable orbit with crossings: pieces of 1000 steps against one call, events and sides carried.

    The pieces' grids agree with the whole one to rounding, and each crossing is located to 1e-12
    relative in time (t reaches 150 here), so the two agree to about 1e-10.
    """
    system = gearsym.load_system(ODE / "gate_oscillator.toml", backend="c")
    T = system.forcing_period
    whole = flow(system, [1.0, 0.0], 0.0, 30 * T, steps=30 * 1024, variational=True, record=True, log_events=200)
    monkeypatch.setattr(integrate, "CHUNK_STEPS", 1000)
    pieces = flow(system, [1.0, 0.0], 0.0, 30 * T, steps=30 * 1024, variational=True, record=True, log_events=200)
    assert pieces.events == whole.events == len(whole.event_log) and pieces.steps == whole.steps
    np.testing.assert_allclose(pieces.samples, whole.samples, rtol=0, atol=1e-9)
    np.testing.assert_allclose(pieces.monodromy, whole.monodromy, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(pieces.event_log, whole.event_log, rtol=0, atol=1e-9)


def test_the_last_sliver_of_an_adaptive_span_is_taken_not_called_an_underflow():
    system = gearsym.load_system(ODE / "gate_oscillator.toml", backend="c")
    out = flow(system, [1.0, 0.5], 0.25, 0.25 + 1e-15, steps=1, settings=Settings(method="dp45"))
    np.testing.assert_allclose(out.y, [1.0, 0.5], atol=1e-14)


# The command line, with a line on standard error once the first piece of an integration has run: the signal
# below is sent when the run is in its long integration, whatever the machine's load (not after a guessed time).
ANNOUNCING = """
import sys
import gearsym.engine.integrate as integrate
from gearsym.cli.main import main

real, said = integrate._raise_for, []

def announced(*args, **kwargs):
    real(*args, **kwargs)
    if not said:
        said.append(True)
        print("test: integrating", file=sys.stderr, flush=True)

integrate._raise_for = announced
sys.exit(main(sys.argv[1:]))
"""


def test_ctrl_c_stops_a_long_integration_promptly(tmp_path):
    """2**24 steps per period over a 100-period transient would take minutes; SIGINT ends it at once."""
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err_file:
        proc = subprocess.Popen([sys.executable, "-c", ANNOUNCING, "periodic", "neither_shaft", "--steps",
                                 str(2**24)], stdout=subprocess.PIPE, stderr=err_file, text=True, cwd=ROOT,
                                **INTERRUPTIBLE)
        try:
            deadline = time.monotonic() + 300
            while "test: integrating" not in err_path.read_text() and proc.poll() is None \
                    and time.monotonic() < deadline:
                time.sleep(0.05)
            assert proc.poll() is None, f"the run ended before it could be interrupted: {err_path.read_text()}"
            assert "test: integrating" in err_path.read_text(), "the integration did not start within 300 s"
            sent = time.monotonic()
            proc.send_signal(signal.SIGINT)
            out, _ = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    err = err_path.read_text()
    assert time.monotonic() - sent < 10
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
