"""Measures: our value of a stated number, computed from the results read back (never typed in).

Each factory returns a function ``results -> Ours`` where ``results`` maps a
job id to its loaded result (:mod:`gearsym.reproduce.runner`). A measure whose
job was not run returns ``None`` (the verdict is then "not computed").
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from gearsym.reproduce.framework import NONPERIODIC, Ours
from gearsym.reproduce.plots import runs

BIFURCATION_LABELS = ("period-doubling", "fold", "neimark-sacker")
LABEL_OF = {"NHS": "period-1", "simple harmonic": "period-1", "1T": "period-1", "2T": "period-2", "3T": "period-3",
            "4T": "period-4", "5T": "period-5", "6T": "period-6", "chaotic": "chaotic", "unstable": "nonperiodic"}


def _labels(which) -> frozenset[str]:
    if which == "nonperiodic":
        return NONPERIODIC
    return frozenset([which] if isinstance(which, str) else which)


def needs(*jobs: str):
    """Decorator for a measure body ``f(results) -> Ours``: ``None`` unless every job's result is there."""
    def wrap(body):
        def measure(results: dict):
            if any(j not in results for j in jobs):
                return None
            return body(results)
        measure.jobs = jobs
        return measure
    return wrap


# --- resonance curves ------------------------------------------------------------------------------

def unstable_runs(branch) -> list[tuple[float, float]]:
    """The ``(lo, hi)`` parameter spans of the unstable stretches of a branch, each extended to the located
    bifurcation points (period doubling, fold, Neimark-Sacker) next to it."""
    pts = branch.points
    out = []
    k = 0
    while k < len(pts):
        if pts[k].stable is False:
            j = k
            while j + 1 < len(pts) and pts[j + 1].stable is False:
                j += 1
            lo_k = k - 1 if k > 0 and pts[k - 1].label in BIFURCATION_LABELS else k
            hi_k = j + 1 if j + 1 < len(pts) and pts[j + 1].label in BIFURCATION_LABELS else j
            vals = [p.value for p in pts[lo_k:hi_k + 1]]
            out.append((min(vals), max(vals)))
            k = j + 1
        else:
            k += 1
    return out


def _overlap(a: tuple[float, float], b: tuple[float, float]) -> float:
    return min(a[1], b[1]) - max(a[0], b[0])


def nearest_run(spans: Iterable[tuple[float, float]], near: tuple[float, float], *, reach: float = 0.3):
    """The span overlapping ``near`` the most, else the one whose centre is nearest (within ``reach``)."""
    spans = list(spans)
    if not spans:
        return None
    best = max(spans, key=lambda s: (_overlap(s, near), -abs((s[0] + s[1]) / 2 - (near[0] + near[1]) / 2)))
    if _overlap(best, near) >= 0:
        return best
    best = min(spans, key=lambda s: abs((s[0] + s[1]) / 2 - (near[0] + near[1]) / 2))
    return best if min(abs(best[0] - near[1]), abs(best[1] - near[0])) <= reach else None


def unstable_interval(job: str, multiple: int, near: tuple[float, float]):
    @needs(job)
    def m(results):
        curve = results[job]
        spans = [s for br in curve.of(multiple) for s in unstable_runs(br)]
        run = nearest_run(spans, near)
        if run is None:
            return Ours(None, f"no unstable stretch on the {multiple}T branch near {near[0]:g}–{near[1]:g}"
                        + (f" ({curve.note})" if curve.note else ""))
        return Ours(run, f"unstable stretches of the {multiple}T branch: "
                    + ", ".join(f"{a:.4g}–{b:.4g}" for a, b in spans))
    return m


def unstable_absent(job: str, multiple: int):
    @needs(job)
    def m(results):
        spans = [s for br in results[job].of(multiple) for s in unstable_runs(br)]
        if not results[job].of(multiple):
            return Ours(None, f"no {multiple}T branch was traced")
        return Ours("absent" if not spans else "present",
                    "unstable on " + ", ".join(f"{a:.4g}–{b:.4g}" for a, b in spans) if spans else "every point stable")
    return m


def peak(job: str, multiple: int, window: tuple[float, float] = (-math.inf, math.inf)):
    """The largest amplitude of the branches of ``multiple`` inside ``window``: ``(amplitude, where)``."""
    def value(results):
        best = None
        for br in results[job].of(multiple):
            for p in br.points:
                if window[0] <= p.value <= window[1] and math.isfinite(p.amplitude):
                    if best is None or p.amplitude > best[0]:
                        best = (p.amplitude, p.value)
        return best
    return value


def peak_value(job: str, multiple: int, window=(-math.inf, math.inf)):
    @needs(job)
    def m(results):
        best = peak(job, multiple, window)(results)
        return Ours(None, f"no {multiple}T branch") if best is None else Ours(best[0], f"at omega = {best[1]:.4g}")
    return m


