"""Aihara & Sakamoto (2022): a gear pair with neither, one or both shafts. Figures 2-10 and every stated number.

The models are the built-in ``neither_shaft``, ``one_shaft`` and ``both_shafts``
with their default convention options (docs/models.md, "Why the built-in
defaults are what they are"); the paper's parameters are those defaults. No
parameter is changed per figure except where the paper changes it (``ks2`` in
Fig. 10, ``omega`` of the maps). One extra curve uses ``mesh_coordinate=dte``,
because the spec (models.md section 4) reads the amplitude ratio in the
dynamic transmission error; its rows say so.
"""

from __future__ import annotations

import math

from gearsym.reproduce import measures as m
from gearsym.reproduce.framework import Figure, Finding, Job, Ours, Paper, Statement
from gearsym.reproduce.runner import STEPS

KEY = "aihara2022"
W = (0.2, 2.0)   # the window of the main and 1/2-subharmonic peaks: the whole traced range


def _curve(id_, model, *, params=(), options=()):
    job = Job(id_, "resonance", model, options=options, params=params,
              settings=(("start", 0.2), ("stop", 2.0), ("subharmonics", (2,))))
    return job


def _sweep(id_, model, grid, *, params=(), sweep="both", step=None, settle=None):
    quick = grid == "quick"
    settings = (("param", "omega"), ("start", 0.5), ("stop", 2.0),
                ("step", step or (0.025 if quick else 0.01)), ("sweep", sweep),
                ("transient", 300 if quick else 1000), ("record", 32),
                ("lyapunov_periods", 300 if quick else 1000), ("settle", settle or (500 if quick else 5000)))
    return Job(id_, "bifurcation", model, params=params, settings=settings)


def _map(id_, model, omega, grid):
    return Job(id_, "poincare", model, params=(("omega", omega),),
               settings=(("points", 500 if grid == "quick" else 2000), ("transient", 1000)))


NEITHER, NEITHER_DTE, ONE, BOTH = "neither_resonance", "neither_resonance_dte", "one_resonance", "both_resonance"
KS2 = (0.1, 0.25, 0.5)
FAMILY = (BOTH, "both_resonance_ks2_0.25", "both_resonance_ks2_0.5")
FAMILY_SWEEPS = ("both_bifurcation", "both_bifurcation_ks2_0.25", "both_bifurcation_ks2_0.5")


