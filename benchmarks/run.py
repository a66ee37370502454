"""One benchmark run: gearsym against solve_ivp + lambdify, JiTCODE and a hand-written C floor, on one machine.

Run from the repository root::

    python -m benchmarks                 # everything, writes docs/performance.md and benchmarks/results-run.json
    python -m benchmarks --quick         # a smaller run for a first look (does not write docs/ unless --out)

Every timing of a table comes from this one run and is shown as a ratio to
another row of the same run, because the machines are shared and noisy.
Every integration row states its error after ``ERROR_PERIODS`` forcing
periods against a fine reference (gearsym's Dormand-Prince at rtol 1e-12 with
event location), from the same start, so speeds are compared at matched
accuracy.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import peers
from benchmarks.report import write_report

ROOT = Path(__file__).resolve().parents[1]
BENCH_OPTIONS = {"mesh_damping": "contact", "backlash_origin": "contact", "backlash_eta": "total", "time_scale": "mesh"}
BENCH_PARAMS = {"eta": 7.0, "omega": 1.3}
MODELS = {"neither_shaft": (BENCH_OPTIONS, BENCH_PARAMS), "both_shafts": ({}, {}), "micro_segment": ({}, {})}
STEPS = 1024
COARSE_STEPS = (256, 128, 96)
LAMBDA1_STEPS = (1024, 256)
ERROR_PERIODS = 10
REFERENCE_STEPS = 16384
START_PERIODS = 200


def best(fn, repeats: int) -> float:
    """The shortest of ``repeats`` timings of ``fn()`` (seconds)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def error_of(y, reference) -> float:
    y, reference = np.asarray(y, dtype=float), np.asarray(reference, dtype=float)
    return float(np.max(np.abs(y - reference)) / max(1.0, float(np.max(np.abs(reference)))))


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from gearsym.compile.cc import find_compiler

    found = find_compiler()
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "compiler": found[1] if found else "none",
            "load_average_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


# --- periods per second ----------------------------------------------------------------------------

