"""Generated code a reviewer can read: named values, hoisted constants, a compact micro_segment.

The committed ``generated/*/model.c`` files are scanned as text; the compact
micro_segment kernel is compared with the unrolled one it replaced
(``tests/data/reference/micro_segment_model.py``, generated before the change).
"""

import re
import types
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym.errors import ModelFileError
from tests.scenarios import BUILTINS, model

ROOT = Path(__file__).parents[2]
DATA = ROOT / "tests" / "data"
CALLS = ("sqrt", "cbrt", "pow", "exp", "log", "sin", "cos", "tan", "sinh", "cosh", "tanh", "asin", "acos", "atan",
         "atan2", "gs_sinc", "gs_mod", "fabs", "hypot")


def function_body(source: str, name: str) -> str:
    start = re.search(rf"^(static|GS_HOT_FN) void {name}\(", source, flags=re.M).start()
    return source[start:source.index("\n}\n", start)]


def calls(body: str):
    """Every ``f(argument)`` of a math function in ``body``, with its whole argument."""
    for match in re.finditer(r"\b(" + "|".join(CALLS) + r")\(", body):
        depth, i = 1, match.end()
        while depth:
            depth += {"(": 1, ")": -1}.get(body[i], 0)
            i += 1
        yield match.group(1), body[match.end():i - 1]


def parameter_names(source: str) -> set[str]:
    names = re.search(r'"\{\\"state\\": .*\}"', source).group(0)
    param = re.search(r'\\"param\\": \[(.*?)\]', names).group(1)
    derived = re.search(r'\\"derived\\": \[(.*?)\]', names).group(1)
    return set(re.findall(r'\\"(\w+)\\"', param + "," + derived))


@pytest.mark.parametrize("name", BUILTINS)
def test_committed_code_names_its_parameters_and_states(name):
    source = (ROOT / "generated" / name / "model.c").read_text()
    m = model(name)
    body = function_body(source, "gs_field")
    for i, state in enumerate(m.state_names):
        assert f"const double {state} = _y[{i}];" in body
    used = set(re.findall(r"const double (\w+) = _p\[(\d+)\];", body))
    for alias, index in used:
        if int(index) < len(m.param_names):
            assert m.param_names[int(index)] == alias
    assert used, "the field reads at least one parameter by name"
    # no unnamed array reads in the expressions: every _p[i] / _y[i] appears only in an alias line
    for line in body.splitlines():
        if re.search(r"\b_[py]\[\d+\]", line):
            assert re.match(r"\s*const double \w+ = _[py]\[\d+\];$", line), line


@pytest.mark.parametrize("name", BUILTINS)
def test_no_parameter_only_call_is_left_per_step(name):
    """Every math call in the per-step functions involves time, a state or an excitation."""
    source = (ROOT / "generated" / name / "model.c").read_text()
    constants = parameter_names(source) | {"M_PI"}
    for function in ("gs_field", "gs_excite", "gs_switching", "gs_switching_jac"):
        for fn, arg in calls(function_body(source, function)):
            names = set(re.findall(r"[A-Za-z_]\w*", arg)) - set(CALLS)
            assert not names <= constants, f"{name}: {function} calls {fn}({arg}) on parameters only"


def test_the_scan_can_fail():
    bad = "static void gs_field(double t)\n{\n    const double _w0 = sqrt(ks1)*y;\n}\n"
    found = [(fn, arg) for fn, arg in calls(function_body(bad, "gs_field"))]
    assert found == [("sqrt", "ks1")]


def test_micro_segment_is_compact():
    source = (ROOT / "generated" / "micro_segment" / "model.c").read_text()
    assert len(source.splitlines()) < 520   # 479 lines with the per-mesh quantities, static load, ratios and lane functions (ABI 9)
    excite = function_body(source, "gs_excite")
    trig = re.findall(r"\b(?:sin|cos)\(", excite)
    assert len(trig) <= 4, trig  # the error and torque terms; every harmonic comes from gs_harmonics