def _figures() -> tuple[Figure, ...]:
    curves = {
        2: (_curve(NEITHER, "neither_shaft"),
            _curve(NEITHER_DTE, "neither_shaft", options=(("mesh_coordinate", "dte"),))),
        5: (_curve(ONE, "one_shaft"),),
        8: (_curve(BOTH, "both_shafts"),),
        10: tuple(_curve(id_, "both_shafts", params=(("ks2", k),)) for id_, k in zip(FAMILY[1:], KS2[1:])),
    }
    out = [
        Figure(KEY, 2, "Resonance curves, neither shaft",
               "The amplitude A = (x1max - x1min)/2 of the harmonic (main) and 1/2-subharmonic responses against "
               "the frequency ratio omega, with neither shaft: a curve leaning left (softening by tooth separation), "
               "stable parts black and unstable parts red, the 1/2-subharmonic branch rising higher than the main "
               "one where the main orbit is unstable.",
               "Continuation of the period-1 orbit from omega = 0.2 to 2.0 and of the 2T branch from its "
               "period-doubling points (gearsym.analysis.continuation.resonance_curve). A second curve gives the "
               "amplitude of the dynamic transmission error u = x - e (mesh_coordinate=dte).",
               curves[2], curves[2]),
        Figure(KEY, 3, "Bifurcation diagrams, neither shaft",
               "x1 at the instant the stiffness fluctuation's phase is zero against omega, swept (a) up and (b) "
               "down: period doubling to a 1/4 subharmonic and on to chaos where the main and 1/2-subharmonic "
               "orbits are unstable.",
               "gearsym.bifurcation_diagram swept up and down with the state carried, stroboscopic samples at "
               "phase 0, a motion label and lambda1 per point (black up, red down).",
               (_sweep("neither_bifurcation", "neither_shaft", "quick"),),
               (_sweep("neither_bifurcation", "neither_shaft", "full"),)),
        Figure(KEY, 4, "Poincaré map, neither shaft, omega = 1.3",
               "The velocity against the displacement at phase zero at omega = 1.3: a wide, folded chaotic "
               "attractor, with the largest Lyapunov exponent rho = 0.0227.",
               "gearsym.poincare at phase 0 after 1000 periods, with lambda1 from the tangent dynamics of the same "
               "trajectory (saltation included).",
               (_map("neither_map", "neither_shaft", 1.3, "quick"),),
               (_map("neither_map", "neither_shaft", 1.3, "full"),)),
        Figure(KEY, 5, "Resonance curves, one shaft",
               "As Fig. 2 with the driven shaft (ks2 = 0.1, zeta_s2 = 0.1, I_L = 20): smaller amplitudes, the "
               "1/2-subharmonic again above the main resonance, fewer unstable 1/2-subharmonic solutions.",
               "As Fig. 2, on one_shaft.", curves[5], curves[5]),
        Figure(KEY, 6, "Bifurcation diagrams, one shaft",
               "As Fig. 3 with one shaft: again a 1/4 subharmonic and chaos after period doubling.",
               "As Fig. 3, on one_shaft.",
               (_sweep("one_bifurcation", "one_shaft", "quick"),), (_sweep("one_bifurcation", "one_shaft", "full"),)),
        Figure(KEY, 7, "Poincaré map, one shaft, omega = 1.32",
               "The map at omega = 1.32 with one shaft: a chaotic attractor in a narrow range, rho = 0.0504.",
               "As Fig. 4 at omega = 1.32, and a second map at omega = 1.24 inside our own chaotic band.",
               (_map("one_map", "one_shaft", 1.32, "quick"), _map("one_map_1.24", "one_shaft", 1.24, "quick")),
               (_map("one_map", "one_shaft", 1.32, "full"), _map("one_map_1.24", "one_shaft", 1.24, "full"))),
        Figure(KEY, 8, "Resonance curves, both shafts",
               "As Fig. 2 with both shafts (ks1 = ks2 = 0.1, I_D = I_L = 20): amplitudes about 0.59 (main) and "
               "0.49 (1/2 subharmonic) of the neither-shaft ones, a small extra peak at omega = 0.263, and no "
               "unstable part on the 1/2-subharmonic branch.",
               "As Fig. 2, on both_shafts.", curves[8], curves[8]),
        Figure(KEY, 9, "Bifurcation diagrams, both shafts",
               "As Fig. 3 with both shafts: a 1/2 subharmonic where the main orbit is unstable, but no further "
               "period doubling and no chaos.",
               "As Fig. 3, on both_shafts (the settle rule of docs/chaos.md lets the slow shaft modes decay).",
               (_sweep("both_bifurcation", "both_shafts", "quick", step=0.05, settle=1000),),
               (_sweep("both_bifurcation", "both_shafts", "full", step=0.02),)),
        Figure(KEY, 10, "Resonance curves for ks2 = 0.1, 0.25, 0.5, both shafts",
               "Resonance curves with both shafts for driven-shaft stiffness ks2 = 0.1 (solid), 0.25 (dotted) and "
               "0.5 (dash-dotted): the peak falls and the unstable range of the main curve shrinks as ks2 grows; a "
               "1/2 subharmonic in every case.",
               "As Fig. 8 for each ks2 (ks2 = 0.1 is Fig. 8's curve), overlaid; and up-sweeps at ks2 = 0.25 and 0.5 "
               "for the paper's statement that no chaos occurs for 0.1-0.5.",
               curves[10] + tuple(_sweep(id_, "both_shafts", "quick", params=(("ks2", k),), sweep="up", step=0.1)
                                  for id_, k in zip(FAMILY_SWEEPS[1:], KS2[1:])),
               curves[10] + tuple(_sweep(id_, "both_shafts", "full", params=(("ks2", k),), sweep="up", step=0.05)
                                  for id_, k in zip(FAMILY_SWEEPS[1:], KS2[1:])),
               draw="family", uses=(8, 9)),
    ]
    return tuple(out)


def _s(id_, where, claim, value, measure, how, tol=0.02, relative=False) -> Statement:
    return Statement(id_, KEY, where, claim, value, measure, how, tol, relative, getattr(measure, "jobs", ()))


def _ratio_i(results):
    """The tooth ratio from the gear share mu = r1^2 m_e / I1: for equal gears mu = 1/2 and i = 1."""
    if ONE not in results:
        return None
    mu = results[ONE].meta.get("params", {}).get("mu")
    if mu is None:
        return Ours(None, "no mu parameter")
    return Ours(1.0 if abs(mu - 0.5) < 1e-12 else math.nan, f"mu = {mu:g}: equal gears (i cancels from the equations)")


