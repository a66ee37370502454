"""One place that turns names into sympy symbols with consistent assumptions.

A sympy symbol is identified by its name *and* its assumptions, so every
stage must create its symbols here.
"""

from __future__ import annotations

import sympy as sp

from gearsym.models.train import Quantity

TIME = sp.Symbol("t", real=True)
TAU = sp.Symbol("tau", real=True)


def positive(name: str) -> sp.Symbol:
    return sp.Symbol(name, positive=True)


def nonnegative(name: str) -> sp.Symbol:
    return sp.Symbol(name, nonnegative=True)


def real(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def of(q: Quantity, kind: str = "real") -> sp.Symbol:
    """The symbol of a model-file quantity (``kind``: positive, nonnegative or real)."""
    return {"positive": positive, "nonnegative": nonnegative, "real": real}[kind](q.symbol)


def coordinate(name: str) -> tuple[sp.Symbol, sp.Symbol]:
    """A generalized coordinate and its rate: ``x`` and ``x_d``."""
    return real(name), real(f"{name}_d")
