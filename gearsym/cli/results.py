"""Saving a command's results, complete or interrupted, without being interrupted again."""

from __future__ import annotations

import signal
import threading
from collections.abc import Sequence
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any


class DeferredSignals:
    """Within the block, Ctrl-C and SIGTERM are noted instead of raised; ``received`` says if one came.

    Used while results are written, so a second Ctrl-C cannot cut a save
    short (the writes are atomic in any case).
    """

    SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM") if hasattr(signal, name))

    def __init__(self) -> None:
        self.received = False
        self._previous: dict = {}

    def _note(self, signum, frame) -> None:
        self.received = True

    def __enter__(self) -> "DeferredSignals":
        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._note) for sig in self.SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def settings_dict(value: Any) -> dict[str, Any]:
    """A settings value as a plain dict (its ``as_dict`` or its dataclass fields)."""
    if hasattr(value, "as_dict"):
        return dict(value.as_dict())
    if is_dataclass(value):
        return {f.name: getattr(value, f.name) for f in fields(value)}
    return dict(vars(value))


def model_meta(model, argv: Sequence[str], options: dict | None) -> dict[str, Any]:
    """What every table's sidecar says about the model and the command that made it."""
    train_options = getattr(getattr(model, "train", None), "options", None)
    return {
        "model": model.name,
        "title": model.title,
        "hash": model.model_hash,
        "options": train_options.as_dict() if hasattr(train_options, "as_dict") else (options or {}),
        "command": list(argv),
    }


def save_curve(branches, *, out: Path | None, plot: Path | None, state_names: Sequence[str], param: str,
               title: str, meta: dict[str, Any], scales: dict[str, float] | None = None,
               size: tuple[float, float] | None = None, style: str = "paper", system=None) -> list[Path]:
    """Write the branch table (with its sidecar, or as ``X.mat``) and the figure, those asked for; return the paths
    written. With ``scales`` (``--units physical``) the table and the figure are in physical units
    (:func:`in_units`; ``system`` gives the fixed frequency of a curve in another parameter). ``title``, ``size``,
    ``style``: the figure's options (:func:`gearsym.cli.options.figure`)."""
    from gearsym.io.atomic import write_each
    from gearsym.io.export import write_result
    from gearsym.io.tables import MESH_COLUMNS, branch_columns, branch_ends, branch_meshes, branch_rows

    def figure() -> list[Path]:
        from gearsym.plot.resonance import plot_resonance

        shown, xlabel = figure_axis(branches, param, scales)
        return [plot_resonance(shown, plot, param=param, title=title, xlabel=xlabel, size=size, style=style)]

    def table() -> tuple[Path, ...]:
        meshes = branch_meshes(branches)
        columns, rows, extra = in_units(branch_columns(param, state_names, meshes), branch_rows(branches), scales,
                                        params={param: param}, forces=[f"{MESH_COLUMNS[0]}_{m}" for m in meshes],
                                        system=system)
        return write_result(out, columns, rows, meta | extra | {"param": param, "branches": branch_ends(branches)})

    writers = []
    if out is not None:
        writers.append(table)
    if plot is not None:
        writers.append(figure)
    return write_each(writers)


def in_units(columns: list[str], rows, scales: dict[str, float] | None, *, params: dict[str, str], forces=(),
             rates=(), system=None):
    """A table's ``(columns, rows, meta)`` as ``--units`` asks: unchanged with ``scales`` ``None``; else
    :func:`~gearsym.analysis.gear_quantities.table_in_units` (the columns that ``params`` maps to the frequency
    parameter get Hz and rpm columns, ``forces`` in N, ``rates`` in 1/s), and the sidecar's ``units``,
    ``column_units`` and ``physical``.

    ``physical`` holds the ``scales`` and, as ``periodic --json`` gives them, the frequency in Hz and rpm where it
    is no column: when the table varies no frequency, the run's fixed ``omega`` of ``system`` (``omega``,
    ``omega_hz``, and ``omega_rpm`` with ``rpm_of``); ``rpm_missing`` says why a model has no rpm."""
    from gearsym.analysis.gear_quantities import FREQUENCY, RPM_MISSING, physical_frequency, table_in_units

    if scales is None:
        return columns, rows, {}
    frequencies = [c for c, name in params.items() if name == FREQUENCY]
    columns, rows, units = table_in_units(columns, rows, scales, frequencies=frequencies, forces=forces,
                                          rates=rates)
    physical = {"scales": dict(scales)}
    if not frequencies and system is not None and FREQUENCY in system.params:
        physical |= {FREQUENCY: float(system.params[FREQUENCY])} | physical_frequency(system, scales)
    elif "rpm" not in scales:
        physical["rpm_missing"] = RPM_MISSING
    return columns, rows, {"units": "physical", "column_units": units, "physical": physical}