def peak_ratio(num: tuple, den: tuple):
    """``peak(*num) / peak(*den)``, each given as ``(job, multiple, window)``."""
    @needs(num[0], den[0])
    def m(results):
        a, b = peak(*num)(results), peak(*den)(results)
        if a is None or b is None:
            return Ours(None, "a branch is missing")
        return Ours(a[0] / b[0], f"{a[0]:.4g} (at {a[1]:.4g}) / {b[0]:.4g} (at {b[1]:.4g})")
    return m


def local_peak(job: str, multiple: int, near: float, window: tuple[float, float]):
    """The location of the local amplitude maximum of the branch nearest ``near`` inside ``window``."""
    @needs(job)
    def m(results):
        found = []
        for br in results[job].of(multiple):
            pts = [p for p in br.points if window[0] <= p.value <= window[1]]
            for a, b, c in zip(pts, pts[1:], pts[2:]):
                if b.amplitude > a.amplitude and b.amplitude >= c.amplitude:
                    found.append((b.value, b.amplitude))
        if not found:
            return Ours(None, f"no local maximum of the {multiple}T branch in {window[0]:g}–{window[1]:g}")
        where, amp = min(found, key=lambda f: abs(f[0] - near))
        return Ours(where, f"local maxima at " + ", ".join(f"{w:.4g} (A = {a:.3g})" for w, a in found))
    return m


def pd_points(job: str, multiple: int = 1):
    @needs(job)
    def m(results):
        vals = sorted(p.value for br in results[job].of(multiple) for p in br.points if p.label == "period-doubling")
        if len(vals) < 2:
            return Ours(None, f"period doubling at {', '.join(f'{v:.4g}' for v in vals) or 'no point'}")
        return Ours((vals[0], vals[-1]), "period-doubling points " + ", ".join(f"{v:.5g}" for v in vals))
    return m


def trend(values_of, *, decreasing: bool = True, what: str = "peak amplitude"):
    """``"decreasing"`` (never rising, falling at least once) / ``"increasing"`` / ``"mixed"`` of a sequence
    computed by ``values_of(results)``."""
    def m(results):
        vals = values_of(results)
        if vals is None:
            return None
        if any(v is None for v in vals):
            return Ours(None, "a value is missing")
        d = np.diff(vals)
        word = ("decreasing" if np.all(d <= 0) and np.any(d < 0) else
                "increasing" if np.all(d >= 0) and np.any(d > 0) else "mixed")
        return Ours(word, f"{what}: " + ", ".join(f"{v:.4g}" for v in vals))
    return m


# --- bifurcation diagrams --------------------------------------------------------------------------

def _points(results, job, sweep):
    res = results[job]
    return res.sweep(sweep) or res.points


def label_interval(job: str, labels, near: tuple[float, float], *, sweep: str = "up", reach: float = 0.2):
    """The run of consecutive points with a label in ``labels`` that best covers ``near``."""
    want = _labels(labels)

    @needs(job)
    def m(results):
        spans = runs(_points(results, job, sweep), lambda p: p.label in want)
        run = nearest_run(spans, near, reach=reach)
        if run is None:
            return Ours(None, f"no run of {'/'.join(sorted(want))} near {near[0]:g}–{near[1]:g}")
        return Ours(run, "")
    return m


def label_end(job: str, labels, near: float, *, end: str, sweep: str = "up", reach: float = 0.2):
    """The ``end`` (``"lower"`` or ``"upper"``) of the run of ``labels`` whose such end is nearest ``near``."""
    want = _labels(labels)

    @needs(job)
    def m(results):
        spans = runs(_points(results, job, sweep), lambda p: p.label in want)
        ends = [s[0] if end == "lower" else s[1] for s in spans]
        if not ends:
            return Ours(None, f"no {'/'.join(sorted(want))} point in the sweep")
        best = min(ends, key=lambda e: abs(e - near))
        if abs(best - near) > reach:
            return Ours(None, f"the nearest {end} end of a {'/'.join(sorted(want))} run is at {best:.4g}")
        return Ours(best, "")
    return m


def label_at(job: str, value: float, *, sweep: str = "up"):
    @needs(job)
    def m(results):
        pts = _points(results, job, sweep)
        p = min(pts, key=lambda q: abs(q.value - value))
        return Ours(p.label, f"at the grid point {p.value:.4g}")
    return m


def map_label(job: str):
    @needs(job)
    def m(results):
        r = results[job]
        return Ours(r.label, "" if r.lambda1 is None else f"lambda1 = {r.lambda1:.4g} per unit time")
    return m


