"""The cost of the built-in planetary set: cold build, a cached command's start, and C RK4 against its floor.

Run from the repository root::

    python -m benchmarks.planetary    # writes benchmarks/results-planetary.json, its section of docs/performance.md
    python -m benchmarks.planetary --floor-only    # only C RK4 against the floor, printed (minutes less)
    python -m benchmarks.planetary --start-only    # only the cached commands' start, printed

One run measures, each in the same run so that the ratios are comparable:

* a cold ``gearsym.load_system("planetary")`` (derive, generate, compile,
  manifest) and one forcing period, in a fresh interpreter with an empty
  ``GEARSYM_CACHE_DIR``, then the same cached;
* every cached command of ``tests/compile/test_cached_start.py`` in a fresh
  interpreter, timed to its first integration with that test's probe (wall
  and CPU seconds, and whether sympy was imported), the median of 5, with
  bytecode as an installed gearsym has it; and ``periodic planetary``
  compiling gearsym from source at every start (:func:`cached_commands`);
* gearsym's C RK4 (1024 steps a period, event location on) against
  ``benchmarks/planetary_floor.c``, a hand-written RK4 of the same equations
  with the stiffness tabulated, after checking that both compute the same
  trajectory (1e-12) where no tooth separates; then timed on that trajectory
  and on an orbit with tooth separation at all 8 meshes (where gearsym locates
  every crossing and the floor does not: their errors against a fine
  reference are reported).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import peers
from benchmarks.run import STARTUP, error_of, machine

ROOT = Path(__file__).resolve().parents[1]
STEPS = 1024
ORDER = ("omega", "mu", "i", "zeta", "ka1", "lambda_rp", "kr_rp", "zeta_rp", "eta_rp", "ka1_rp", "I_carrier", "Fm")
SEPARATING = {"ka1_rp": -0.2, "omega": 0.85}
"""The orbit of tests/analysis/test_planetary_tools.py: every mesh separates once a period."""
BEGIN = "<!-- planetary run: begin (written by python -m benchmarks.planetary) -->"
END = "<!-- planetary run: end -->"


def children_cpu() -> float:
    """CPU seconds of the finished child processes and theirs (the compiler under a cold load_system)."""
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def timed(fn, repeats: int) -> tuple[float, float]:
    """The shortest wall and the shortest CPU time of ``repeats`` calls of ``fn()`` (seconds)."""
    wall, cpu = [], []
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return min(wall), min(cpu)


def cached_commands(env: dict, runs: int) -> list[dict]:
    """Every command of tests/compile/test_cached_start.py, cached, timed to its first integration (median of ``runs``).

    Each in a fresh interpreter, as ``gearsym`` starts: first with bytecode (``PYTHONPYCACHEPREFIX``, written by one
    run of each command that is not counted, as pip writes it when it installs gearsym), then ``periodic planetary``
    compiling gearsym's modules from source at every start (a copy of the checkout's ``gearsym/`` and ``templates/``
    without ``__pycache__``, under
    ``PYTHONDONTWRITEBYTECODE=1``: how this repository's sandbox runs it).
    """
    import shutil

    from tests.compile.test_cached_start import COMMANDS, PLANETARY, PROBE

    cases = [(f"{argv[0]} {argv[1]}", argv) for argv, _ in (*COMMANDS.values(), *PLANETARY.values())]
    rows = []
    with tempfile.TemporaryDirectory(prefix="gearsym-bytecode-") as scratch:
        with_bytecode = {k: v for k, v in env.items() if k != "PYTHONDONTWRITEBYTECODE"} | {
            "PYTHONPYCACHEPREFIX": str(Path(scratch) / "pycache")}
        source = Path(scratch) / "source"
        for folder in ("gearsym", "templates"):   # the checkout's layout: the same sources, so the same cache keys
            shutil.copytree(ROOT / folder, source / folder, ignore=shutil.ignore_patterns("__pycache__"))
        from_source = env | {"PYTHONDONTWRITEBYTECODE": "1"}
        for condition, where, environment, chosen in (("bytecode", ROOT, with_bytecode, cases),
                                                      ("source", source, from_source, cases[-2:-1])):
            for name, argv in chosen:
                probes = []
                for run in range(runs + (condition == "bytecode")):
                    out = subprocess.run([sys.executable, "-c", PROBE, repr(time.time()), *argv], capture_output=True,
                                         text=True, env=environment, cwd=where, check=True)
                    if run or condition == "source":   # the first run with bytecode writes it
                        probes.append(json.loads(out.stderr.strip().splitlines()[-1]))
                assert all(p["code"] == 0 and "since_launch" in p for p in probes), name
                if condition == "source":
                    assert not (source / "gearsym" / "__pycache__").exists(), "no bytecode was written"
                rows.append({"phase": "cached command", "command": f"gearsym {name}", "bytecode": condition,
                             "since_launch": statistics.median(p["since_launch"] for p in probes),
                             "cpu": statistics.median(p["cpu"] for p in probes),
                             "runs": [[p["since_launch"], p["cpu"]] for p in probes],
                             "sympy": any(p["loaded"] or p["at_exit"] for p in probes)})
                print(f"  cached gearsym {name} ({condition}): first integration after {rows[-1]['since_launch']:.3f} s "
                      f"({rows[-1]['cpu']:.3f} CPU s)", file=sys.stderr, flush=True)
    return rows


def startup(cache: str, *, runs: int = 5, cold: bool = True) -> list[dict]:
    """Cold, then cached: load_system + one period in a fresh interpreter; then the cached commands' first
    integration (:func:`cached_commands`). Without ``cold`` only the latter (the models are built first)."""
    env = dict(os.environ, GEARSYM_CACHE_DIR=cache)
    rows = []
    for phase in ("cold", "cached") if cold else ():
        wall, cpu = time.perf_counter(), children_cpu()
        out = subprocess.run([sys.executable, "-c", STARTUP, "planetary"], capture_output=True, text=True, env=env,
                             cwd=ROOT, check=True)
        report = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append({"phase": phase, "process_seconds": time.perf_counter() - wall,
                     "process_cpu_seconds": children_cpu() - cpu} | report)
        print(f"  planetary {phase}: first period after {report['first_period']:.3f} s; process "
              f"{rows[-1]['process_seconds']:.2f} s wall, {rows[-1]['process_cpu_seconds']:.2f} s CPU with its "
              f"compiler (sympy imported: {report['sympy']})", file=sys.stderr, flush=True)
    for name in ("micro_segment",) + (() if cold else ("planetary",)):   # the cached commands' other model
        subprocess.run([sys.executable, "-c", STARTUP, name], capture_output=True, env=env, cwd=ROOT, check=True)
    return rows + cached_commands(env, runs)


def against_floor(quick: bool) -> dict:
    from gearsym.build import load_system
    from gearsym.engine.integrate import flow
    from gearsym.engine.settings import Settings

    floor = peers.Floor(source="planetary_floor.c", function="planetary_floor_rk4", order=ORDER)
    base = load_system("planetary")
    rk4 = Settings(steps=STEPS)
    out = {}
    # 1. the same trajectory: the built-in's static state, disturbed, stays in contact at every mesh
    fm = base.params["Fm"]
    start = np.array([1 + fm / 4, 0.0] * 5) + 0.05 * np.sin(np.arange(10) + 1.0)
    T = base.forcing_period
    ours = flow(base, start, 0.0, 10 * T, steps=10 * STEPS, settings=rk4)
    assert not ours.events, "the check trajectory crosses no switching surface"
    theirs = floor.run(base.params, start, 10, STEPS)
    agreement = error_of(theirs, ours.y)
    print(f"  floor against gearsym over 10 periods in contact: {agreement:.1e}", file=sys.stderr)
    if agreement > 1e-12:
        raise SystemExit(f"the floor does not compute gearsym's trajectory: {agreement:.3g} apart")
    out["agreement"] = agreement
    periods = 20 if quick else 200
    for case, system, y0 in (("contact", base, start), ("separating", base.with_params(**SEPARATING), None)):
        T = system.forcing_period
        if y0 is None:   # onto the orbit first
            y0 = flow(system, np.array([1 + fm / 4, 0.0] * 5), 0.0, 200 * T, steps=200 * STEPS, settings=rk4).y
        reference = flow(system, y0, 0.0, 10 * T, steps=10 * 16384, settings=Settings(steps=16384)).y

        def run_ours(k):
            return flow(system, y0, 0.0, k * T, steps=k * STEPS, settings=rk4)

        def run_floor(k):
            return floor.run(system.params, y0, k, STEPS)

        run_ours(2), run_floor(2)   # warm
        ours_s, floor_s = [], []
        for _ in range(3 if quick else 7):   # interleaved, so that both see the same machine
            ours_s.append(timed(lambda: run_ours(periods), 1))
            floor_s.append(timed(lambda: run_floor(periods), 1))
        ours_cpu, floor_cpu = min(c for _, c in ours_s) / periods, min(c for _, c in floor_s) / periods
        ours_wall, floor_wall = min(w for w, _ in ours_s) / periods, min(w for w, _ in floor_s) / periods
        crossings = int(run_ours(1).events)
        out[case] = {"ms_per_period": 1e3 * ours_cpu, "floor_ms_per_period": 1e3 * floor_cpu,
                     "ratio": ours_cpu / floor_cpu, "wall_ratio": ours_wall / floor_wall,
                     "crossings_per_period": crossings,
                     "error": error_of(run_ours(10).y, reference), "floor_error": error_of(run_floor(10), reference)}
        print(f"  {case}: gearsym {out[case]['ms_per_period']:.4f} CPU ms/period, floor "
              f"{out[case]['floor_ms_per_period']:.4f}, ratio {out[case]['ratio']:.2f} (wall "
              f"{out[case]['wall_ratio']:.2f}) "
              f"({crossings} crossings a period)", file=sys.stderr, flush=True)
    return out


def section(results: dict) -> str:
    m = results["machine"]
    rows = {r["phase"]: r for r in results["startup"]}
    cold, cached = rows["cold"], rows["cached"]
    commands = [r for r in results["startup"] if r["phase"] == "cached command"]
    installed = [r for r in commands if r["bytecode"] == "bytecode"]
    slowest = max(installed, key=lambda r: r["since_launch"])
    source = next(r for r in commands if r["bytecode"] == "source")
    sympy = "yes" if any(r["sympy"] for r in commands) else "no"
    f = results["floor"]
    load = ", ".join(f"{x:.2f}" for x in m["load_average_at_start"] or [])
    lines = [
        BEGIN, "", "## The planetary set: cold build, cached start, RK4 against its floor", "",
        f"Command, from the repository root: `{results['command']}` (started {results['started']}), on "
        f"{m['cpu']}, {m['cores']} cores, {m['compiler']}; load average {load} at the start.", "",
        "Issue 20's targets for the built-in `planetary` (10 states, 16 switching surfaces, 8 time-varying "
        "stiffnesses), all from this one run:", "",
        "| what | measured | target |", "| --- | --- | --- |",
        f"| cold `load_system(\"planetary\")` + one period (derive, generate, compile; empty "
        f"`GEARSYM_CACHE_DIR`, fresh process) | {cold['first_period']:.2f} s wall; the process "
        f"{cold['process_seconds']:.2f} s wall, {cold['process_cpu_seconds']:.2f} s CPU with its compiler | < 20 s |",
        f"| the same, cached | {cached['first_period']:.3f} s, sympy imported: {'yes' if cached['sympy'] else 'no'}"
        f" | |",
        f"| a cached command's first integration after launch: the slowest of the {len(installed)} below "
        f"(`{slowest['command']}`, median of {len(slowest['runs'])}) | {slowest['since_launch']:.3f} s wall, "
        f"{slowest['cpu']:.3f} s CPU; sympy imported: {sympy} | < 0.5 s, no sympy |",
        f"| C RK4 ({STEPS} steps/period) over the hand-written floor, all meshes in contact | "
        f"{f['contact']['ratio']:.2f}× in CPU time ({f['contact']['ms_per_period']:.4f} against "
        f"{f['contact']['floor_ms_per_period']:.4f} ms/period; wall {f['contact']['wall_ratio']:.2f}×) | < 2× |",
        f"| the same on an orbit with tooth separation at all 8 meshes (`ka1_rp = -0.2`, `omega = 0.85`) | "
        f"{f['separating']['ratio']:.2f}× in CPU time ({f['separating']['ms_per_period']:.4f} against "
        f"{f['separating']['floor_ms_per_period']:.4f} ms/period; wall {f['separating']['wall_ratio']:.2f}×; "
        f"{f['separating']['crossings_per_period']} crossings a period) | |", "",
        "The floor is `benchmarks/planetary_floor.c`: RK4 of the equations `gearsym derive planetary` prints, "
        "written by hand (the 8 mesh forces once per stage, the 5 accelerations from their sums, cos and sin "
        "of the mesh phase tabulated at the half steps, no event location). Before it is timed the run checks "
        f"that it computes gearsym's trajectory: {f['agreement']:.1e} apart after 10 periods in contact. "
        "On the separating orbit gearsym locates every crossing and the floor steps over them: errors after 10 "
        f"periods against RK4 at 16384 steps/period, gearsym {f['separating']['error']:.1e}, floor "
        f"{f['separating']['floor_error']:.1e} (in contact: {f['contact']['error']:.1e} and "
        f"{f['contact']['floor_error']:.1e}).", "",
        "The cached commands are those of `tests/compile/test_cached_start.py`, each in a fresh interpreter timed "
        "by its probe (from the parent's launch to the first call of `gearsym.engine.integrate.flow`; CPU: the "
        "process's own seconds by then), with the bytecode an installed gearsym has (pip writes it when it "
        "installs; here one run of each command that is not counted writes it under `PYTHONPYCACHEPREFIX`):", "",
        "| command | wall [s], median | CPU [s], median | wall (CPU) of each run [s] |", "| --- | --- | --- | --- |",
        *[f"| `{r['command']}` | {r['since_launch']:.3f} | {r['cpu']:.3f} | "
          + ", ".join(f"{w:.2f} ({c:.2f})" for w, c in r["runs"]) + " |" for r in installed],
        "",
        f"Without bytecode, compiling gearsym's modules from source at every start (`PYTHONDONTWRITEBYTECODE=1` "
        f"and no `__pycache__`, as this repository's sandbox runs it), `{source['command']}` reached its first "
        f"integration after {source['since_launch']:.3f} s wall, {source['cpu']:.3f} s CPU (median of "
        f"{len(source['runs'])}). The load average was "
        + ", ".join(f"{x:.2f}" for x in m.get("load_average_at_end") or []) + " at the end of the run.", "",
        END,
    ]
    return "\n".join(lines) + "\n"


def write_section(results: dict, page: Path) -> None:
    from gearsym.io.atomic import write_text

    text = page.read_text()
    block = section(results)
    if BEGIN in text:
        head, rest = text.split(BEGIN, 1)
        text = head + block + rest.split(END, 1)[1].lstrip("\n")
    else:
        marker = "## Cached commands"
        text = text.replace(marker, block + "\n" + marker, 1)
    write_text(page, text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.planetary", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer periods (a first look; writes nothing unless asked)")
    ap.add_argument("--out", default=None, help="the page whose section is written (default docs/performance.md)")
    ap.add_argument("--json", default=None, help="raw results (default benchmarks/results-planetary.json)")
    ap.add_argument("--floor-only", action="store_true",
                    help="only C RK4 against the floor (no cold build); prints its results and writes nothing")
    ap.add_argument("--start-only", action="store_true",
                    help="only the cached commands' start (the models are built first, untimed); prints its results "
                         "and writes nothing")
    args = ap.parse_args(argv)
    if args.start_only:
        results = {"machine": machine(), "command": "python -m benchmarks.planetary --start-only",
                   "started": time.strftime("%Y-%m-%d %H:%M:%S")}
        with tempfile.TemporaryDirectory(prefix="gearsym-planetary-cache-") as cache:
            results["startup"] = startup(cache, cold=False)
        results["machine"]["load_average_at_end"] = list(os.getloadavg())
        print(json.dumps(results, indent=2))
        return 0
    if args.floor_only:
        results = {"machine": machine(), "command": "python -m benchmarks.planetary --floor-only"
                   + (" --quick" if args.quick else ""), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
                   "floor": against_floor(args.quick)}
        results["machine"]["load_average_at_end"] = list(os.getloadavg())
        print(json.dumps(results, indent=2))
        return 0
    out = args.out or (None if args.quick else str(ROOT / "docs" / "performance.md"))
    raw = args.json or (None if args.quick else str(ROOT / "benchmarks" / "results-planetary.json"))
    results = {"machine": machine(), "command": "python -m benchmarks.planetary" + (" --quick" if args.quick else ""),
               "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    with tempfile.TemporaryDirectory(prefix="gearsym-planetary-cache-") as cache:
        print("cold and cached start ...", file=sys.stderr)
        results["startup"] = startup(cache)
    print("C RK4 against the floor ...", file=sys.stderr)
    results["floor"] = against_floor(args.quick)
    results["machine"]["load_average_at_end"] = list(os.getloadavg())
    if raw:
        Path(raw).write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {raw}", file=sys.stderr)
    if out:
        write_section(results, Path(out))
        print(f"wrote {out}", file=sys.stderr)
    else:
        print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
