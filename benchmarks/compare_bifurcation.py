"""Compare the labels (and orbits) of two bifurcation tables of the same command, point by point.

``python -m benchmarks.compare_bifurcation OLD.csv NEW.csv`` prints one line per point whose label differs, the
largest state difference over the points whose labels agree (the samples of a period-n orbit matched over its
n cyclic shifts), and the transient periods the new table's reasons report. It reads the tables with the csv
module only, so it judges the tables, not the code that wrote them.
"""

from __future__ import annotations

import csv
import re
import sys
from collections import defaultdict

import numpy as np


def points(path: str) -> dict:
    rows = defaultdict(list)
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        states = [c for c in reader.fieldnames if c not in ("sweep", "omega", "sample")][:2]
        for r in reader:
            rows[(r["sweep"], round(float(r["omega"]), 9))].append(r)
    out = {}
    for key, rs in rows.items():
        samples = np.array([[float(r[c]) for c in states] for r in rs if r["sample"] != ""])
        out[key] = (rs[0]["label"], int(rs[0]["period"]), samples, rs[0]["reason"])
    return out


def orbit_gap(a: np.ndarray, b: np.ndarray, n: int) -> float:
    """The largest state difference between the last n samples of two recordings of a period-n orbit, over shifts."""
    if n == 0 or len(a) < n or len(b) < n:
        return float("nan")
    x, y = a[-n:], b[-n:]
    return min(float(np.max(np.abs(np.roll(x, k, axis=0) - y))) for k in range(n))


def main(old_path: str, new_path: str) -> int:
    old, new = points(old_path), points(new_path)
    common = sorted(set(old) & set(new), key=lambda k: (k[0] != "up", k[1] if k[0] == "up" else -k[1]))
    differ, gaps, used = [], [], []
    for key in common:
        (la, na, sa, ra), (lb, nb, sb, rb) = old[key], new[key]
        if la != lb:
            differ.append(f"{key[0]} {key[1]:g}: {la} -> {lb}\n    old: {ra}\n    new: {rb}")
        elif na:
            gaps.append((orbit_gap(sa, sb, na), key))
        m = re.search(r"transient stopped after (\d+) periods", rb)
        used.append(int(m.group(1)) if m else None)
    print(f"{len(common)} points in both ({len(old)} old, {len(new)} new); {len(differ)} labels differ")
    for line in differ:
        print(line)
    if gaps:
        worst = max(gaps)
        print(f"largest orbit difference where the labels agree: {worst[0]:.3g} at {worst[1]}")
    stopped = [u for u in used if u is not None]
    print(f"transient stopped early at {len(stopped)} points (median {np.median(stopped) if stopped else 0:g}, "
          f"max {max(stopped) if stopped else 0} periods); full transient at {len(used) - len(stopped)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:3]))
