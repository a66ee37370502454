"""The reproduction report (Markdown): per paper its figures, the statement table, the findings and the study."""

from __future__ import annotations

import json
import os
from collections import Counter
from pathlib import Path

from gearsym.reproduce.framework import NOT_COMPUTED, VERDICTS, Paper, judge, shown
from gearsym.reproduce.run import figure_files, results_of

MARK = {"match": "match", "close": "close", "no match": "**no match**", "not computed": "not computed"}


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def command(paper: Paper, grid: str, figure: int | None = None) -> str:
    parts = ["gearsym reproduce", paper.key]
    if figure is not None:
        parts.append(f"--figure {figure}")
    if grid == "quick":
        parts.append("--quick")
    return " ".join(parts)


def statement_rows(paper: Paper, results: dict) -> list[tuple]:
    """``(statement, ours, verdict)`` for every statement."""
    rows = []
    for st in paper.statements:
        ours = st.measure(results)
        rows.append((st, ours, judge(st.value, ours, tol=st.tol, relative=st.relative)))
    return rows


def _options(paper: Paper, st, results: dict) -> str:
    opts = []
    for j in st.jobs:
        if j in results:
            opts += [f"{k}={v}" for k, v in results[j].job.options]
    return ", ".join(dict.fromkeys(opts)) or "defaults"


def paper_section(paper: Paper, out: Path, *, figures_dir: Path, link_base: Path) -> list[str]:
    """The Markdown lines of one paper's section (empty if it never ran into ``out``)."""
    record = _read(out / f"{paper.key}-run.json")
    if not record:
        return []
    grid = record["grid"]
    results = results_of(paper, out, grid)
    lines = [f"## {paper.citation}", "", paper.summary, "",
             f"**Grid:** `{grid}`. **Measured time:** {record['seconds'] / 60:.1f} minutes of computation on "
             f"{_workers(record)} worker(s), summed over the runs of this grid that computed its jobs, since the last run "
             f"that found none of them cached (a job shared with the other grid and already cached there is not "
             f"counted again). "
             f"{'All jobs complete.' if record['complete'] else '**Not all jobs ran**: rows that need them say ' + chr(34) + 'not computed' + chr(34) + '.'}",
             "", f"**Convention options:** {paper.conventions}", "",
             f"Regenerate everything below with `{command(paper, grid)}` (add `--out DIR`; `--doc` writes this page).",
             ""]
    lines += ["### Figures", ""]
    for fig in paper.figures:
        lines += [f"#### Fig. {fig.number}: {fig.title}", "",
                  f"**The paper's figure:** {fig.shows}", "", f"**Ours:** {fig.computes}", "",
                  f"```sh\n{command(paper, grid, fig.number)}\n```", ""]
        files = figure_files(paper, fig, out, grid, results, figures_dir)
        for path in files:
            rel = os.path.relpath(path, link_base)
            lines += [f"![Fig. {fig.number}: {path.stem}]({rel})", ""]
        if not files:
            lines += ["*Not computed in this run.*", ""]
    from gearsym.reproduce.runner import error_path

    failed = [(job.id, error_path(out, job).read_text(encoding="utf-8").strip())
              for job in paper.jobs(grid).values() if error_path(out, job).is_file()]
    if failed:
        lines += ["**Jobs that failed** (their rows say \"not computed\"):", ""]
        lines += [f"* `{j}`: {_cell(why)}" for j, why in failed] + [""]
    rows = statement_rows(paper, results)
    counts = Counter(v.label for _, _, v in rows)
    lines += ["### Every stated number", "",
              "Each row is one number in the paper's text. *Ours* is computed from the tables above, never typed "
              "in. **match**: within the paper's own rounding (half a unit of its last printed digit); **close**: "
              "within the tolerance in the row; **no match** otherwise (or not found in our results). Labels: the "
              "paper's NHS-periodic and simple harmonic are our `period-1`, nT is `period-n`, \"unstable\" is any "
              "label without a period (`chaotic`, `quasi-periodic`, `unresolved`); `chaotic` against another label "
              "without a period is close.", "",
              "Verdicts: " + ", ".join(f"{counts.get(v, 0)} {v}" for v in VERDICTS) + f" (of {len(rows)}).", "",
              "| id | where | the paper says | paper | ours | verdict | tolerance | how ours is computed; note | options |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for st, ours, verdict in rows:
        tol = "—" if isinstance(st.value, str) and not _numeric(st.value) else (
            f"{st.tol:.0%}" if st.relative else f"±{st.tol:g}")
        note = st.how + ("; " + ours.note if ours is not None and ours.note else "")
        if verdict.reason and verdict.label != NOT_COMPUTED:
            note += f" ({verdict.reason})"
        lines.append("| " + " | ".join(_cell(c) for c in (
            st.id, st.where, st.claim, shown(st.value), "—" if ours is None else shown(ours.value),
            MARK[verdict.label], tol, note, _options(paper, st, results))) + " |")
    lines += ["", "### The paper's findings", "", "| finding | figures | verdict | what our results show |",
              "| --- | --- | --- | --- |"]
    for f in paper.findings:
        got = f.judge(results)
        verdict, text = got if got is not None else (NOT_COMPUTED, "the results it needs were not computed")
        lines.append("| " + " | ".join(_cell(c) for c in (
            f.claim, ", ".join(f"Fig. {n}" for n in f.figures), MARK.get(verdict, verdict), text)) + " |")
    lines += ["", paper.notes, ""] if getattr(paper, "notes", "") else [""]
    study = out / "study" / f"{paper.key}-study.md"
    if study.is_file():
        lines += [study.read_text(encoding="utf-8"), ""]
    return lines


def _workers(record: dict) -> str:
    """The worker counts of the runs whose time is summed: ``2``, or ``1 and 2`` if they differed."""
    runs = record.get("workers_runs") or [record["workers"]]
    return " and ".join(str(n) for n in runs) if len(runs) > 1 else str(runs[0])


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _read(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


HEADER = """# Reproducing the seed papers

This page is generated by `gearsym reproduce PAPER --doc` (see [cli.md](cli.md), `gearsym reproduce`); do not edit it by
hand. It sets every figure of the two seed papers beside gearsym's own, and every number that their text
states beside the number gearsym computes, with a verdict. The figures are gearsym's output; each caption says,
in our words, what the paper's figure shows. The paper's equations for Aihara & Sakamoto are lost, so the
models are readings of them (convention options, [models.md](models.md#why-the-built-in-defaults-are-what-they-are));
no parameter is tuned per figure unless the figure's text says so.
"""


def header_for(path: Path) -> str:
    """:data:`HEADER` with its links to the other docs pages kept only where they resolve.

    A report outside ``docs/`` (``--out DIR/reproduction.md``) names the pages as ``docs/...`` text
    instead of links that would be broken next to it.
    """
    import re

    def fix(m):
        target = Path(path).parent / m.group(2)
        return m.group(0) if target.is_file() else f"`docs/{m.group(2)}`"

    return re.sub(r"\[([^\]]+)\]\(([^)#]+)(#[^)]*)?\)", fix, HEADER)


def write_report(papers, out: Path, path: Path, *, figures_dir: Path, header_note: str = "") -> Path:
    """Write the report of every paper that ran into ``out`` to ``path``; figures go to ``figures_dir``."""
    from gearsym.io.atomic import write_text

    lines = [header_for(path)]
    if header_note:
        lines += [header_note, ""]
    for paper in papers:
        lines += paper_section(paper, out, figures_dir=figures_dir, link_base=path.parent)
    text = "\n".join(lines).rstrip() + "\n"
    return write_text(path, text)
