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
               title: str, meta: dict[str, Any], size: tuple[float, float] | None = None,
               style: str = "paper") -> list[Path]:
    """Write the branch table (with its sidecar) and the figure, those asked for; return the paths written.

    ``title``, ``size``, ``style``: the figure's options (:func:`gearsym.cli.options.figure`)."""
    from gearsym.io.tables import write_branches

    from gearsym.io.atomic import write_each

    def figure() -> list[Path]:
        from gearsym.plot.resonance import plot_resonance

        return [plot_resonance(branches, plot, param=param, title=title, size=size, style=style)]

    def mat() -> tuple[Path]:   # --format mat: the same columns, rows and metadata in a MATLAB file
        from gearsym.io.export import write_mat
        from gearsym.io.tables import branch_columns, branch_ends, branch_meshes, branch_rows

        return write_mat(out, branch_columns(param, state_names, branch_meshes(branches)), branch_rows(branches),
                         meta | {"param": param, "branches": branch_ends(branches)})

    writers = []
    if out is not None and out.suffix.lower() == ".mat":
        writers.append(mat)
    elif out is not None:
        writers.append(lambda: write_branches(branches, out, state_names, meta | {"param": param}))
    if plot is not None:
        writers.append(figure)
    return write_each(writers)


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