def figure_axis(branches, param: str, scales: dict[str, float] | None):
    """The branches a resonance figure draws and its horizontal axis label: the model's (``None``: the plot's
    default), or with ``scales`` and the frequency swept, the same branches with their values in Hz."""
    from dataclasses import replace

    from gearsym.analysis.gear_quantities import FREQUENCY, frequency_hz
    from gearsym.plot.style import axis_label

    if scales is None or param != FREQUENCY:
        return branches, None
    return ([replace(br, points=[replace(p, value=frequency_hz(p.value, scales)) for p in br.points])
             for br in branches], axis_label("f", "Hz"))


def count_points(branches) -> int:
    return sum(len(br.points) for br in branches)


def run_limits(args):
    """The :class:`~gearsym.analysis.progress.Limits` of ``--max-points`` and ``--time-limit`` (where the command
    takes them)."""
    from gearsym.analysis.progress import Limits

    return Limits(max_points=getattr(args, "max_points", None), time_limit=getattr(args, "time_limit", None))


def stop_meta(limits) -> dict[str, Any]:
    """``{"stopped": reason}`` for a sidecar when a limit stopped the run, else nothing."""
    return {} if limits is None or limits.reason is None else {"stopped": limits.reason}


def stopped(limits, what: str, where: str) -> int:
    """The one line of a run that a limit stopped, ``gearsym: stopped: REASON; WHAT; WHERE``; its exit code (5)."""
    from gearsym.errors import LimitReached
    from gearsym.io.terminal import say

    say(f"gearsym: stopped: {limits.reason}; {what}; {where}", err=True)
    return LimitReached.exit_code


# --- partial tables (--resume, --overwrite) ---------------------------------------------------------

def partial_outputs(args) -> list:
    """The partial table and its sidecar beside ``--out`` (part of the plan of outputs: no clash with --plot)."""
    from gearsym.io import paths
    from gearsym.io.partial import partial_path
    from gearsym.io.tables import sidecar_path

    if args.out is None:
        return []
    partial = partial_path(args.out)
    return [paths.Output("--out", partial, "its partial table"),
            paths.Output("--out", sidecar_path(partial), "its partial sidecar")]


def resume_problems(args) -> list[str]:
    """The problems of ``--resume`` and ``--overwrite`` with ``--out``: each needs ``--out``, not both at once, the
    partial table's paths must be usable, and a partial table that a run without ``--resume`` would replace is
    refused unless ``--overwrite``."""
    import os

    from gearsym.io import paths
    from gearsym.io.partial import partial_path
    from gearsym.io.tables import sidecar_path

    problems = []
    if args.resume and args.out is None:
        problems.append("--resume needs --out (the table to resume)")
    if args.overwrite and args.out is None:
        problems.append("--overwrite needs --out (the partial table to replace)")
    if args.resume and args.overwrite:
        problems.append("give --resume (continue the partial table) or --overwrite (discard it), not both")
    if args.out is None:
        return problems
    partial = partial_path(args.out)
    problems += [f"--out: its partial table '{partial}' {p}" for p in paths.file_problems(partial, suffixes=paths.CSV)]
    side = sidecar_path(partial)
    problems += [f"--out: its partial sidecar '{side}' {p}" for p in paths.file_problems(side, suffixes=paths.JSON)]
    if not (args.resume or args.overwrite) and os.path.lexists(partial):
        problems.append(f"--out: '{partial}' holds the points of an unfinished run of this table; continue it with "
                        "--resume, or discard it and start afresh with --overwrite")
    return problems