def _statements() -> tuple[Statement, ...]:
    S = []
    for name, printed in (("zeta", "0.1"), ("eta", "7"), ("ka", "0.1"), ("ea", "1"), ("T", "1")):
        S.append(_s(f"A4.1-input-{name}", "§4.1", f"{name} = {printed} (neither shaft)", printed,
                    m.parameter(NEITHER, name), "the model's parameter as run", tol=0))
    S.append(_s("A4.1-input-i", "§4.1", "i = 1", "1", _ratio_i, "equal gears, from the gear share mu", tol=0))
    S.append(_s("A3-steps", "§3", "RK4 with 1024 equal intervals per period", "1024",
                lambda r: Ours(STEPS, "Settings(steps) of every job"), "the engine's steps per forcing period", tol=0))
    S.append(_s("A3-refine", "§3", "the step multiplied by 1/10 at a switching point", "step/10 refinement",
                lambda r: Ours("located crossing", "events='locate': every crossing located and stepped to "
                               "(events='paper' would be the paper's refinement)"),
                "the engine's event handling"))
    S.append(_s("A3-convergence", "§3", "shooting converged when |x(T) - x(0)| < 1e-8", "1e-8",
                lambda r: Ours(__import__("gearsym.analysis.shooting", fromlist=["x"]).ShootingSettings().tol,
                               "ShootingSettings.tol, in the scaled norm |G| <= tol (1 + |y0|)"),
                "the shooting tolerance", tol=0))
    for mid, model_id, fig, main, sub, ratio in (
            ("A4.1", NEITHER, 2, ("1.06", "1.415"), ("1.106", "1.38"), "1.43"),
            ("A4.2", ONE, 5, ("1.113", "1.413"), ("1.261", "1.376"), "1.28")):
        near_main = (float(main[0]), float(main[1]))
        S.append(_s(f"{mid}-main-unstable", f"§{mid[1:]}, Fig. {fig}",
                    f"unstable solutions in the main resonance at omega {main[0]}-{main[1]}", main,
                    m.unstable_interval(model_id, 1, near_main),
                    "the unstable stretch of the main branch, ended by its located bifurcation points"))
        S.append(_s(f"{mid}-main-pd", f"§{mid[1:]}, Fig. {fig}",
                    f"the same range as period-doubling points", main, m.pd_points(model_id, 1),
                    "the first and last located period-doubling points of the main branch"))
        S.append(_s(f"{mid}-sub-unstable", f"§{mid[1:]}, Fig. {fig}",
                    f"unstable solutions of the 1/2 subharmonic at omega {sub[0]}-{sub[1]}", sub,
                    m.unstable_interval(model_id, 2, (float(sub[0]), float(sub[1]))),
                    "the unstable stretch of the 2T branch nearest the paper's"))
        S.append(_s(f"{mid}-ratio", f"§{mid[1:]}, Fig. {fig}",
                    f"1/2-subharmonic maximum about {ratio} times the main one", ratio,
                    m.peak_ratio((model_id, 2, W), (model_id, 1, W)),
                    "largest 2T amplitude / largest main amplitude", tol=0.05, relative=True))
    S.append(_s("A4.1-ratio-dte", "§4.1, Fig. 2", "1/2-subharmonic maximum about 1.43 times the main one "
                "(amplitude of u = x - e, mesh_coordinate=dte)", "1.43",
                m.peak_ratio((NEITHER_DTE, 2, W), (NEITHER_DTE, 1, W)),
                "as above, on the dynamic transmission error", tol=0.05, relative=True))
    S.append(_s("A4.1-map-label", "§4.1, Fig. 4", "the motion at omega = 1.3 is chaotic", "chaotic",
                m.map_label("neither_map"), "the label of the map's trajectory (period test and lambda1)"))
    S.append(_s("A4.1-rho", "§4.1, Fig. 4", "rho = 0.0227 at omega = 1.3", "0.0227", m.exponent("neither_map"),
                "lambda1 per unit time along the map (the paper gives no unit)", tol=0.25, relative=True))
    S.append(_s("A4.1-quarter", "§4.1, Fig. 3", "a 1/4 subharmonic appears in the bifurcation diagram", "present",
                _present("neither_bifurcation", "period-4"), "any point labelled period-4"))
    S.append(_s("A4.1-chaos", "§4.1, Fig. 3", "chaos after the period doubling", "present",
                m.chaos("neither_bifurcation"), "any point labelled chaotic"))
    for name, printed, job in (("T", "1", ONE), ("ks2", "0.1", ONE), ("zeta_s2", "0.1", ONE), ("I_L", "20", ONE),
                               ("ks1", "0.1", BOTH), ("zeta_s1", "0.1", BOTH), ("I_D", "20", BOTH)):
        sec = "4.2" if job == ONE else "4.3"
        S.append(_s(f"A{sec}-input-{name}", f"§{sec}", f"{name} = {printed}", printed, m.parameter(job, name),
                    "the model's parameter as run", tol=0))
    S.append(_s("A4.2-quarter", "§4.2, Fig. 6", "a 1/4 subharmonic appears with one shaft", "present",
                _present("one_bifurcation", "period-4"), "any point labelled period-4"))
    S.append(_s("A4.2-chaos", "§4.2, Fig. 6", "chaos after the period doubling with one shaft", "present",
                m.chaos("one_bifurcation"), "any point labelled chaotic"))
    S.append(_s("A4.2-map-label", "§4.2, Fig. 7", "the motion at omega = 1.32 is chaotic", "chaotic",
                m.map_label("one_map"), "the label of the map's trajectory"))
    S.append(_s("A4.2-rho", "§4.2, Fig. 7", "rho = 0.0504 at omega = 1.32", "0.0504", m.exponent("one_map"),
                "lambda1 per unit time along the map", tol=0.25, relative=True))
    S.append(_s("A4.2-smaller", "§4.2, Fig. 5", "amplitudes generally smaller than with neither shaft",
                "smaller", _smaller((ONE, 1, W), (NEITHER, 1, W)), "largest main amplitude, one vs neither shaft"))
    S.append(_s("A4.3-ratio", "§4.3, Fig. 8", "1/2-subharmonic maximum about 1.191 times the main one", "1.191",
                m.peak_ratio((BOTH, 2, W), (BOTH, 1, W)), "largest 2T / largest main amplitude",
                tol=0.05, relative=True))
    S.append(_s("A4.3-main-vs-neither", "§4.3, Fig. 8", "main maximum about 0.593 times the neither-shaft one",
                "0.593", m.peak_ratio((BOTH, 1, W), (NEITHER, 1, W)), "largest main amplitude, both / neither",
                tol=0.05, relative=True))
    S.append(_s("A4.3-sub-vs-neither", "§4.3, Fig. 8", "1/2-subharmonic maximum about 0.492 times the "
                "neither-shaft one", "0.492", m.peak_ratio((BOTH, 2, W), (NEITHER, 2, W)),
                "largest 2T amplitude, both / neither", tol=0.05, relative=True))
    S.append(_s("A4.3-small-peak", "§4.3, Fig. 8", "a small peak at omega = 0.263 (both shafts)", "0.263",
                m.local_peak(BOTH, 1, 0.263, (0.2, 0.45)), "the local maximum of the main branch nearest 0.263"))
    S.append(_s("A4.3-small-peak-ks2-0.5", "§4.3, Figs. 8 and 10 (our check)", "the same small peak, looked for "
                "with unequal shafts (ks2 = 0.5 of Fig. 10; not a claim of the paper)", "0.263",
                m.local_peak(FAMILY[2], 1, 0.263, (0.2, 0.45)),
                "the local maximum of the ks2 = 0.5 main branch nearest 0.263"))
    S.append(_s("A4.3-main-unstable", "§4.3, Fig. 8", "unstable solutions in the main resonance at omega "
                "1.161-1.407", ("1.161", "1.407"), m.unstable_interval(BOTH, 1, (1.161, 1.407)),
                "the unstable stretch of the main branch"))
    S.append(_s("A4.3-main-pd", "§4.3, Fig. 8", "the same range as period-doubling points", ("1.161", "1.407"),
                m.pd_points(BOTH, 1), "first and last located period-doubling points of the main branch"))
    S.append(_s("A4.3-sub-stable", "§4.3, Fig. 8", "no unstable solution on the 1/2-subharmonic curve", "absent",
                m.unstable_absent(BOTH, 2), "unstable stretches of the 2T branch"))
    S.append(_s("A4.3-no-chaos", "§4.3, Fig. 9", "no further period doubling and no chaos with both shafts",
                "absent", m.chaos("both_bifurcation"), "any point labelled chaotic (both sweeps)"))
    S.append(_s("A4.3-ks2-peak", "§4.3, Fig. 10", "the maximum amplitude falls as ks2 grows (0.1, 0.25, 0.5)",
                "decreasing", m.trend(_peaks(FAMILY, 1)), "largest main amplitude at each ks2"))
    S.append(_s("A4.3-ks2-unstable", "§4.3, Fig. 10", "the unstable range of the main curve shrinks as ks2 grows",
                "decreasing", m.trend(_widths(FAMILY), what="unstable width"),
                "total width of the main branch's unstable stretches above omega = 0.7 at each ks2"))
    S.append(_s("A4.3-ks2-sub", "§4.3, Fig. 10", "a 1/2 subharmonic for every ks2 in {0.1, 0.25, 0.5}", "present",
                _all_subharmonic(FAMILY), "a traced 2T branch at each ks2"))
    S.append(_s("A4.3-ks2-chaos", "§4.3, §5", "no chaos with both shafts for shaft stiffness 0.1-0.5", "absent",
                _no_chaos_all(FAMILY_SWEEPS), "any chaotic point in the sweeps at ks2 = 0.1, 0.25, 0.5"))
    return tuple(S)