def labels_at(job: str, values: tuple[float, ...], paper_label: str, *, sweep: str = "up"):
    """The paper's label at every value: ours is the paper's label if all agree, else the first that differs."""
    from gearsym.reproduce.framework import labels_agree

    @needs(job)
    def m(results):
        pts = _points(results, job, sweep)
        found = []
        for v in values:
            p = min(pts, key=lambda q: abs(q.value - v))
            found.append((v, p.label))
        bad = [(v, lab) for v, lab in found if labels_agree(paper_label, lab) != 0]
        text = ", ".join(f"{v:g}: {lab}" for v, lab in found)
        if not bad:
            return Ours(paper_label, text)
        close = all(labels_agree(paper_label, lab) == 1 for _, lab in bad)
        return Ours(bad[0][1] if close else f"{len(bad)} of {len(found)} differ", text)
    return m


def jumps(points, *, factor: float = 4.0, floor: float = 0.02) -> list[float]:
    """Where the sampled response jumps: the midpoints between consecutive points of a sweep whose mean sample
    changes by more than ``factor`` times the change on either side (an isolated step, not a steep but continuous
    rise such as a resonance peak) and by more than ``floor`` of the whole range of the means."""
    vals = [(p.value, float(np.mean(p.samples))) for p in points if len(p.samples) and np.all(np.isfinite(p.samples))]
    if len(vals) < 3:
        return []
    x = np.array([v for v, _ in vals])
    y = np.array([m for _, m in vals])
    d = np.abs(np.diff(y))
    span = float(y.max() - y.min())
    found = []
    for k in range(len(d)):
        side = max(d[k - 1] if k > 0 else 0.0, d[k + 1] if k + 1 < len(d) else 0.0)
        if d[k] > factor * side and d[k] > floor * span:
            found.append(float((x[k] + x[k + 1]) / 2))
    return found


def jump_near(job: str, near: float, *, sweep: str = "up", reach: float = 0.1):
    @needs(job)
    def m(results):
        found = jumps(_points(results, job, sweep))
        if not found:
            return Ours(None, "no jump in the sweep")
        best = min(found, key=lambda j: abs(j - near))
        text = "jumps at " + ", ".join(f"{j:.4g}" for j in found)
        if abs(best - near) > reach:
            return Ours(None, text)
        return Ours(best, text)
    return m


def sweep_max(job: str, *, sweep: str = "up"):
    """The largest sample size (max |sample|) of a sweep."""
    def value(results):
        pts = _points(results, job, sweep)
        vals = [float(np.max(np.abs(p.samples))) for p in pts if len(p.samples)]
        return max(vals) if vals else None
    return value


def chaos(job: str, *, sweep: str | None = None):
    """``"present"`` with where, or ``"absent"``: points labelled chaotic in a sweep (both sweeps by default)."""
    @needs(job)
    def m(results):
        res = results[job]
        pts = res.sweep(sweep) if sweep else res.points
        where = sorted({p.value for p in pts if p.label == "chaotic"})
        if not where:
            top = max((p.lambda1_per_period for p in pts if math.isfinite(p.lambda1_per_period)), default=math.nan)
            return Ours("absent", f"no chaotic point; largest lambda1 {top:.3g} per period")
        return Ours("present", f"{len(where)} chaotic points on {where[0]:.4g}–{where[-1]:.4g}")
    return m


# --- maps ------------------------------------------------------------------------------------------

def exponent(job: str):
    """The largest exponent of a Poincaré map's trajectory, per unit time (the note gives it per period)."""
    @needs(job)
    def m(results):
        r = results[job]
        if r.lambda1 is None:
            return Ours(None, "no exponent computed")
        return Ours(r.lambda1, f"± {r.lambda1_error:.2g} per unit time; {r.lambda1_per_period:.4g} per forcing period; "
                    f"label {r.label}")
    return m


def parameter(job: str, name: str, *, scale: float = 1.0, note: str = ""):
    """A parameter of the job's compiled system (read from its table's sidecar), times ``scale``."""
    @needs(job)
    def m(results):
        params = results[job].meta.get("params", {})
        if name not in params:
            return Ours(None, f"{name} is not a parameter of the model")
        return Ours(params[name] * scale, note or f"{name} = {params[name]:g}" + (f" × {scale:g}" if scale != 1 else ""))
    return m


def setting(job: str, name: str, *, note: str = ""):
    """A setting of the job's recipe (as run)."""
    @needs(job)
    def m(results):
        value = results[job].job.get(name)
        return Ours(value, note or f"{name} of the job")
    return m


def constant(value, note: str):
    """A value fixed by the engine itself (not by this reproduction), e.g. the RK4 steps per period."""
    def m(results):
        return Ours(value, note)
    return m
