"""Convention studies: score readings of a paper's equations against its stated numbers.

Each combination of convention options (and parameter readings) is run as
ordinary jobs (cached under ``<out>/study``, in parallel on the executor) and
scored with the paper's own statements and measures.

**Scoring rule.** For each scored statement the error is: for a number
``|ours - paper| / |paper|``; for an interval the larger of its two ends'
errors; for a label 0 (match), 0.5 (close) or 1; 1 when ours is missing. Each
error is capped at 1, and the score of a combination is the mean error over its
statements (0 is a perfect reproduction, 1 reproduces nothing). The best
combination per model is the lowest score.

The Aihara study searches around the default reading: each option changed one
at a time (``mesh_damping``, ``backlash_origin``, ``backlash_eta``,
``time_scale``, ``mesh_coordinate``, ``shaft_damping``) and the error phase
``phi_e`` in quarter turns. The Huang study is the full product of
``frequency_definition`` (mesh, paper), the damping reading (``xi = 2 zeta``,
the default, or ``xi = zeta``, i.e. the model's ``zeta`` halved) and the
contact ratio (1.736 geometric, 1.9), scored on the zeta = 0.06 and 0.12
paragraphs with coarse up-sweeps (step 0.04, 200 periods of transient, no
settling), so windows narrower than the step are missed by every reading: the
scores rank the readings, they are not the verdicts of the statement table.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from gearsym.reproduce.framework import Job, Paper, _is_number
from gearsym.reproduce.runner import is_done, load, run_job


def error_of(value, ours) -> float:
    """The capped error of one statement (see the module's scoring rule).

    Examples
    --------
    >>> from gearsym.reproduce.framework import Ours
    >>> [round(e, 6) for e in (error_of("1.06", Ours(0.818)), error_of(("1.0", "2.0"), Ours((1.1, 2.0))))]
    [0.228302, 0.1]
    >>> error_of("chaotic", None)
    1.0
    """
    from gearsym.reproduce.framework import labels_agree

    if ours is None or ours.value is None:
        return 1.0
    if isinstance(value, tuple):
        if not isinstance(ours.value, tuple):
            return 1.0
        return max(error_of(v, type(ours)(o)) for v, o in zip(value, ours.value))
    if _is_number(value):
        try:
            got = float(ours.value)
        except (TypeError, ValueError):
            return 1.0
        if not math.isfinite(got):
            return 1.0
        paper = float(value)
        return min(1.0, abs(got - paper) / abs(paper)) if paper else min(1.0, abs(got))
    return (0.0, 0.5, 1.0)[labels_agree(str(value), str(ours.value))]


# --- combinations ----------------------------------------------------------------------------------

AIHARA_MODELS = {
    "neither_shaft": (("neither_resonance", "resonance"), ("neither_map", "poincare")),
    "one_shaft": (("one_resonance", "resonance"), ("one_map", "poincare")),
    "both_shafts": (("both_resonance", "resonance"),),
}
AIHARA_SCORED = {
    "neither_shaft": ("A4.1-main-unstable", "A4.1-main-pd", "A4.1-sub-unstable", "A4.1-ratio", "A4.1-map-label",
                      "A4.1-rho"),
    "one_shaft": ("A4.2-main-unstable", "A4.2-main-pd", "A4.2-sub-unstable", "A4.2-ratio", "A4.2-map-label",
                  "A4.2-rho"),
    "both_shafts": ("A4.3-ratio", "A4.3-small-peak", "A4.3-main-unstable", "A4.3-main-pd", "A4.3-sub-stable"),
}
AIHARA_OPTIONS = (("mesh_damping", "contact"), ("backlash_origin", "center"), ("backlash_eta", "total"),
                  ("time_scale", "mesh"), ("time_scale", "gear"), ("mesh_coordinate", "dte"),
                  ("shaft_damping", "fraction"))
HUANG_DEFAULT = "frequency_definition=mesh, xi=2zeta, eps=1.736"
PHASES = (("0", 0.0), ("pi", math.pi), ("3pi/2", 1.5 * math.pi))


def aihara_combinations() -> list[tuple[str, str, tuple, tuple]]:
    """``(model, label, options, params)`` of every combination."""
    out = []
    for model in AIHARA_MODELS:
        out.append((model, "defaults", (), ()))
        for key, value in AIHARA_OPTIONS:
            if key == "shaft_damping" and model == "neither_shaft":
                continue
            out.append((model, f"{key}={value}", ((key, value),), ()))
        for name, phase in PHASES:
            out.append((model, f"phi_e={name}", (), (("phi_e", phase),)))
    return out


def _aihara_jobs(paper: Paper, model: str, label: str, options: tuple, params: tuple) -> dict[str, Job]:
    base = paper.jobs("quick")
    jobs = {}
    for job_id, kind in AIHARA_MODELS[model]:
        job = base[job_id]
        settings = job.settings
        if kind == "poincare":
            settings = (("points", 300), ("transient", 500))
        jobs[job_id] = replace(job, id=f"{job_id}__{_slug(label)}", options=tuple(job.options) + options,
                               params=tuple(job.params) + params, settings=settings)
    return jobs


def huang_combinations() -> list[tuple[str, str, tuple, float, float]]:
    """``(model, label, options, zeta factor, eps)``."""
    out = []
    for fd in ("mesh", "paper"):
        for xi, factor in (("xi=2zeta", 1.0), ("xi=zeta", 0.5)):
            for eps in (1.735848758, 1.9):
                opts = () if fd == "mesh" else (("frequency_definition", "paper"),)
                out.append(("micro_segment", f"frequency_definition={fd}, {xi}, eps={eps:.4g}", opts, factor, eps))
    return out


def _huang_jobs(label: str, options: tuple, factor: float, eps: float) -> dict[str, Job]:
    from gearsym.reproduce.huang2016 import MODEL, sweep_id

    jobs = {}
    for z in (0.06, 0.12):
        jobs[sweep_id(z)] = Job(f"{sweep_id(z)}__{_slug(label)}", "bifurcation", MODEL, options=options,
                                params=(("zeta", z * factor), ("eps", eps)),
                                settings=(("param", "omega"), ("start", 0.2), ("stop", 2.0), ("step", 0.04),
                                          ("sweep", "up"), ("transient", 200), ("record", 32),
                                          ("lyapunov_periods", 200), ("settle", 0)))
    return jobs


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() or c in "=." else "_" for c in label)


def plan(paper: Paper) -> list[tuple[str, str, dict[str, Job], tuple[str, ...]]]:
    """``(model, label, jobs by the paper's ids, scored statement ids)`` of every combination."""
    if paper.key == "aihara2022":
        return [(model, label, _aihara_jobs(paper, model, label, opts, params), AIHARA_SCORED[model])
                for model, label, opts, params in aihara_combinations()]
    scored = tuple(s.id for s in paper.statements if s.id.startswith(("H3.1-z0.06-", "H3.1-z0.12-")))
    return [(model, label, _huang_jobs(label, opts, factor, eps), scored)
            for model, label, opts, factor, eps in huang_combinations()]


def run_study(paper: Paper, out: Path, *, workers: int = 1, progress=print) -> Path:
    """Run (or reuse) every combination, score it, write ``<out>/study/<paper>-study.md`` and its table."""
    from gearsym.engine.executor import Executor
    from gearsym.io.atomic import write_text
    from gearsym.io.tables import write_table
    from gearsym.reproduce.framework import judge

    root = Path(out) / "study"
    combos = plan(paper)
    todo = [j for _, _, jobs, _ in combos for j in jobs.values() if not is_done(root, j)]
    progress(f"{paper.key} study: {len(combos)} combinations, {len(todo)} jobs to compute on {workers} worker(s)")
    for k, job_id in enumerate(Executor(workers=workers).map(run_job, [(j, str(root)) for j in todo]), start=1):
        progress(f"  study: done {job_id} ({k}/{len(todo)})")
    by_id = {s.id: s for s in paper.statements}
    rows, scored = [], []
    for model, label, jobs, ids in combos:
        results = {pid: load(root, job) for pid, job in jobs.items()}
        errors = []
        for sid in ids:
            st = by_id[sid]
            ours = st.measure(results)
            errors.append((sid, error_of(st.value, ours), judge(st.value, ours, tol=st.tol, relative=st.relative)))
        score = sum(e for _, e, _ in errors) / len(errors)
        scored.append((model, label, score, errors))
        rows.append([model, label, score, *[e for _, e, _ in errors], *([math.nan] * 0)])
    table = root / f"{paper.key}-scores.csv"
    width = max(len(e) for *_, e in scored)
    write_table(table, ["model", "combination", "score", *[f"error{k + 1}" for k in range(width)]],
                [r + [math.nan] * (3 + width - len(r)) for r in rows],
                {"paper": paper.key, "scoring": "mean of capped errors (gearsym/reproduce/study.py)", "complete": True,
                 "statements": {m: list(ids) for m, _, _, ids in [(c[0], c[1], c[2], c[3]) for c in combos]}})
    text = _markdown(paper, scored)
    path = root / f"{paper.key}-study.md"
    write_text(path, text)
    return path


def _markdown(paper: Paper, scored) -> str:
    lines = [f"### Convention study ({paper.key})", "",
             "Made by `gearsym reproduce " + paper.key + " --study`. " + (__doc__.split("**Scoring rule.**")[1]
                                                                         .split("\n\n")[0].replace("\n", " ").strip()),
             "", (__doc__.split("\n\n")[3]).replace("\n", " "), ""]
    models = list(dict.fromkeys(m for m, *_ in scored))
    for model in models:
        mine = sorted((s for s in scored if s[0] == model), key=lambda s: s[2])
        ids = [sid for sid, _, _ in mine[0][3]]
        default = next((s[2] for s in mine if s[1] == "defaults" or s[1].startswith(HUANG_DEFAULT)), math.nan)
        scored_on = ", ".join(ids) if len(ids) <= 8 else f"the {len(ids)} statements below"
        lines += [f"**{model}** (scored on {scored_on}). Best: `{mine[0][1]}`, score {mine[0][2]:.3f}; "
                  f"the defaults score {default:.3f}.", "",
                  ]
        if len(ids) <= 8:   # one row per combination
            lines += ["| combination | score | " + " | ".join(ids) + " |",
                      "| --- | --- | " + " | ".join("---" for _ in ids) + " |"]
            for _, label, score, errors in mine:
                lines.append(f"| {label} | {score:.3f} | "
                             + " | ".join(f"{e:.2f} ({v.label})" for _, e, v in errors) + " |")
        else:               # many statements: one row per statement, one column per combination
            lines += [", ".join(f"C{k + 1} = `{c[1]}`" for k, c in enumerate(mine)) + ".", "",
                      "| statement | " + " | ".join(f"C{k + 1}" for k in range(len(mine))) + " |",
                      "| --- | " + " | ".join("---" for _ in mine) + " |",
                      "| **score** | " + " | ".join(f"**{c[2]:.3f}**" for c in mine) + " |"]
            for k, sid in enumerate(ids):
                lines.append(f"| {sid} | " + " | ".join(f"{c[3][k][1]:.2f}" + ("" if c[3][k][2].label == "no match"
                                                                              else f" ({c[3][k][2].label})")
                                                       for c in mine) + " |")
        never = [sid for k, sid in enumerate(ids) if all(s[3][k][2].label not in ("match", "close") for s in mine)]
        if never:
            lines += ["", f"No combination matches or comes close on: {', '.join(never)}."]
        lines.append("")
    return "\n".join(lines)
