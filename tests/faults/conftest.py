"""Fixtures of the compile-cache and System API fault tests: a private cache, a small forced model, counted builds."""

from __future__ import annotations

import os
import tempfile

import pytest

import gearsym
import gearsym.compile.library as library_mod
from gearsym.compile import cc

from tests.faults.cache_support import OSCILLATOR


def _system_compiler(patch) -> None:
    """No ``$CC`` from the user's environment: the system compiler, through the suite's memoising front if it
    runs (tests/conftest.py; the real compiler still builds each distinct source once)."""
    if "GEARSYM_TEST_REAL_CC" not in os.environ:
        patch.delenv("CC", raising=False)


@pytest.fixture(scope="module")
def private_cache(tmp_path_factory):
    """A module that uses this (``pytestmark = pytest.mark.usefixtures("private_cache")``) never touches the
    user's cache, even in tests that do not ask for a fresh one."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("GEARSYM_CACHE_DIR", str(tmp_path_factory.mktemp("module-cache")))
        _system_compiler(patch)
        patch.delenv("GEARSYM_LOCK_TIMEOUT", raising=False)
        yield


@pytest.fixture(scope="session")
def oscillator():
    """A small forced model that compiles fast (derived once: a derivation is a value, no cache is involved)."""
    return gearsym.derive(str(OSCILLATOR))


@pytest.fixture(scope="module")
def reference(oscillator):
    """The Python twin: the independent answer a healed C library must give."""
    return gearsym.load_system(oscillator, backend="python")


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty private cache, the system compiler, and a private temporary directory."""
    root = tmp_path / "cache"
    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(root))
    _system_compiler(monkeypatch)
    monkeypatch.delenv("GEARSYM_LOCK_TIMEOUT", raising=False)
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    return root


@pytest.fixture
def builds(monkeypatch):
    """Counts the compiler runs (the real compiler still runs)."""
    runs = []
    real = library_mod.compile_shared

    def counting(sources, target, compiler, flags=cc.FLAGS):
        runs.append(target)
        real(sources, target, compiler, flags)

    monkeypatch.setattr(library_mod, "compile_shared", counting)
    return runs