def _present(job, label):
    @m.needs(job)
    def f(results):
        where = [p.value for p in results[job].points if p.label == label]
        return Ours("present" if where else "absent",
                    f"{len(where)} points, {min(where):.4g}–{max(where):.4g}" if where else f"no {label} point")
    return f


def _smaller(a, b):
    @m.needs(a[0], b[0])
    def f(results):
        pa, pb = m.peak(*a)(results), m.peak(*b)(results)
        if pa is None or pb is None:
            return Ours(None, "a branch is missing")
        return Ours("smaller" if pa[0] < pb[0] else "not smaller", f"{pa[0]:.4g} against {pb[0]:.4g}")
    return f


def _peaks(jobs, multiple):
    def values(results):
        if any(j not in results for j in jobs):
            return None
        return [None if (p := m.peak(j, multiple, W)(results)) is None else p[0] for j in jobs]
    return values


def _widths(jobs):
    def values(results):
        if any(j not in results for j in jobs):
            return None
        out = []
        for j in jobs:
            spans = [s for br in results[j].of(1) for s in m.unstable_runs(br) if s[1] > 0.7]
            out.append(sum(b - a for a, b in spans))
        return out
    return values


def _all_subharmonic(jobs):
    @m.needs(*jobs)
    def f(results):
        counts = [len(results[j].of(2)) for j in jobs]
        return Ours("present" if all(counts) else "absent", "2T branches: " + ", ".join(map(str, counts)))
    return f


