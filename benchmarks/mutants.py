"""A mutation check of the engine's formulas: ``python -m benchmarks.mutants``.

Each defect below is one small, deliberate error (a swapped operand, a flipped
sign, the wrong side, an off-by-one) in the C integrators
(``templates/c/integrate.c``), the Python backend's integrator
(``gearsym/compile/oracle.py``) or the code generator's printing of the field
and the Jacobian. The check copies the checkout into a temporary folder,
applies one defect there (never to the real files), and runs the fast tests
named for it. First the same tests run on the clean copy (they must pass: a
baseline), which fills a cache of derived models; a defect of the integrators
starts from a copy of that cache (its libraries are rebuilt anyway, since a
library's cache key holds the integrators' source), and a defect of the code
generator from an empty one (a manifest of the clean generator must not be
reused). A defect is **killed** when a test fails (or the
run times out or crashes) and **survives** when they all pass. A survivor is
either written up here as equivalent, with the reason, or killed by a new
test against an independent reference.

Every defect is an exact replacement that must match its file exactly once:
a pattern that no longer matches (the code moved on) is refused before any
test runs, so the list cannot rot silently.

Usage::

    python -m benchmarks.mutants              # every defect; a table, and benchmarks/results-mutants.json
    python -m benchmarks.mutants --list       # the defects and where they apply
    python -m benchmarks.mutants --only salt_rp_for_rm root_tolerance

Exit status: 0 when every defect is killed or explained as equivalent, 1 when
some survive unexplained, 2 for a bad argument or a defect that does not apply.
The last result is summarised in docs/engine.md.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).with_name("results-mutants.json")
TIMEOUT = 900   # seconds per defect: a run that hangs counts as killed (a defect that hangs the engine is caught)

C, ORACLE = "templates/c/integrate.c", "gearsym/compile/oracle.py"
PRINTERS, MODEL_C = "gearsym/codegen/printers.py", "templates/c/model.c.j2"
KERNEL = "gearsym/codegen/kernel_stages.py"   # the stages of build_kernel (the Jacobian, dh/dt)

# The test selections, cheapest and most sensitive first (pytest stops at the first failure).
SALTATION = ("tests/engine/test_saltation_references.py", "tests/engine/test_hybrid_core.py")
EVENTS = ("tests/engine/test_event_log.py", "tests/engine/test_hybrid_core.py",
          "tests/engine/test_saltation_references.py", "tests/analysis/test_simulate.py")
RENORM = ("tests/engine/test_renormalise.py", "tests/analysis/test_lyapunov.py")
GLIDE = ("tests/engine/test_glide.py",)
LANES = ("tests/engine/test_lanes.py",)
GENERATOR = ("tests/codegen/test_powers.py", "tests/engine/test_hybrid_core.py", "tests/engine/test_saltation_references.py",
             "tests/codegen/test_jacobian_regression.py", "tests/codegen/test_exact_constants.py")


@dataclass(frozen=True)
class Defect:
    """One defect: ``old`` replaced by ``new`` in ``path``; the tests to run (``-k`` narrows them)."""

    name: str
    area: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    select: str = ""
    equivalent: str = ""   # why the defect cannot change a result (then its survival is expected)


def _c(name, area, old, new, tests, equivalent=""):
    return Defect(name, area, C, old, new, tests, "not python", equivalent)


def _py(name, area, old, new, tests, equivalent=""):
    return Defect(name, area, ORACLE, old, new, tests, "python", equivalent)


DEFECTS: tuple[Defect, ...] = (
    # --- C: the saltation matrix and the crossing (gs_cross)
    _c("salt_rp_for_rm", "saltation", "double coef = (c->fp[r] - c->fm[r]) / rm;",
       "double coef = (c->fp[r] - c->fm[r]) / rp;", SALTATION),
    _c("salt_jump_sign", "saltation", "double coef = (c->fp[r] - c->fm[r]) / rm;",
       "double coef = (c->fm[r] - c->fp[r]) / rm;", SALTATION),
    _c("salt_no_dhdt", "saltation", "double rm = c->tC[i], rp = c->tC[i]", "double rm = 0.0, rp = c->tC[i]",
       SALTATION),
    _c("salt_row_transposed", "saltation", "acc += nv[m] * Phi[(size_t)m * n + k];",
       "acc += nv[m] * Phi[(size_t)k * n + m];", SALTATION),
    _c("salt_far_field_before_switch", "saltation",
       "    c->side[i] = -s;\n    gs_eval(c, t, NULL, y, NULL, c->fp, NULL);",
       "    gs_eval(c, t, NULL, y, NULL, c->fp, NULL);\n    c->side[i] = -s;", SALTATION),
    _c("slide_check_inverted", "side switch", "if (s * rp > 1e-12 * sqrt(nn2 * fp2) && s * rm < 0.0) {",
       "if (s * rp < -1e-12 * sqrt(nn2 * fp2) && s * rm < 0.0) {", EVENTS),
    _c("cross_keeps_side", "side switch", "    c->side[i] = -s;\n    gs_eval(c, t, NULL, y, NULL, c->fp, NULL);",
       "    c->side[i] = s;\n    gs_eval(c, t, NULL, y, NULL, c->fp, NULL);", EVENTS),
    # --- C: the root finder and the location of crossings
    _c("root_bracket_flipped", "root finder", "if (gm > 0.0) { a = m; ga = gm;", "if (gm < 0.0) { a = m; ga = gm;",
       EVENTS),
    _c("root_tolerance_loose", "root finder", "(b - a) * fabs(h) > GS_LOCATE_TOL * fmax(1.0, fabs(t))",
       "(b - a) * fabs(h) > 1e7 * GS_LOCATE_TOL * fmax(1.0, fabs(t))", EVENTS),
    _c("root_returns_near_side", "root finder", "        else { b = m; gb = gm; if (keep == 1) ga *= 0.5; keep = 1; }\n"
       "    }\n    return b;", "        else { b = m; gb = gm; if (keep == 1) ga *= 0.5; keep = 1; }\n    }\n    return a;",
       EVENTS),
    _c("root_surface_time", "root finder", "    GS_SWITCHING(c->m, t + th * h, c->yt, c->p, NULL, c->hC);\n"
       "    return c->side[i] * c->hC[i];", "    GS_SWITCHING(c->m, t + h, c->yt, c->p, NULL, c->hC);\n"
       "    return c->side[i] * c->hC[i];", EVENTS),
    _c("detect_sign", "root finder", "    return s * hB < 0.0\n", "    return s * hB > 0.0\n", EVENTS),
    _c("recross_never", "root finder", "    return !(p > 0.5 * fmin(a, b));", "    return 0;",
       ("tests/engine/test_hybrid_core.py", "tests/analysis/test_simulate.py", "tests/engine/test_periodic.py")),
    _c("interpolant_rate_sign", "root finder", "double d00 = 6 * t2 - 6 * th", "double d00 = 6 * t2 + 6 * th",
       ("tests/engine/test_hybrid_core.py", "tests/analysis/test_simulate.py", "tests/engine/test_periodic.py")),
    _c("read_sides_inverted", "side switch", "for (int i = 0; i < c->ns; ++i) c->side[i] = c->hC[i] >= 0.0 ? 1 : -1;",
       "for (int i = 0; i < c->ns; ++i) c->side[i] = c->hC[i] >= 0.0 ? -1 : 1;", EVENTS),
    # --- C: the RK4 step
    _c("rk4_weights_swapped", "step", "yo[i] = y[i] + w * (k0[i] + 2 * k1[i] + 2 * k2[i] + k3[i]);",
       "yo[i] = y[i] + w * (k0[i] + 2 * k1[i] + k2[i] + 2 * k3[i]);", EVENTS),
    _c("rk4_tangent_weight", "step", "Phio[i] = Phi[i] + w * (K0[i] + 2 * K1[i] + 2 * K2[i] + K3[i]);",
       "Phio[i] = Phi[i] + w * (K0[i] + 2 * K1[i] + 2 * K2[i] + 2 * K3[i]);", SALTATION),
    _c("rk4_second_stage_length", "step", "t + 0.5 * h, exm, 0.5 * h, y, Phi, k[1]",
       "t + 0.5 * h, exm, 1.0 * h, y, Phi, k[1]", EVENTS),
    _c("rk4_sixth", "step", "w = h / 6.0;", "w = h / 5.0;", EVENTS),
    _c("jphi_transposed", "step", "acc += Ji[m] * Phi[(size_t)m * n + k];", "acc += Ji[m] * Phi[(size_t)k * n + m];",
       SALTATION),
    # --- C: the renormalisation (Lyapunov exponents)
    _c("renorm_log_squared", "renormalisation", "        out[j] = log(norm);", "        out[j] = log(norm * norm);",
       RENORM),
    _c("renorm_projection_sign", "renormalisation", "Phi[(size_t)r * n + j] -= dot * Phi[(size_t)r * n + i];",
       "Phi[(size_t)r * n + j] += dot * Phi[(size_t)r * n + i];", RENORM),
    _c("renorm_skips_a_column", "renormalisation", "        for (int i = 0; i < j; ++i) {\n            double dot",
       "        for (int i = 0; i + 1 < j; ++i) {\n            double dot", RENORM),
    _c("renorm_interval_off_by_one", "renormalisation", "if (c->renorm && !status && (k + 1) % c->renorm == 0) {",
       "if (c->renorm && !status && (k + 2) % c->renorm == 0) {", RENORM),
    # --- C: the table of excitations
    _c("table_middle_time", "tabulation", "GS_EXCITE(m, t0 + k * H + 0.5 * H, c->p",
       "GS_EXCITE(m, t0 + k * H + 0.25 * H, c->p", EVENTS),
    _c("table_index_which", "tabulation", "return c->tab + (2 * (size_t)kt + (size_t)which) * c->nex;",
       "return c->tab + (2 * (size_t)kt + 1) * c->nex;", EVENTS),
    _c("table_fit_check", "tabulation", "fabs(np * H - T) <= 1e-9 * H", "fabs(np * H - T) <= 0.6 * H",
       ("tests/engine/test_excitation_table.py", "tests/engine/test_long_spans.py", "tests/engine/test_hybrid_core.py",
        "tests/analysis/test_simulate.py")),
    # --- C: the glide (the fast path of whole steps)
    _c("glide_wrap_off_by_one", "glide", "e0 + 2 * nex == tab_end ? tab : e0 + 2 * nex",
       "e0 + 2 * nex == tab_end ? tab + 2 * nex : e0 + 2 * nex", GLIDE + EVENTS),
    _c("glide_stale_first_stage", "glide", "        if (look) break;\n        memcpy(Y, Yn, sizeof Y);\n"
       "        memcpy(F[0], F[4], sizeof F[0]);", "        if (look) break;\n        memcpy(Y, Yn, sizeof Y);\n"
       "        memcpy(F[0], F[3], sizeof F[0]);", GLIDE + EVENTS),
    _c("lanes_stale_first_stage", "glide", "        memcpy(F[0], F[4], sizeof F[0]);\n        memcpy(hA, hB, sizeof hA);\n"
       "        memcpy(rA, rB, sizeof rA);\n        if (recording)", "        memcpy(F[0], F[3], sizeof F[0]);\n"
       "        memcpy(hA, hB, sizeof hA);\n        memcpy(rA, rB, sizeof rA);\n        if (recording)", LANES),
    _c("glide_ignores_surfaces", "glide", "look |= gs_needs_look(c->side[i], locate, hA[i], hB[i], rA[i], rB[i], h);",
       "look |= 0 * gs_needs_look(c->side[i], locate, hA[i], hB[i], rA[i], rB[i], h);", GLIDE + EVENTS),
    _c("glide_keeps_old_rates", "glide", "        if (look) break;\n        memcpy(Y, Yn, sizeof Y);\n"
       "        memcpy(F[0], F[4], sizeof F[0]);\n        memcpy(hA, hB, sizeof hA);\n        memcpy(rA, rB, sizeof rA);",
       "        if (look) break;\n        memcpy(Y, Yn, sizeof Y);\n        memcpy(F[0], F[4], sizeof F[0]);\n"
       "        memcpy(hA, hB, sizeof hA);", GLIDE + EVENTS),
    _c("lanes_keep_old_distances", "glide", "        memcpy(hA, hB, sizeof hA);\n        memcpy(rA, rB, sizeof rA);\n"
       "        if (recording)", "        memcpy(rA, rB, sizeof rA);\n        if (recording)", LANES),
    # --- the Python backend's integrator (the independent oracle)
    _py("py_salt_rate_plus", "saltation", "phi = phi + np.outer((f_plus - f_minus) / rate_minus, normal @ phi)",
        "phi = phi + np.outer((f_plus - f_minus) / rate_plus, normal @ phi)", SALTATION),
    _py("py_salt_no_dhdt", "saltation", "rate_minus, rate_plus = dhdt[i] + normal @ f_minus,",
        "rate_minus, rate_plus = normal @ f_minus,", SALTATION),
    _py("py_salt_jump_sign", "saltation", "np.outer((f_plus - f_minus) / rate_minus", "np.outer((f_minus - f_plus) / rate_minus",
        SALTATION),
    _py("py_rk4_weights", "step", "y1 = y + h / 6 * (f1 + 2 * f2 + 2 * f3 + f4)", "y1 = y + h / 6 * (f1 + 2 * f2 + f3 + 2 * f4)",
        EVENTS),
    _py("py_rk4_last_stage", "step", "f4, K4 = self.field(t + h - hi, y + h * f3,", "f4, K4 = self.field(t + h - hi, y + h * f2,",
        EVENTS),
    _py("py_root_far_side", "root finder", "            if g(trial) <= 0:\n                return trial",
        "            if g(trial) <= 0:\n                return theta", EVENTS),
    _py("py_initial_sides", "side switch", "run.side = [1 if v >= 0 else -1 for v in run.surfaces(t0, state)]",
        "run.side = [-1 if v >= 0 else 1 for v in run.surfaces(t0, state)]", EVENTS),
    _py("py_renorm_log", "renormalisation", "out[:] = np.log(np.abs(d))", "out[:] = np.log(np.abs(d)) / 2", RENORM),
    _py("py_renorm_interval", "renormalisation", "if renorm and (k + 1) % renorm == 0:", "if renorm and k % renorm == 0:",
        RENORM),
    # --- the code generator: printing of the field and the Jacobian
    Defect("print_negative_power", "generator", PRINTERS, 'return f"(1.0/({product}))"', 'return f"({product})"',
           GENERATOR),
    Defect("print_power_count", "generator", PRINTERS, 'product = "*".join([b] * n)',
           'product = "*".join([b] * max(n - 1, 1))', GENERATOR),
    Defect("print_c_quotient", "generator", PRINTERS, 'return f"{p}.0/{q}.0"', 'return f"{q}.0/{p}.0"', GENERATOR,
           select="not python"),
    Defect("print_py_quotient", "generator", PRINTERS, 'return f"{p}/{q}"', 'return f"{q}/{p}"', GENERATOR,
           select="python"),
    Defect("print_inverse_sqrt", "generator", PRINTERS,
           'return f"({self._one}/{self._sqrt_name}({self._print(base)}))"',
           'return f"{self._sqrt_name}({self._print(base)})"', GENERATOR),
    Defect("kernel_slope_sign", "generator", KERNEL, "jac += sp.Matrix(exprs).diff(F) * S * ddelta",
           "jac -= sp.Matrix(exprs).diff(F) * S * ddelta", GENERATOR),
    Defect("kernel_force_chain_sign", "generator", KERNEL, "jac += sp.Matrix(fields).diff(symbol) * total([force])",
           "jac -= sp.Matrix(fields).diff(symbol) * total([force])", GENERATOR),
    Defect("kernel_dhdt_sign", "generator", KERNEL, "        dt = sp.diff(h, t)\n", "        dt = -sp.diff(h, t)\n",
           GENERATOR),
    Defect("c_jacobian_transposed", "generator", MODEL_C,
           "_jac[{{ r * k.n_state + c }}] = {{ code }};  /*", "_jac[{{ c * k.n_state + r }}] = {{ code }};  /*", GENERATOR, select="not python"),
    Defect("c_own_sides_inverted", "generator", MODEL_C,
           "_own[_i] = _h[_i] >= 0.0 ? 1 : -1;\n{% else %}        _own[0] = 1;\n{% endif %}        _side = _own;\n    }\n"
           "{{ aliases(\"field\") }}",
           "_own[_i] = _h[_i] >= 0.0 ? -1 : 1;\n{% else %}        _own[0] = 1;\n{% endif %}        _side = _own;\n    }\n"
           "{{ aliases(\"field\") }}", GENERATOR, select="not python"),
)


def check_defects(defects) -> list[str]:
    """One line per defect that does not apply: its pattern must occur exactly once in its file."""
    problems = []
    names = [d.name for d in defects]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"{name}: named twice")
    for d in defects:
        path = ROOT / d.path
        count = path.read_text(encoding="utf-8").count(d.old) if path.is_file() else -1
        if count != 1:
            problems.append(f"{d.name}: its pattern occurs {count} times in {d.path}, not once" if count >= 0
                            else f"{d.name}: {d.path} does not exist")
    return problems


def _copy_checkout(dest: Path) -> None:
    """The checkout's files (tracked and untracked, not ignored) into ``dest``."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True,
                            capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        src = ROOT / rel
        if src.is_file() and not src.is_symlink():
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


