"""docs/performance.md from one run's results: tables of ratios between rows of that run."""

from __future__ import annotations

import math
from pathlib import Path

BEGIN, END = "<!-- benchmark run: begin (written by python -m benchmarks) -->", "<!-- benchmark run: end -->"
HEAD = """# Performance

All numbers here were measured; each table comes from one run of the command
shown, on the machine named, and speeds are given as ratios between timings of
the same run, because these machines are noisy. Timed assertions are not part
of the unit tests.
"""


def _ms(x: float) -> str:
    return f"{x:.4g}"


def _ratio(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{x:.3g}" if x < 100 else f"{x:,.0f}"


def _err(x: float) -> str:
    return f"{x:.1e}"


def _integration(results: dict) -> list[str]:
    rows = results["integration"]
    floor = results["floor_ms_per_period"]
    lines = []
    for model in dict.fromkeys(r["model"] for r in rows):
        mine = [r for r in rows if r["model"] == model]
        base = next(r for r in mine if r["row"] == "gearsym C RK4, 1024 steps/period")["ms_per_period"]
        against, name = (floor, "× the floor") if model == "neither_shaft" else (base, "× gearsym C RK4")
        lines += [f"**{model}**" + (" (options mesh_damping=contact, backlash_origin=contact, backlash_eta=total, "
                                    "time_scale=mesh; eta = 7, omega = 1.3)" if model == "neither_shaft" else
                                    " (the model file's options and parameters)"), "",
                  f"| row | ms per period | periods per second | {name} | error after {10} periods |",
                  "| --- | --- | --- | --- | --- |"]
        for r in mine:
            note = f"; {r['note']}" if r["note"] else ""
            lines.append(f"| {r['row']}{note} | {_ms(r['ms_per_period'])} | {1e3 / r['ms_per_period']:,.0f} | "
                         f"{_ratio(r['ms_per_period'] / against)} | {_err(r['error'])} |")
        lines.append("")
    return lines


def _matched(results: dict) -> tuple[list[str], dict]:
    """Each peer row against the fastest gearsym C row at least as accurate (state only)."""
    rows = results["integration"]
    lines = ["| model | peer row | its error | fastest gearsym C row (state only) at least as accurate | "
             "its error | gearsym faster by |", "| --- | --- | --- | --- | --- | --- |"]
    best = {}
    for r in rows:
        if r["row"].startswith(("solve_ivp", "JiTCODE")):
            ours = [g for g in rows if g["model"] == r["model"] and g["row"].startswith("gearsym C")
                    and "variational" not in g["row"] and g["error"] <= max(r["error"], 1e-15)]
            if not ours:
                lines.append(f"| {r['model']} | {r['row']} | {_err(r['error'])} | none as accurate | - | - |")
                continue
            g = min(ours, key=lambda g: g["ms_per_period"])
            factor = r["ms_per_period"] / g["ms_per_period"]
            best[(r["model"], r["row"])] = factor
            lines.append(f"| {r['model']} | {r['row']} | {_err(r['error'])} | {g['row']} | {_err(g['error'])} | "
                         f"{_ratio(factor)} |")
    return lines + [""], best


def _targets(results: dict, matched: dict) -> list[str]:
    rows = {(r["model"], r["row"]): r for r in results["integration"]}
    floor = results["floor_ms_per_period"]
    rk4 = rows[("neither_shaft", "gearsym C RK4, 1024 steps/period")]["ms_per_period"]
    var = rows[("neither_shaft", "gearsym C RK4, 1024 steps/period, variational")]["ms_per_period"]
    ivp = [v for (m, row), v in matched.items() if m == "neither_shaft" and row.startswith("solve_ivp")]
    jit = [v for (m, row), v in matched.items() if m == "neither_shaft" and row.startswith("JiTCODE")]
    lam_fast, lam_jit = _lambda1_pair(results)
    two = next(d for d in results["diagram"] if d["workers"] == 2)
    carried = results["carried"]
    carried_ratio = carried["seconds"] / carried["floor_seconds"] if "floor_seconds" in carried else \
        carried["seconds"] / carried["periods"] * 1e3 / floor
    plane = results["plane"]
    speedup = plane["workers_1_seconds"] / plane["workers_2_seconds"]
    cached = [s for s in results.get("startup", []) if s["model"] == "micro_segment" and s["phase"] == "cached"]

    def verdict(ok):
        return "yes" if ok else "**no**"

    lines = ["| target | measured | met |", "| --- | --- | --- |",
             f"| C RK4 per period within 1.5× of the floor, state only | {_ratio(rk4 / floor)}× | "
             f"{verdict(rk4 / floor <= 1.5)} |",
             f"| with variational equations within 3× of the floor | {_ratio(var / floor)}× | "
             f"{verdict(var / floor <= 3)} |"]
    if ivp:
        each = ", ".join(f"{_ratio(v)}× against {row.split()[1]}" for (m, row), v in matched.items()
                         if m == "neither_shaft" and row.startswith("solve_ivp"))
        lines.append(f"| ≥ 1000× faster than solve_ivp + lambdify at matched accuracy | {each} | "
                     f"{verdict(min(ivp) >= 1000)} |")
    if jit:
        lines.append(f"| ≥ 10× faster than JiTCODE at matched accuracy, state | {_ratio(min(jit))}× | "
                     f"{verdict(min(jit) >= 10)} |")
    if lam_fast and lam_jit:
        f = lam_jit["seconds"] / lam_fast["seconds"]
        lines.append(f"| ≥ 10× faster than JiTCODE for λ1 (tangent dynamics) at matched accuracy | {_ratio(f)}× "
                     f"({lam_fast['steps']} RK4 steps per period, see \"λ1 at one frequency\") | {verdict(f >= 10)} |")
    lines += [f"| {two['points']}-point fixed-start diagram with 2 workers under 12 s | {two['seconds']:.1f} s | "
              f"{verdict(two['points'] >= 1000 and two['seconds'] < 12)} |",
              f"| carried up-sweep (serial) at most 1.5× the floor for the same periods | {_ratio(carried_ratio)}× | "
              f"{verdict(carried_ratio <= 1.5)} |",
              f"| `--workers 2` ≥ 1.7× faster than `--workers 1` on a parameter plane | {_ratio(speedup)}× | "
              f"{verdict(speedup >= 1.7)} |"]
    if cached:
        c = cached[0]
        lines.append(f"| a cached `micro_segment` command starts its first integration within 1 s | "
                     f"{c['load']:.2f} s (first period done at {c['first_period']:.2f} s; sympy imported: "
                     f"{'yes' if c['sympy'] else 'no'}) | {verdict(c['load'] <= 1.0 and not c['sympy'])} |")
    return lines + [""]


def render(results: dict) -> str:
    m = results["machine"]
    matched_lines, matched = _matched(results)
    lines = [BEGIN, "", "## One run: gearsym against the alternatives", "",
             f"Command, from the repository root: `{results['command']}` (started {results['started']}).", "",
             f"Machine: {m['platform']}, {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}, "
             f"{m['compiler']}. Load average (1, 5, 15 min) {_load(m.get('load_average_at_start'))} at the start and "
             f"{_load(m.get('load_average_at_end'))} at the end: the machine is shared, so absolute times vary "
             "between runs; the ratios within one run are what to read.", "",
             "### Targets of issue #9", "",
             "What the C integrators do today: the excitations tabulated once per period on the RK4 grid (or over "
             "the span), the model and the integrators compiled as one unit so that the field is inlined into the "
             "step loop, and there a copy of the step loop sized to the model (the glide, at most 16 states) that "
             "keeps the state, the stages and Φ in registers between events and hands every step with a surface "
             "to look at to the general loop; the surfaces' rates from a generated function of their nonzero "
             "terms; the tangent basis renormalised inside the integrator for Lyapunov exponents, many periods "
             "per call. Not done: many parameter points per C call. The rows say what is met.", ""]
    lines += _targets(results, matched)
    lines += _reading(results)
    lines += ["### Time per forcing period", "",
              "From the same start (the state after 200 periods from rest). The error is the largest state "
              "difference after 10 periods from a fine reference (gearsym C RK4 with event location at 16384 steps "
              "per period, which agrees with 8192 steps to within 1e-12; the run prints the check), relative to the "
              "state's size. `solve_ivp` runs over the `lambdify(cse=True)` right-hand side with "
              "every excitation substituted and no event location; the floor is `benchmarks/floor.c`.", ""]
    lines += _integration(results)
    lines += ["### Matched accuracy", ""] + matched_lines
    lines += _lambda1(results) + _sweeps(results) + _startup(results)
    lines += [END, ""]
    return "\n".join(lines)


def _reading(results: dict) -> list[str]:
    """What the targets table cannot say by itself."""
    rows = {(r["model"], r["row"]): r for r in results["integration"]}
    floor = rows.get(("neither_shaft", "hand-written C RK4, 1024 steps, tabulated forcing (floor)"))
    rk4 = rows.get(("neither_shaft", "gearsym C RK4, 1024 steps/period"))
    lines = []
    if floor and rk4:
        lines += [f"The floor reads the region from the state at every stage and locates no crossing: at 1024 steps "
                  f"its error is {_err(floor['error'])}, against {_err(rk4['error'])} for gearsym's RK4 at the same "
                  "steps, so the 1.5× target compares equal step counts, not equal accuracy. At matched accuracy "
                  "the comparison is the one below (\"Matched accuracy\").", ""]
    m = results["machine"]
    load = max((m.get("load_average_at_start") or [0])[0], (m.get("load_average_at_end") or [0])[0])
    if m.get("cores") and load > m["cores"] - 0.5:
        lines += [f"During this run other work kept the machine busy (load average up to {load:.1f} on "
                  f"{m['cores']} cores). The two workers ran at the same time, in two processes, but shared the "
                  "CPU that was left, so the speed-ups of `--workers 2` here say nothing about an idle machine: "
                  "the parallel targets are not measured by this run, rather than met or missed.", ""]
    return lines


def _load(values) -> str:
    return "unknown" if not values else ", ".join(f"{v:.2f}" for v in values)


def _lambda1_pair(results: dict) -> tuple[dict | None, dict | None]:
    """The fastest gearsym λ1 row at matched accuracy, and JiTCODE's row.

    Matched: gearsym's RK4 at that step count has a state error (the integration table) no larger than
    JiTCODE's at its tolerance, and its λ1 equals that of the finest gearsym row within a hundredth of its
    statistical error (the integration error is negligible against the averaging)."""
    rows = results["lambda1"]
    jit = next((r for r in rows if r["row"].startswith("JiTCODE")), None)
    ours = [r for r in rows if r.get("steps")]
    if not jit or not ours:
        return None, jit
    errors = {(r["model"], r["row"]): r["error"] for r in results["integration"]}
    jit_error = errors.get(("neither_shaft", "JiTCODE dopri5 rtol 1e-10"), 0.0)
    finest = max(ours, key=lambda r: r["steps"])

    def matched(r):
        state = errors.get(("neither_shaft", f"gearsym C RK4, {r['steps']} steps/period"), math.inf)
        return state <= jit_error and abs(r["lambda1"] - finest["lambda1"]) <= 0.01 * finest["error"]
    good = [r for r in ours if matched(r)]
    return (min(good, key=lambda r: r["seconds"]) if good else None), jit


def _lambda1(results: dict) -> list[str]:
    rows = results["lambda1"]
    lines = ["### λ1 at one frequency", "",
             f"neither_shaft as above, {rows[0]['periods']} forcing periods (transient, then recorded). "
             "gearsym's rows are `gearsym.lyapunov` (the tangent dynamics with the saltation matrix at every "
             "crossing, renormalised once a period inside the C integrator, many periods per call; the error "
             "from 20 blocks) at two step counts: the RK4 rows of the integration table give their state error. "
             "JiTCODE's `jitcode_lyap` cannot differentiate the dead zone, so its row integrates "
             "a hand-written tangent system, which has no saltation (so its λ1 differs). The target compares "
             "the fastest gearsym row whose state error is at most JiTCODE's (rtol 1e-10) and whose λ1 equals "
             "the finest row's within a hundredth of its error.", "",
             "| row | seconds | λ1 | × gearsym |", "| --- | --- | --- | --- |"]
    base = min(r["seconds"] for r in rows if r.get("steps")) if any(r.get("steps") for r in rows) else rows[0][
        "seconds"]
    for r in rows:
        lines.append(f"| {r['row']} | {r['seconds']:.3g} | {r['lambda1']:.5g} {r.get('label', '')} | "
                     f"{_ratio(r['seconds'] / base)} |")
    return lines + [""]


def _sweeps(results: dict) -> list[str]:
    floor = results["floor_ms_per_period"]
    lines = ["### Sweeps", "",
             "A brute-force bifurcation diagram over omega in [0.5, 2.5] in fixed-start mode: every point from the "
             "same start, 500 transient and 100 recorded periods at 1024 RK4 steps (through "
             "`gearsym.analysis.plane.parameter_plane` with one omega axis, each point a fixed-start point of "
             "`gearsym/analysis/sweep.py`: its samples, motion label and, for a periodic orbit, the exponent from "
             "its multipliers). A field without time jumps runs up to 64 periods per integrator call.", "", "| run | points | seconds | ms per period | × the floor per period |",
             "| --- | --- | --- | --- | --- |"]
    for d in results["diagram"]:
        per = d["seconds"] / d["periods"] * 1e3
        lines.append(f"| fixed start, `--workers {d['workers']}` | {d['points']} | {d['seconds']:.2f} | {per:.4g} | "
                     f"{_ratio(per / floor)} |")
    c = results["carried"]
    per = c["seconds"] / c["periods"] * 1e3
    against = c["seconds"] / c["floor_seconds"] if "floor_seconds" in c else per / floor
    lines.append(f"| up-sweep, state carried (serial, `gearsym.bifurcation_diagram`, no settling or tangent run) | "
                 f"{c['points']} | {c['seconds']:.2f} | {per:.4g} | {_ratio(against)} |")
    if "floor_seconds" in c:
        lines += ["", f"The up-sweep's ratio is to the floor run over the same values and periods with its state "
                  f"carried too ({c['floor_seconds']:.2f} s), the two timed in turn, best of three each; the other "
                  "rows' ratios are to the floor's time per period at omega = 1.3."]
    p = results["plane"]
    lines += ["", f"A parameter plane (`quantity = lambda1`, {p['points']} points, {p['periods_per_point']} periods "
              f"each): `--workers 1` {p['workers_1_seconds']:.2f} s, `--workers 2` {p['workers_2_seconds']:.2f} s, "
              f"a speed-up of {p['workers_1_seconds'] / p['workers_2_seconds']:.2f}×; the two results are "
              f"{'bit-identical' if p['identical'] else 'NOT identical'}.", ""]
    r = results["resonance"]
    lines += [f"The resonance curve of `neither_shaft` (the model file's options) over omega in [0.5, 2] with its 1/2 "
              f"subharmonic branch: {r['seconds']:.2f} s, {r['points']} points on {r['branches']} branches "
              f"({r['subharmonic_points']} on the subharmonic).", ""]
    return lines


def _startup(results: dict) -> list[str]:
    rows = results.get("startup")
    if not rows:
        return ["### Derive, generate and compile", "", "Not measured in this run (`--skip-cold`).", ""]
    lines = ["### Derive, generate and compile: cold and cached", "",
             "Each in a fresh interpreter: `gearsym.load_system(model)` then one forcing period, with a new cache "
             "directory (cold: derive, generate, compile, write the manifest) and then again (cached: the manifest "
             "and the library, no derivation).", "",
             "| model | run | load_system [s] | first period done [s] | sympy imported | cold / cached |",
             "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        cold = next(c for c in rows if c["model"] == r["model"] and c["phase"] == "cold")
        ratio = _ratio(cold["load"] / r["load"]) if r["phase"] == "cached" else ""
        lines.append(f"| {r['model']} | {r['phase']} | {r['load']:.3f} | {r['first_period']:.3f} | "
                     f"{'yes' if r['sympy'] else 'no'} | {ratio} |")
    return lines + [""]


def write_report(results: dict, path: Path) -> None:
    """Put the run's section into ``path``, keeping everything outside the markers as it was."""
    section = render(results)
    text = path.read_text(encoding="utf-8") if path.exists() else HEAD
    if BEGIN in text and END in text:
        before, rest = text.split(BEGIN, 1)
        after = rest.split(END, 1)[1].lstrip("\n")
        text = before + section + "\n" + after
    else:
        head, sep, tail = text.partition("\n## ")
        text = head.rstrip("\n") + "\n\n" + section + "\n" + (sep.lstrip("\n") + tail if sep else "")
    path.write_text(text, encoding="utf-8")