def _no_chaos_all(jobs):
    @m.needs(*jobs)
    def f(results):
        notes = [m.chaos(j)(results) for j in jobs]
        value = "absent" if all(n.value == "absent" for n in notes) else "present"
        return Ours(value, "; ".join(f"ks2 = {k:g}: {n.note}" for k, n in zip(KS2, notes)))
    return f


def _short(job_id: str) -> str:
    return job_id.split("_")[0]


def _findings() -> tuple[Finding, ...]:
    def sub_all(results):
        if any(j not in results for j in (NEITHER, ONE, BOTH)):
            return None
        counts = {j: len(results[j].of(2)) for j in (NEITHER, ONE, BOTH)}
        ok = all(counts.values())
        return ("match" if ok else "no match",
                "a 2T branch from period-doubling points of the main branch in each model "
                f"({', '.join(f'{_short(j)}: {n}' for j, n in counts.items())} branches)")

    def chaos_pattern(results):
        jobs = ("neither_bifurcation", "one_bifurcation", "both_bifurcation")
        if any(j not in results for j in jobs):
            return None
        notes = [m.chaos(j)(results) for j in jobs]
        want = ["present", "present", "absent"]
        ok = [n.value == w for n, w in zip(notes, want)]
        verdict = "match" if all(ok) else "close" if ok[0] and ok[2] else "no match"
        return verdict, "; ".join(f"{name}: {n.note}" for name, n in zip(("neither", "one", "both"), notes)) + (
            ". The paper's one-shaft chaos at omega = 1.32 is not where ours is (see A4.2-map-label)")

    def smaller(results):
        if any(j not in results for j in (NEITHER, ONE, BOTH)):
            return None
        p = {j: (m.peak(j, 1, W)(results), m.peak(j, 2, W)(results)) for j in (NEITHER, ONE, BOTH)}
        ok = all(p[j][k][0] < p[NEITHER][k][0] for j in (ONE, BOTH) for k in (0, 1))
        text = ", ".join(f"{_short(j)}: main {p[j][0][0]:.3g}, 1/2 {p[j][1][0]:.3g}" for j in p)
        return ("match" if ok else "no match", "largest amplitudes: " + text)

    def quarter(results):
        jobs = ("neither_bifurcation", "one_bifurcation")
        if any(j not in results for j in jobs):
            return None
        found = [_present(j, "period-4")(results) for j in jobs]
        ok = all(f.value == "present" for f in found)
        return ("match" if ok else "no match", "; ".join(f"{_short(j)}: {f.note}" for j, f in zip(jobs, found)))

    return (
        Finding("A-sub-all", KEY, "All three models yield a 1/2 subharmonic resonance.", (2, 5, 8), sub_all,
                (NEITHER, ONE, BOTH)),
        Finding("A-quarter", KEY, "A 1/4 subharmonic appears in the bifurcation diagrams with neither or one shaft.",
                (3, 6), quarter, ("neither_bifurcation", "one_bifurcation")),
        Finding("A-chaos", KEY, "Chaos occurs with neither shaft and with one shaft, not with both.", (3, 6, 9),
                chaos_pattern, ("neither_bifurcation", "one_bifurcation", "both_bifurcation")),
        Finding("A-smaller", KEY, "The shafts make the amplitudes smaller (main and 1/2 subharmonic).", (2, 5, 8),
                smaller, (NEITHER, ONE, BOTH)),
    )