GENERATOR_FILES = (PRINTERS, KERNEL, MODEL_C)


def _pytest(tree: Path, cache: Path, tests, select: str, timeout: int) -> subprocess.CompletedProcess:
    env = dict(os.environ, GEARSYM_CACHE_DIR=str(cache), PYTHONPATH=str(tree), PYTHONDONTWRITEBYTECODE="1")
    env.pop("GEARSYM_DERIVE_BUDGET", None)
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
           "-m", "not slow", *tests]
    if select:
        cmd += ["-k", select]
    return subprocess.run(["nice", "-n", "19", *cmd], cwd=tree, env=env, capture_output=True, text=True,
                          timeout=timeout)


def baseline(defects, work: Path, *, timeout: int) -> str | None:
    """Run every selected test on the clean copy, filling ``work/cache``; the reason it failed, or ``None``."""
    tree = work / "clean"
    _copy_checkout(tree)
    tests = sorted({t for d in defects for t in d.tests})
    try:
        out = _pytest(tree, work / "cache", tests, "", timeout * 4)
    except subprocess.TimeoutExpired:
        return "the clean tests timed out"
    if out.returncode != 0:
        tail = (out.stdout + out.stderr).strip().splitlines()[-3:]
        return "the clean tests fail: " + " | ".join(tail)
    return None


