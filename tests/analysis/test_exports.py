"""The chaos tools are public names of gearsym, imported lazily and without the symbolic stack."""

import subprocess
import sys
from pathlib import Path

import pytest

import gearsym

ROOT = Path(__file__).parents[2]
NAMES = ("shoot", "resonance_curve", "simulate", "bifurcation_diagram", "poincare", "lyapunov", "timeseries",
         "classify", "SweepSettings", "PoincareSettings", "LyapunovSettings", "ClassifySettings", "TimeSeriesSettings")


@pytest.mark.parametrize("name", NAMES)
def test_public_name(name):
    assert name in gearsym.__all__ and callable(getattr(gearsym, name))


def test_the_chaos_tools_load_no_symbolic_stack():
    code = ("import sys, gearsym; " + "; ".join(f"gearsym.{n}" for n in NAMES) +
            "; import gearsym.plot.bifurcation, gearsym.plot.poincare, gearsym.plot.timeseries"
            "; print(' '.join(m for m in ('sympy', 'jinja2') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "", f"loaded: {out.stdout.strip()}"


def test_pandas_reads_a_table_as_it_is(tmp_path):
    pandas = pytest.importorskip("pandas")
    from gearsym.io.tables import write_table

    path, _ = write_table(tmp_path / "t.csv", ["sweep", "omega", "sample", "x"], [["up", 0.5, 0, 1.25],
                                                                                 ["up", 0.6, None, float("nan")]], {})
    frame = pandas.read_csv(path)
    assert list(frame.columns) == ["sweep", "omega", "sample", "x"] and frame["x"].isna().tolist() == [False, True]