def reference_module():
    module = types.ModuleType("micro_segment_reference")
    exec(compile((DATA / "reference" / "micro_segment_model.py").read_text(), "reference", "exec"), module.__dict__)
    return module


@pytest.mark.parametrize("backend", ["c", "python"])
def test_compact_micro_segment_matches_the_unrolled_kernel(backend):
    ref = reference_module()
    m = model("micro_segment")
    system = gearsym.load_system(m, backend=backend)
    assert ref.PARAM_NAMES == list(system.param_names)
    rng = np.random.default_rng(12)
    for trial in range(4):
        params = dict(m.params)
        if trial:
            params |= {"eps": rng.uniform(1.3, 1.9), "omega": rng.uniform(0.2, 2.0), "e1": rng.normal(scale=0.5),
                       "da1": rng.normal(scale=3.0), "db8": rng.normal(scale=0.1), "dm": rng.normal()}
        if trial == 3:
            params["eps"] = 1.75  # 7/eps whole: the sinc limits
        s = system.with_params(**params)
        p = np.zeros(ref.N_PARAM + ref.N_DERIVED)
        p[: ref.N_PARAM] = [params[n] for n in ref.PARAM_NAMES]
        ref.prepare(p)
        # dde_m sums n^2 omega^2 (A_n cos + B_n sin) over 16 harmonics: rounding differences scale with those terms
        coeffs = p[ref.N_PARAM:ref.N_PARAM + 33]
        n = np.repeat(np.arange(1, 17), 2)
        terms = float(np.sum(n**2 * params["omega"] ** 2 * np.abs(coeffs[1:])))
        for _ in range(40):
            t, y = rng.uniform(0, 60), rng.normal(scale=2.0, size=2)
            dy, J = np.zeros(2), np.zeros(4)
            ref.field(t, list(y), p, None, dy, J)
            f = s.rhs(t, y)
            np.testing.assert_allclose(f, dy, rtol=1e-12, atol=1e-12 * max(1.0, np.max(np.abs(dy)), terms))
            np.testing.assert_allclose(s.jacobian(t, y).ravel(), J, rtol=1e-12, atol=1e-12 * max(1.0, np.max(np.abs(J))))
            h = np.zeros(2)
            ref.switching(t, list(y), p, h)
            np.testing.assert_allclose(s.switching(t, y), h, rtol=1e-12, atol=1e-12)


def test_names_like_temporaries_compute_the_equations():
    """States ``y``, ``p`` and parameters named like the generator's arrays and temporaries."""
    m = gearsym.derive(DATA / "ode" / "temporary_names.toml")
    v = m.params
    rng = np.random.default_rng(3)
    for backend in ("c", "python"):
        system = gearsym.load_system(m, backend=backend)
        for _ in range(10):
            t, (y, p) = rng.uniform(0, 9), rng.normal(size=2)
            expected = (-v["w0"] * y - v["v0"] * p + v["q0"] * np.cos(v["ex"] * t) + v["s0"] + v["g0"] * v["F0"]
                        - v["S0"] * v["G0"] + v["d0"] * v["b0"] - v["side"] * v["own"] * np.sign(y)
                        + v["h"] * v["J"] * v["dy"] * y * p + v["k0"] * np.sqrt(v["w0"]) + v["cos0"])
            np.testing.assert_allclose(system.rhs(t, np.array([y, p])), [p, expected], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("bad, message", [("fabs", "used by the generated code"),
                                          ("gs_table", "begins with 'gs_'"),
                                          ("M_PI", "begins with 'M_'")])
def test_names_the_generated_code_uses_are_refused(tmp_path, bad, message):
    text = (DATA / "ode" / "linear_oscillator.toml").read_text()
    path = tmp_path / "clash.toml"
    path.write_text(text.replace("[parameters]", f"[parameters]\n{bad} = 1.0"))
    with pytest.raises(ModelFileError, match=message):
        gearsym.derive(path)