NOTES = """**Where the numbers do not reproduce, and our best explanation.**

* **The lower period-doubling point (1.06, 1.113, 1.161).** On this reading the main orbit loses stability by
  period doubling near omega = 0.82 (neither shaft), 0.88 (one) and 0.94 (both), well below the paper's values,
  while the upper ends (1.4006, 1.41, 1.418) sit on the paper's 1.415, 1.413, 1.407. The upper end is the
  principal parametric resonance near sqrt(2), which the `time_scale = paper` reading places correctly; the
  lower end is set by how strongly the error excitation drives the 2T motion through the backlash, which
  depends on the lost details of the equations (the error's phase and where it enters). The convention study
  below shows whether any nearby reading moves it.
* **One-shaft chaos at omega = 1.32 (rho = 0.0504).** Our one-shaft model is chaotic in a narrower band below
  (about 1.23-1.26, Fig. 7's second map) and has a period-4 orbit at 1.32; the attractor is narrow as the paper
  says, but it sits at a lower frequency, like the whole period-doubling cascade.
* **The both-shaft peak at omega = 0.263.** With equal shafts (ks1 = ks2, I_D = I_L) the antisymmetric shaft
  mode does not couple to the mesh and cannot be excited (models.md section 4), so no peak appears there.
  With unequal shafts it does appear: the row A4.3-small-peak-ks2-0.5 finds it on the ks2 = 0.5 curve of
  Fig. 10. The paper's Fig. 8 may have been computed with unequal shaft data, or with another reading.
* **Amplitude ratios.** The ratios depend on what the amplitude measures (x or the dynamic transmission
  error u = x - e, both given) and on which peak is "the main resonance": ours is the largest amplitude of
  the traced main branch over 0.2 <= omega <= 2, the left-leaning primary resonance that folds near 0.43.
* **rho.** The paper gives no unit; ours is per unit of the dimensionless time (per forcing period it is
  about 2 pi / omega times larger)."""

PAPER = Paper(
    key=KEY,
    citation="T. Aihara, K. Sakamoto, \"Theoretical analysis of nonlinear vibration characteristics of gear pair "
             "with shafts\" (2022)",
    summary="A helical gear pair with a sine-wave mesh stiffness, a tooth-profile error and backlash, with "
            "neither, one or both shafts; resonance curves by shooting with stability, bifurcation diagrams, "
            "Poincaré maps and Lyapunov exponents.",
    figures=_figures(),
    statements=_statements(),
    findings=_findings(),
    conventions="The built-in models' defaults (models.md section 4): time_scale=paper (c1 = 1/2), "
                "mesh_damping=always, phi_e = pi/2, backlash_origin=contact with eta the half-backlash, "
                "backlash_eta=half, mesh_coordinate=relative, shaft_damping=physical, mu = 1/2 (equal gears).",
    notes=NOTES,
)
