"""Lanes against the scalar path (issue 22): CPU seconds per core of a basin map's and a λ1 map's points.

Run from the repository root: ``python benchmarks/lanes.py [--main REPO] [--repeats N] [--cells K]``.

First the lane kernel alone (:func:`kernel`: two blocks of lanes against one ``flow`` per start), then the
three paths below.

Three paths over the same points, each in its own process, timed by that process's CPU clock (one core, so
"per core"), interleaved and repeated ``--repeats`` times; the ratios are taken within each repeat and their
median reported, because the machine is shared:

* ``main``: the scalar path of the checkout ``REPO`` (default /work/main), the reference of issue 22's
  targets: one ``settle`` per basin cell, one ``evaluate`` per map point, with that checkout's library (from
  before the early stop of the transient: each point runs the whole transient);
* ``scalar``: this checkout's scalar path (``lanes=False``: ``settle``, ``evaluate``), at its defaults (the
  transient stopped early once the samples repeat);
* ``lanes``: this checkout's lane path (``settle_lanes``, ``evaluate_lanes``, on the blocks ``task_blocks`` gives
  one worker), likewise.

The points: every ``--cells``-th cell, in grid order, of the 200 x 200 basin map of ``neither_shaft`` at
omega = 0.79 over x_m in [-10, 6], x_m_d in [-6, 6] (docs/charts.md's window), and every ``--cells``-th point
of the 60 x 20 λ1 map over omega in [0.5, 2.5], zeta in [0.02, 0.2] (README's map), at the default settings.
``scalar`` and ``lanes`` must give the same results to the bit (labels, reasons, states, λ1). Against ``main``
the labels and periods must be equal, and the reasons but for the early stop's note; the differences of the
shooting states, the end states and λ1 are measured and printed (:func:`against_main`). ``--paths`` runs a
subset (``main,lanes`` for the whole grids, ``--cells 1``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def _points(stride: int):
    import numpy as np

    xs, ys = np.linspace(-10.0, 6.0, 200), np.linspace(-6.0, 6.0, 200)
    cells = [(float(x), float(y)) for y in ys for x in xs][::stride]
    omegas, zetas = np.linspace(0.5, 2.5, 60), np.linspace(0.02, 0.2, 20)
    plane = [(float(w), float(z)) for z in zetas for w in omegas][::max(1, stride // 40)]
    return cells, plane


def worker(repo: str, path: str, stride: int) -> dict:
    sys.path.insert(0, repo)
    import numpy as np

    import gearsym
    from gearsym.analysis import basins, plane

    assert Path(gearsym.__file__).resolve().is_relative_to(Path(repo).resolve()), gearsym.__file__
    system = gearsym.load_system("neither_shaft", backend="c")
    at = system.with_params(omega=0.79)
    cells, grid = _points(stride)
    starts = [np.array([x, v]) for x, v in cells]
    ps = plane.PlaneSettings(quantity="lambda1")
    from gearsym.engine.settings import Settings

    settings = Settings()
    basins.settle(at, starts[0])   # warm: imports, the library's first call
    out = {}
    t = time.process_time()
    if path == "lanes":   # the executor's tasks of one worker
        from gearsym.analysis.lanes import task_blocks

        outcomes = [o for block in task_blocks(starts, 1) for o in basins.settle_lanes(at, block)]
    else:
        outcomes = [basins.settle(at, y0) for y0 in starts]
    out["basins_cpu"] = time.process_time() - t
    out["basins"] = [[o.label, o.period, o.reason, list(map(float, o.end_state)),
                      None if o.shooting_state is None else list(map(float, o.shooting_state))] for o in outcomes]
    systems = [system.with_params(omega=w, zeta=z) for w, z in grid]
    t = time.process_time()
    if path == "lanes":
        from gearsym.analysis.lanes import task_blocks

        values = [v for block in task_blocks(systems, 1) for v in plane.evaluate_lanes(list(block), settings, ps)]
    else:
        values = [plane.evaluate(s, settings, ps) for s in systems]
    out["map_cpu"] = time.process_time() - t
    out["map"] = [[float(v), label] for v, label in values]
    out["cells"], out["points"] = len(starts), len(systems)
    return out


def kernel(repeats: int) -> dict:
    """The lane kernel alone: 16 starts of neither_shaft at omega = 0.79 over 100 periods of 1024 steps, state only,
    as two blocks of lanes (``lane_flows``) against 16 ``flow`` calls; CPU seconds, the same bits asserted."""
    import numpy as np

    import gearsym
    from gearsym.engine.integrate import flow
    from gearsym.engine.lanes import lane_flows

    s = gearsym.load_system("neither_shaft", backend="c").with_params(omega=0.79)
    T = s.forcing_period
    starts = [np.array([x, v]) for x in (-8.0, -3.0, 0.0, 5.0) for v in (-4.0, 4.0)] * 2
    starts = [y * (1 + 0.01 * k) for k, y in enumerate(starts)]
    ratios = []
    for _ in range(repeats):
        t = time.process_time()
        lanes = lane_flows([s] * len(starts), starts, [(0.0, 100 * T)] * len(starts), steps=100 * 1024)
        t_lanes = time.process_time() - t
        t = time.process_time()
        alone = [flow(s, y0, 0.0, 100 * T, steps=100 * 1024) for y0 in starts]
        t_alone = time.process_time() - t
        assert all(np.array_equal(a.y, b.y) and a.events == b.events for a, b in zip(lanes, alone))
        ratios.append(t_alone / t_lanes)
    return {"kernel: flow / lanes (median)": statistics.median(ratios), "kernel ratios": ratios}


STOPPED = re.compile(r" \(transient stopped after \d+ periods: a block repeated\)")


def against_main(main: dict, lanes: dict) -> dict:
    """The lanes' results against ``main``'s: labels and periods equal (asserted), reasons equal but for the early
    stop's note (asserted); the largest differences of the shooting states, end states and λ1 (measured)."""
    import math

    stopped, shoot, end = 0, 0.0, 0.0
    for a, b in zip(main["basins"], lanes["basins"], strict=True):
        assert a[:2] == b[:2], f"a basin cell's label differs: {a[:3]} against {b[:3]}"
        assert STOPPED.sub("", b[2]) == a[2], f"a basin cell's reason differs: {a[2]!r} against {b[2]!r}"
        stopped += b[2] != a[2]
        if (a[4] is None) != (b[4] is None):
            raise AssertionError(f"one path shot an orbit, the other did not: {a[:3]}")
        if a[4] is not None:
            shoot = max(shoot, max(abs(u - v) for u, v in zip(a[4], b[4])))
        if all(map(math.isfinite, a[3])):
            end = max(end, max(abs(u - v) for u, v in zip(a[3], b[3])))
    lam, same, diff = 0.0, 0, []
    for (va, la), (vb, lb) in zip(main["map"], lanes["map"], strict=True):
        assert la == lb, f"a map point's label differs: {la} against {lb}"
        if va == vb:
            same += 1
        elif math.isfinite(va):
            lam = max(lam, abs(va - vb))
            diff.append(abs(va - vb))
    return {"against main: basin cells whose transient stopped early": stopped,
            "against main: largest shooting-state difference": shoot,
            "against main: largest end-state difference": end,
            "against main: map points with the same lambda1 bits": same,
            "against main: largest lambda1 difference": lam,
            "against main: lambda1 differences above 1e-10": sum(d > 1e-10 for d in diff)}


