"""Findings of a probe of the chaos tools as a new user runs them: each test failed before its fix."""

import csv
import json

import numpy as np
import pytest

from gearsym.analysis import poincare as poincare_module
from gearsym.cli.main import main
from tests.scenarios import ODE

GATE = str(ODE / "gate_oscillator.toml")
LORENZ = str(ODE / "lorenz.toml")


def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def interrupt_on_call(monkeypatch, module, name, call):
    """Make ``module.name`` raise KeyboardInterrupt on its ``call``-th use (1-based)."""
    real = getattr(module, name)
    count = [0]

    def wrapped(*args, **kwargs):
        count[0] += 1
        if count[0] == call:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapped)


def test_an_interrupted_poincare_map_saves_its_points_and_says_they_are_partial(tmp_path, capsys, monkeypatch):
    # periodic_flow's first use is the first section interval (the transient goes through ``advance``)
    interrupt_on_call(monkeypatch, poincare_module, "periodic_flow", 6)
    out, fig = tmp_path / "p.csv", tmp_path / "p.png"
    code = main(["poincare", GATE, "--points", "50", "--transient", "10", "--out", str(out), "--plot", str(fig)])
    err = capsys.readouterr().err
    assert code == 130
    side = out.with_suffix(".json")
    assert err.strip().splitlines()[-1] == f"gearsym: interrupted after 5 section points; saved to {out}, {side}, {fig}"
    rows = rows_of(out)
    assert [r["point"] for r in rows] == ["0", "1", "2", "3", "4"]
    meta = json.loads(side.read_text())
    assert meta["complete"] is False and meta["interrupted"] is True and meta["rows"] == 5
