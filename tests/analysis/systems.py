"""Compiled systems shared by the chaos-tool tests (derivation and compilation are the slow part)."""

from functools import lru_cache
from pathlib import Path

import gearsym

ROOT = Path(__file__).parents[2]
ODE = ROOT / "tests" / "data" / "ode"


@lru_cache(maxsize=None)
def ode(name: str):
    """A compiled ``tests/data/ode/<name>.toml`` model (C backend)."""
    return gearsym.derive(ODE / f"{name}.toml").compile(backend="c")


@lru_cache(maxsize=None)
def gear(name: str, options: tuple = ()):
    """A compiled built-in gear model with convention ``options`` (C backend)."""
    return gearsym.derive(name, options=dict(options) or None).compile(backend="c")
