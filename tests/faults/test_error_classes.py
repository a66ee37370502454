"""Bad input is a ValueError (a wrong type also a TypeError); no solution is a RuntimeError; as docs/api.md says.

Each error is raised through the public API, the way a numpy or scipy user
would meet it, and caught by the built-in class alone
(``pytest.raises(ValueError, match=...)``); the classes that must *not* be a
``ValueError`` (a divergent integration, an interrupt, an unwritable result)
are checked not to be. The table of docs/api.md is read back and compared
with the classes.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym import errors
from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
from gearsym.analysis.lyapunov import LyapunovSettings
from gearsym.analysis.poincare import PoincareSettings
from gearsym.analysis.shooting import shoot
from gearsym.analysis.bifurcation import bifurcation_diagram
from gearsym.analysis.sweep import SweepSettings
from gearsym.engine.settings import Settings

ROOT = Path(__file__).parents[2]
DATA = ROOT / "tests" / "data"
LINEAR = DATA / "ode" / "linear_oscillator.toml"
LORENZ = DATA / "ode" / "lorenz.toml"


@pytest.fixture(scope="module")
def linear():
    return gearsym.load_system(str(LINEAR))


# --- bad values: ValueError ------------------------------------------------------------------------

def test_an_unknown_model_is_a_value_error():
    with pytest.raises(ValueError, match="is neither a built-in model"):
        gearsym.load_train("no_such_model")


def test_a_model_file_with_problems_is_a_value_error():
    with pytest.raises(ValueError, match="5 problems") as info:
        gearsym.load_train(str(DATA / "bad" / "many_problems.toml"))
    assert isinstance(info.value, errors.ModelFileError) and not isinstance(info.value, TypeError)


def test_an_unknown_option_is_a_value_error():
    with pytest.raises(ValueError, match="'warp' is not an option"):
        gearsym.load_train("neither_shaft", options={"warp": "9"})


def test_a_parameter_outside_its_domain_is_a_value_error(linear):
    with pytest.raises(ValueError, match="omega") as info:
        linear.with_params(omega=-1.0)
    assert isinstance(info.value, errors.ParameterError)
    with pytest.raises(ValueError, match="not a parameter"):
        linear.with_params(warp=1.0)


def test_a_start_state_that_is_not_finite_is_a_value_error(linear):
    with pytest.raises(ValueError, match="finite"):
        gearsym.simulate(linear, [np.nan, 0.0], t_span=(0.0, 1.0))


@pytest.mark.parametrize("make, message", [
    (lambda: Settings(steps=8), r"steps must be a whole number in \[16, 16777216\], not 8"),
    (lambda: Settings(method="rk45"), "method = 'rk45' is not one of rk4, dp45"),
    (lambda: Settings(rtol=2.0), "rtol must be a positive finite number below 1"),
    (lambda: ContinuationSettings(step=-1.0), "step"),
    (lambda: PoincareSettings(points=0), r"points must be a whole number in \[1, 10000000\]"),
    (lambda: LyapunovSettings(duration=-5.0), "duration"),
])
def test_a_setting_out_of_range_is_a_value_error_not_a_type_error(make, message):
    with pytest.raises(ValueError, match=message) as info:
        make()
    assert isinstance(info.value, errors.SettingsError) and not isinstance(info.value, TypeError)


def test_an_unforced_model_asked_for_a_periodic_orbit_is_a_value_error():
    lorenz = gearsym.load_system(str(LORENZ))
    with pytest.raises(ValueError, match="forcing period"):
        shoot(lorenz)


def test_a_bad_command_line_value_is_a_value_error():
    from gearsym.cli import validate
    from gearsym.cli.main import build_parser

    args = build_parser().parse_args(["periodic", str(LINEAR), "--steps", "8", "--set", "omega=nan"])
    with pytest.raises(ValueError, match=r"--steps must be a whole number in \[16, 16777216\], not '8'"):
        validate.check(args)


def test_a_damaged_table_is_a_value_error(tmp_path):
    from gearsym.io.tables import read_table, write_table

    path = tmp_path / "t.csv"
    write_table(path, ["a"], [[1.0]], {"kind": "test"})
    path.write_text(path.read_text().replace("1.0", "2.0"))
    with pytest.raises(ValueError, match="digest|SHA-256|edited"):
        read_table(path)


# --- wrong types: TypeError (and ValueError) --------------------------------------------------------

@pytest.mark.parametrize("make, message", [
    (lambda: Settings(steps="1024"), "steps must be a whole number"),
    (lambda: Settings(steps=1024.0), "steps must be a whole number"),
    (lambda: Settings(saltation="yes"), "saltation must be True or False"),
    (lambda: Settings(method=3), "method = 3 is not one of"),
    (lambda: Settings(rtol="1e-9"), "rtol must be a positive finite number"),
    (lambda: ContinuationSettings(step="0.1"), "step must be a positive finite number"),
    (lambda: PoincareSettings(points="500"), "points must be a whole number"),
    (lambda: SweepSettings(transient=10.5), "transient must be a whole number"),
])
def test_a_setting_of_the_wrong_type_is_a_type_error(make, message):
    with pytest.raises(TypeError, match=message) as info:
        make()
    assert isinstance(info.value, errors.SettingsTypeError) and isinstance(info.value, ValueError)


def test_a_settings_value_of_the_wrong_type_is_a_type_error(linear):
    with pytest.raises(TypeError, match="settings must be a gearsym Settings value, not 'fast'"):
        shoot(linear, settings="fast")
    with pytest.raises(TypeError, match="cont must be a ContinuationSettings value"):
        resonance_curve(linear, start=1.0, stop=1.1, cont={"step": 0.1})
    with pytest.raises(TypeError, match="ss must be a SweepSettings value"):
        bifurcation_diagram(linear, start=1.0, stop=1.1, step=0.05, ss="quick")
    with pytest.raises(TypeError, match="settings must be a gearsym Settings value"):
        gearsym.simulate(linear, None, t_span=(0.0, 1.0), settings=1024)


def test_a_wrong_type_among_wrong_values_still_makes_a_type_error():
    """All problems are reported at once; one of them a type makes the one error a TypeError too."""
    with pytest.raises(TypeError, match="2 problems") as info:
        Settings(steps=8, saltation="yes")
    assert len(info.value.problems) == 2 and isinstance(info.value, ValueError)


def test_a_string_where_a_system_goes_is_a_type_error():
    with pytest.raises(TypeError, match=r"expected a System, got the str 'kahraman_sdof'; use gearsym\.load_system"):
        gearsym.simulate("kahraman_sdof", None, t_span=(0.0, 1.0))
    with pytest.raises(ValueError, match="expected a System"):
        shoot(42)


# --- not input: RuntimeError, or neither ------------------------------------------------------------

def test_a_divergent_integration_is_a_runtime_error_not_a_value_error(tmp_path):
    path = tmp_path / "blowup.toml"
    path.write_text('kind = "ode"\nname = "blowup"\nstates = ["x"]\n[parameters]\na = 1.0\n'
                    '[equations]\nx = "a*x**2"\n', encoding="utf-8")
    system = gearsym.load_system(str(path))   # x' = x^2 from x = 1: x = 1/(1 - t), gone at t = 1
    with pytest.raises(RuntimeError, match="finite") as info:
        gearsym.flow(system, [1.0], 0.0, 2.0, steps=2000)
    assert isinstance(info.value, errors.IntegrationError) and not isinstance(info.value, ValueError)
    try:   # the user's except ValueError does not swallow it
        gearsym.flow(system, [1.0], 0.0, 2.0, steps=2000)
    except ValueError:   # pragma: no cover - the failure this test is for
        pytest.fail("a divergent integration was caught as a ValueError")
    except RuntimeError:
        pass


def test_a_derivation_out_of_its_budget_is_a_runtime_error():
    with pytest.raises(RuntimeError, match="ran out of its time budget"):
        gearsym.derive("two_stage", budget=1e-3)


def test_interrupts_and_unwritable_results_are_no_value_errors():
    for cls in (errors.Interrupted, errors.OutputError):
        err = cls("x")
        assert not isinstance(err, (ValueError, TypeError, RuntimeError, OSError)), cls
    assert issubclass(errors.WorkerError, RuntimeError) and issubclass(errors.CompileError, RuntimeError)


def test_the_errors_pickle_as_their_own_class():
    """Errors cross worker processes: a wrong-type settings error stays one, with its problems."""
    import pickle

    err = pytest.raises(TypeError, Settings, steps="1").value
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is errors.SettingsTypeError and back.problems == err.problems


# --- docs/api.md ------------------------------------------------------------------------------------

def test_the_api_table_gives_each_class_its_builtin_bases():
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    section = text[text.index("## Errors"):]
    section = section[:section.index("\n## ")] if "\n## " in section else section
    rows = re.findall(r"^\| `(\w+)` \| ([^|]*) \| [^|]* \|$", section, flags=re.M)
    table = {name: {b.strip(" `") for b in also.split(",") if b.strip(" `—")} for name, also in rows}
    classes = {name: cls for name, cls in vars(errors).items()
               if isinstance(cls, type) and issubclass(cls, errors.GearsymError) and cls is not errors.GearsymError}
    assert set(table) == set(classes)
    for name, cls in classes.items():
        bases = {b.__name__ for b in (ValueError, TypeError, RuntimeError, OSError) if issubclass(cls, b)}
        assert bases == table[name], f"{name} is a {bases or 'no built-in'}; docs/api.md says {table[name]}"
        assert issubclass(cls, errors.InputError) == ("ValueError" in bases), name