def integration_rows(name: str, quick: bool, floor: peers.Floor | None) -> list[dict]:
    from gearsym.derive.pipeline import derive
    from gearsym.engine.integrate import flow
    from gearsym.engine.settings import Settings
    from gearsym.build import load_system

    options, params = MODELS[name]
    system = load_system(name, options=options or None, params=params or None)
    T = system.forcing_period
    n = system.n_state
    start = flow(system, np.zeros(n), 0.0, START_PERIODS * T, steps=START_PERIODS * 8 * STEPS).y
    fine = Settings(steps=REFERENCE_STEPS)
    reference = flow(system, start, 0.0, ERROR_PERIODS * T, steps=ERROR_PERIODS * REFERENCE_STEPS, settings=fine).y
    half = flow(system, start, 0.0, ERROR_PERIODS * T, steps=ERROR_PERIODS * REFERENCE_STEPS // 2).y
    print(f"  {name}: reference RK4 {REFERENCE_STEPS} steps/period, {error_of(half, reference):.1e} from half "
          "as many steps", file=sys.stderr)
    periods = 20 if quick else (60 if name == "micro_segment" else 300)
    repeats = 2 if quick else 3
    rows = []

    def add(row, seconds_per_period, y, note=""):
        rows.append({"model": name, "row": row, "ms_per_period": 1e3 * seconds_per_period,
                     "error": error_of(y, reference), "note": note})
        print(f"  {name:14s} {row:48s} {1e3 * seconds_per_period:10.4f} ms/period  error {rows[-1]['error']:.2e}",
              file=sys.stderr, flush=True)

    def gearsym_row(label, settings, variational, steps_per_period):
        def run(k):
            return flow(system, start, 0.0, k * T, steps=k * steps_per_period, settings=settings,
                        variational=variational)
        run(2)  # warm
        seconds = best(lambda: run(periods), repeats) / periods
        add(label, seconds, run(ERROR_PERIODS).y)

    rk4, dp45 = Settings(steps=STEPS), Settings(method="dp45", rtol=1e-8, atol=1e-10)
    gearsym_row("gearsym C RK4, 1024 steps/period", rk4, False, STEPS)
    gearsym_row("gearsym C RK4, 1024 steps/period, variational", rk4, True, STEPS)
    for coarse in COARSE_STEPS:   # the same integrator at the accuracy of the peers
        gearsym_row(f"gearsym C RK4, {coarse} steps/period", Settings(steps=coarse), False, coarse)
    gearsym_row("gearsym C dp45, rtol 1e-8", dp45, False, 1)
    gearsym_row("gearsym C dp45, rtol 1e-8, variational", dp45, True, 1)
    if name == "neither_shaft" and floor is not None:
        floor.run(system.params, start, 2, STEPS)
        seconds = best(lambda: floor.run(system.params, start, periods, STEPS), repeats) / periods
        add("hand-written C RK4, 1024 steps, tabulated forcing (floor)", seconds,
            floor.run(system.params, start, ERROR_PERIODS, STEPS))

    python = load_system(name, options=options or None, params=params or None, backend="python")
    start_py = time.perf_counter()
    y_py = flow(python, start, 0.0, ERROR_PERIODS * T, steps=ERROR_PERIODS * STEPS).y
    add("gearsym Python backend, RK4 1024 steps/period", (time.perf_counter() - start_py) / ERROR_PERIODS, y_py)

    model = derive(name, options=options or None)
    f = peers.lambdified_rhs(model)
    values = [system.params[p.name] for p in model.equations.params]
    for method in ("RK45", "DOP853"):
        span = ERROR_PERIODS * T
        seconds = best(lambda: peers.solve_ivp_run(f, values, start, span, method, 1e-8, 1e-10), 1) / ERROR_PERIODS
        add(f"solve_ivp {method} rtol 1e-8 + lambdify(cse=True)", seconds,
            peers.solve_ivp_run(f, values, start, span, method, 1e-8, 1e-10),
            "no event location (what a user writes)")
    if name == "neither_shaft" and peers.jitcode_available():
        ode, _ = peers.jitcode_state(system.params)
        for rtol in (1e-10, 1e-8):
            atol = rtol * 1e-2
            peers.jitcode_run(ode, start, 2 * T, rtol, atol)
            seconds = best(lambda: peers.jitcode_run(ode, start, periods * T, rtol, atol), repeats) / periods
            add(f"JiTCODE dopri5 rtol {rtol:g}", seconds, peers.jitcode_run(ode, start, ERROR_PERIODS * T, rtol, atol))
    return rows


# --- sweeps ----------------------------------------------------------------------------------------

def bench_system():
    from gearsym.build import load_system

    options, params = MODELS["neither_shaft"]
    return load_system("neither_shaft", options=options, params=params)


def diagram(points: int, workers: int) -> dict:
    """A fixed-start brute-force bifurcation diagram over omega: every point 500 + 100 periods at 1024 RK4 steps."""
    from gearsym.analysis.plane import Axis, PlaneSettings, parameter_plane
    from gearsym.engine.executor import Executor

    system = bench_system()
    plane = PlaneSettings(transient=500, record=100, max_period=16)
    start = time.perf_counter()
    result = parameter_plane(system, Axis("omega", 0.5, 2.5, points), Axis("zeta", system.params["zeta"],
                             system.params["zeta"], 1), plane=plane, executor=Executor(workers=workers))
    seconds = time.perf_counter() - start
    labels = {}
    for p in result:
        labels[p.label] = labels.get(p.label, 0) + 1
    return {"points": points, "workers": workers, "seconds": seconds, "periods": points * 600, "labels": labels}


def carried_sweep(points: int) -> dict:
    """The up-sweep with the state carried from point to point (serial, ``gearsym.bifurcation_diagram``):
    500 + 100 periods per point, no further settling and no tangent run, so that every point integrates the
    same periods (a periodic point's exponent from its multipliers adds at most 16 variational periods)."""
    from gearsym.analysis.bifurcation import bifurcation_diagram
    from gearsym.analysis.sweep import SweepSettings
    from gearsym.engine.settings import Settings

    system = bench_system()
    ss = SweepSettings(transient=500, record=100, lyapunov_periods=0, settle=0)
    step = 2.0 / (points - 1)
    floor = peers.Floor()

    def ours():
        return bifurcation_diagram(system, start=0.5, stop=2.5, step=step, sweep="up",
                                   settings=Settings(steps=STEPS), ss=ss)

    ours_values = [p.value for p in ours().points]   # also the warm-up

    def theirs():   # the floor over the same values and periods, its state carried too
        y = np.zeros(2)
        for p in ours_values:
            y = floor.run(system.with_params(omega=float(p)).params, y, 600, STEPS)
    seconds, floor_seconds = [], []
    for _ in range(3):   # interleaved, so that both see the same machine
        seconds.append(best(ours, 1))
        floor_seconds.append(best(theirs, 1))
    return {"points": len(ours_values), "seconds": min(seconds), "floor_seconds": min(floor_seconds),
            "periods": len(ours_values) * 600}


def plane_workers(quick: bool) -> dict:
    from gearsym.analysis.plane import Axis, PlaneSettings, parameter_plane
    from gearsym.engine.executor import Executor

    system = bench_system()
    x, y = Axis("omega", 0.6, 2.4, 6 if quick else 24), Axis("zeta", 0.03, 0.15, 3 if quick else 12)
    plane = PlaneSettings(quantity="lambda1", transient=200, record=50, max_period=8)
    out = {}
    results = {}
    for workers in (1, 2):
        start = time.perf_counter()
        results[workers] = parameter_plane(system, x, y, plane=plane, executor=Executor(workers=workers))
        out[f"workers_{workers}_seconds"] = time.perf_counter() - start
    same = all(a.label == b.label and (a.value == b.value or (math.isnan(a.value) and math.isnan(b.value)))
               for a, b in zip(results[1], results[2]))
    return out | {"points": x.count * y.count, "periods_per_point": 250, "identical": same}


def lambda1_rows(quick: bool) -> list[dict]:
    from gearsym.analysis.lyapunov import LyapunovSettings, lyapunov
    from gearsym.engine.settings import Settings

    system = bench_system()
    T = system.forcing_period
    transient, record = (100, 100) if quick else (500, 1000)
    rows = []
    for steps in LAMBDA1_STEPS:
        lyapunov(system, settings=Settings(steps=steps), lyap=LyapunovSettings(transient=0, duration=20))  # warm
        start = time.perf_counter()
        result = lyapunov(system, settings=Settings(steps=steps),
                          lyap=LyapunovSettings(transient=transient, duration=record))
        rows.append({"row": f"gearsym.lyapunov: C RK4 {steps} steps/period, variational with saltation, "
                            "QR once a period", "steps": steps,
                     "seconds": time.perf_counter() - start, "lambda1": float(result.exponents_per_time[0]),
                     "error": float(result.error[0]), "label": f"± {float(result.error[0]):.2g}"})
    if peers.jitcode_available():
        ode, _ = peers.jitcode_tangent(system.params)
        start = time.perf_counter()
        y0 = peers.jitcode_run(ode, [0, 0, 1, 0], transient * T, 1e-10, 1e-12)[:2]
        value = peers.jitcode_lambda1(ode, y0, T, record, 1e-10, 1e-12)
        rows.append({"row": "JiTCODE dopri5 rtol 1e-10, hand-written tangent (no saltation), renormalised per period",
                     "seconds": time.perf_counter() - start, "lambda1": value, "label": ""})
    for r in rows:
        r["periods"] = transient + record
        print(f"  lambda1 {r['row'][:60]:60s} {r['seconds']:.3f} s  lambda1 = {r['lambda1']:.5g}", file=sys.stderr)
    return rows


def resonance() -> dict:
    from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
    from gearsym.build import load_system

    system = load_system("neither_shaft")
    start = time.perf_counter()
    branches = resonance_curve(system, start=0.5, stop=2.0, cont=ContinuationSettings(subharmonics=(2,)))
    return {"seconds": time.perf_counter() - start, "branches": len(branches),
            "points": sum(len(b.points) for b in branches),
            "subharmonic_points": sum(len(b.points) for b in branches if b.multiple == 2)}


# --- derive, generate, compile: cold and cached ----------------------------------------------------

STARTUP = r"""
import json, sys, time
start = time.perf_counter()
import gearsym
from gearsym.engine.integrate import flow
s = gearsym.load_system(sys.argv[1])
loaded = time.perf_counter() - start
flow(s, [0.0] * s.n_state, 0.0, s.forcing_period, steps=1024)
print(json.dumps({"load": loaded, "first_period": time.perf_counter() - start, "sympy": "sympy" in sys.modules}))
"""


def startup_rows(models: list[str]) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="gearsym-bench-cache-") as cache:
        env = dict(os.environ, GEARSYM_CACHE_DIR=cache)
        for name in models:
            for phase in ("cold", "cached"):
                wall = time.perf_counter()
                out = subprocess.run([sys.executable, "-c", STARTUP, name], capture_output=True, text=True, env=env,
                                     cwd=ROOT, check=True)
                report = json.loads(out.stdout.strip().splitlines()[-1])
                rows.append({"model": name, "phase": phase, "process_seconds": time.perf_counter() - wall} | report)
                print(f"  {name:14s} {phase:6s} first period after {report['first_period']:.3f} s "
                      f"(sympy imported: {report['sympy']})", file=sys.stderr, flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller counts (a first look; numbers are rougher)")
    ap.add_argument("--out", default=None, help="the page to write (default docs/performance.md; none with --quick)")
    ap.add_argument("--json", default=None, help="raw results (default benchmarks/results-run.json; none with --quick)")
    ap.add_argument("--skip-cold", action="store_true", help="skip the cold derive/generate/compile timings")
    ap.add_argument("--render", default=None, metavar="JSON",
                    help="only write the page from the raw results of an earlier run")
    args = ap.parse_args(argv)
    if args.render:
        out = Path(args.out or ROOT / "docs" / "performance.md")
        write_report(json.loads(Path(args.render).read_text()), out)
        print(f"wrote {out}", file=sys.stderr)
        return 0
    out = args.out or (None if args.quick else str(ROOT / "docs" / "performance.md"))
    raw = args.json or (None if args.quick else str(ROOT / "benchmarks" / "results-run.json"))
    command = "python -m benchmarks" + (" --quick" if args.quick else "") + (" --skip-cold" if args.skip_cold else "")
    results = {"machine": machine(), "command": command, "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    floor = peers.Floor()
    print("periods per second ...", file=sys.stderr)
    results["integration"] = [row for name in MODELS for row in integration_rows(name, args.quick, floor)]
    print("lambda1 at one frequency ...", file=sys.stderr)
    results["lambda1"] = lambda1_rows(args.quick)
    points = 100 if args.quick else 1000
    print(f"{points}-point fixed-start diagram, 1 and 2 workers ...", file=sys.stderr)
    results["diagram"] = [diagram(points, w) for w in (1, 2)]
    results["carried"] = carried_sweep(20 if args.quick else 100)
    results["floor_ms_per_period"] = next(r["ms_per_period"] for r in results["integration"]
                                          if r["row"].endswith("(floor)"))
    print("parameter plane, 1 and 2 workers ...", file=sys.stderr)
    results["plane"] = plane_workers(args.quick)
    print("resonance curve with its 1/2 subharmonic ...", file=sys.stderr)
    results["resonance"] = resonance()
    if not args.skip_cold:
        print("derive, generate, compile: cold and cached ...", file=sys.stderr)
        results["startup"] = startup_rows(list(MODELS))
    results["machine"]["load_average_at_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    if raw:
        Path(raw).write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {raw}", file=sys.stderr)
    if out:
        write_report(results, Path(out))
        print(f"wrote {out}", file=sys.stderr)
    else:
        print(json.dumps(results, indent=2))
    return 0