def _run(repo: str, path: str, stride: int, cache: str) -> dict:
    env = dict(os.environ, GEARSYM_CACHE_DIR=cache)
    done = subprocess.run([sys.executable, __file__, "--worker", repo, path, str(stride)], capture_output=True,
                          text=True, env=env, cwd=repo, timeout=3600)
    if done.returncode:
        raise SystemExit(f"{path} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--main", default="/work/main")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cells", type=int, default=400, help="take every K-th basin cell (and every K/40-th map point)")
    ap.add_argument("--paths", default="main,scalar,lanes", help="the paths run, of main, scalar and lanes")
    ap.add_argument("--worker", nargs=3)
    args = ap.parse_args()
    if args.worker:
        repo, path, stride = args.worker
        print(json.dumps(worker(repo, path, int(stride))))
        return 0
    stride = args.cells
    paths = args.paths.split(",")
    if "lanes" not in paths or not set(paths) <= {"main", "scalar", "lanes"}:
        raise SystemExit("--paths: lanes and any of main, scalar")
    kernel_report = kernel(max(args.repeats, 5))
    cache = os.environ.get("GEARSYM_CACHE_DIR", str(Path.home() / ".cache" / "gearsym"))
    runs = {path: [] for path in paths}
    load = [os.getloadavg()]
    for _ in range(args.repeats):
        for path, repo, where in (("main", args.main, cache + "-main"), ("scalar", str(HERE), cache),
                                  ("lanes", str(HERE), cache)):
            if path in runs:
                runs[path].append(_run(repo, path, stride, where))
    load.append(os.getloadavg())
    first = runs["lanes"][0]
    for path, results in runs.items():
        for r in results:
            if path == "main":
                continue
            assert r["basins"] == first["basins"], f"{path}: the basin outcomes differ from the lanes'"
            assert r["map"] == first["map"], f"{path}: the map values differ from the lanes'"
    report = {"cells": first["cells"], "points": first["points"], "load": load, "repeats": args.repeats,
              **kernel_report}
    if "main" in runs:
        report |= against_main(runs["main"][0], first)
    for key in ("basins_cpu", "map_cpu"):
        for base in [p for p in paths if p != "lanes"]:
            ratios = [b[key] / a[key] for a, b in zip(runs["lanes"], runs[base])]
            report[f"{key}: {base} / lanes"] = statistics.median(ratios)
        for path in runs:
            report[f"{key} {path} (median s)"] = statistics.median(r[key] for r in runs[path])
    labels = {}
    for row in first["basins"]:
        labels[row[0]] = labels.get(row[0], 0) + 1
    report["basin labels"] = labels
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