def run_defect(d: Defect, work: Path, *, timeout: int = TIMEOUT) -> dict:
    """Apply ``d`` to a copy of the checkout and run its tests there: ``{"name", "outcome", "seconds", ...}``."""
    with tempfile.TemporaryDirectory(prefix=f"gearsym-mutant-{d.name}-") as tmp:
        tree, cache = Path(tmp) / "tree", Path(tmp) / "cache"
        _copy_checkout(tree)
        target = tree / d.path
        text = target.read_text(encoding="utf-8")
        target.write_text(text.replace(d.old, d.new, 1), encoding="utf-8")
        if d.path not in GENERATOR_FILES and (work / "cache").is_dir():
            shutil.copytree(work / "cache", cache, symlinks=True)
        start = time.perf_counter()
        try:
            out = _pytest(tree, cache, d.tests, d.select, timeout)
        except subprocess.TimeoutExpired:
            return {"name": d.name, "outcome": "killed", "how": f"timed out after {timeout} s",
                    "seconds": round(time.perf_counter() - start, 1)}
        seconds = round(time.perf_counter() - start, 1)
        if out.returncode == 0:
            outcome, how = ("equivalent", d.equivalent) if d.equivalent else ("survived", "every test passed")
        elif out.returncode == 1:
            failed = [ln.split(" ", 1)[1].split(" - ")[0] for ln in out.stdout.splitlines() if ln.startswith("FAILED ")]
            outcome, how = "killed", f"failed: {failed[0] if failed else 'a test'}"
        elif out.returncode == 5:
            outcome, how = "error", "no test was selected"
        else:
            tail = (out.stdout + out.stderr).strip().splitlines()[-1:] or ["?"]
            outcome, how = "killed", f"the run broke (exit {out.returncode}): {tail[0][:160]}"
        return {"name": d.name, "outcome": outcome, "how": how, "seconds": seconds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.mutants", description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="list the defects and exit")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these defects")
    ap.add_argument("--timeout", type=int, default=TIMEOUT, help="seconds per defect (default %(default)s)")
    ap.add_argument("--json", type=Path, metavar="PATH",
                    help="write the result there (default: benchmarks/results-mutants.json, for a run of every defect)")
    args = ap.parse_args(argv)
    defects = DEFECTS
    if args.only:
        unknown = sorted(set(args.only) - {d.name for d in DEFECTS})
        if unknown:
            print(f"mutants: error: no defect named {', '.join(unknown)}", file=sys.stderr)
            return 2
        defects = tuple(d for d in DEFECTS if d.name in args.only)
    problems = check_defects(defects)
    if problems:
        print(f"mutants: error: {len(problems)} defect(s) do not apply:", file=sys.stderr)
        for line in problems:
            print(f"  - {line}", file=sys.stderr)
        return 2
    if args.list:
        for d in defects:
            print(f"{d.name:32s} {d.area:16s} {d.path}")
        return 0
    rows = []
    with tempfile.TemporaryDirectory(prefix="gearsym-mutants-") as work:
        print(f"baseline: the {len({t for d in defects for t in d.tests})} test files on the clean code ...",
              flush=True)
        failed = baseline(defects, Path(work), timeout=args.timeout)
        if failed:
            print(f"mutants: error: {failed}", file=sys.stderr)
            return 2
        for k, d in enumerate(defects, 1):
            row = run_defect(d, Path(work), timeout=args.timeout) | {"area": d.area, "path": d.path}
            rows.append(row)
            print(f"[{k}/{len(defects)}] {d.name:32s} {row['outcome']:10s} {row['seconds']:7.1f} s  {row['how']}",
                  flush=True)
    counts = {o: sum(r["outcome"] == o for r in rows) for o in ("killed", "equivalent", "survived", "error")}
    summary = {"command": "python -m benchmarks.mutants" + (f" --only {' '.join(args.only)}" if args.only else ""),
               "date": time.strftime("%Y-%m-%d"), "defects": len(rows), **counts, "rows": rows}
    target = args.json or (None if args.only else RESULTS)
    if target is not None:
        tmp = target.with_name(f".{target.name}.tmp")
        tmp.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, target)
    print(f"{len(rows)} defects: {counts['killed']} killed, {counts['equivalent']} equivalent, "
          f"{counts['survived']} survived, {counts['error']} errors")
    return 0 if counts["survived"] == counts["error"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
