"""Reproductions of the seed papers: figure recipes, statement tables, findings, a report and convention studies.

``gearsym reproduce aihara2022|huang2016`` (gearsym/cli/reproduce.py) runs them.
One module per paper (:mod:`~gearsym.reproduce.aihara2022`,
:mod:`~gearsym.reproduce.huang2016`) holds its :class:`~gearsym.reproduce.framework.Paper`;
:mod:`~gearsym.reproduce.runner` computes and caches the jobs with the engine's
analyses, :mod:`~gearsym.reproduce.measures` computes our value of each stated
number from the tables, :mod:`~gearsym.reproduce.report` writes the report and
:mod:`~gearsym.reproduce.study` the convention studies.
"""

from __future__ import annotations

PAPER_KEYS = ("aihara2022", "huang2016")


def paper(key: str):
    """The :class:`~gearsym.reproduce.framework.Paper` of ``key`` (one of :data:`PAPER_KEYS`)."""
    if key == "aihara2022":
        from gearsym.reproduce.aihara2022 import PAPER
    elif key == "huang2016":
        from gearsym.reproduce.huang2016 import PAPER
    else:
        raise KeyError(key)
    return PAPER


__all__ = ["PAPER_KEYS", "paper"]
