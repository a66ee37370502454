"""Fixtures shared by several rooms of the test suite."""

from __future__ import annotations

import os
import shlex
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

MEMO_CC = Path(__file__).parent / "tools" / "memo_cc.py"
SLOW_BY_COST = Path(__file__).parent / "slow_by_cost.txt"


def _slow_by_cost() -> set[str]:
    lines = SLOW_BY_COST.read_text(encoding="utf-8").splitlines()
    return {line.strip() for line in lines if line.strip() and not line.startswith("#")}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark the tests of tests/slow_by_cost.txt ``slow`` (before ``-m`` selects); a full run refuses a stale line."""
    listed = _slow_by_cost()
    found = set()
    for item in items:
        if item.nodeid in listed:
            item.add_marker(pytest.mark.slow)
            found.add(item.nodeid)
    if list(config.args) == list(config.getini("testpaths")) and listed - found:
        stale = "; ".join(sorted(listed - found))
        raise pytest.UsageError(f"tests/slow_by_cost.txt names tests that were not collected: {stale}")


def _real_compiler() -> str | None:
    """The compiler command gearsym would choose (:func:`gearsym.compile.cc.find_compiler`: ``$CC``, else the
    system's, else ziglang's); ``None`` without one, or with ``GEARSYM_CC=zig``, which never reads ``$CC``."""
    from gearsym.compile import cc
    from gearsym.errors import SettingsError

    try:
        found = None if cc.compiler_choice() == cc.ZIG else cc.find_compiler()
    except SettingsError:   # a GEARSYM_CC gearsym refuses: the tests say so, not this hook
        return None
    return None if found is None else found[0]


def pytest_configure(config):
    """Run this session's compiles through tests/tools/memo_cc.py: an identical compile is done once.

    ``$CC`` points at a front script for the whole run, subprocesses and workers included; the real
    compiler behind it is the one gearsym would have chosen. Tests that are about the compiler set or
    remove ``$CC`` themselves. ``GEARSYM_TEST_MEMO_CC=0`` runs the real compiler every time.
    """
    real = _real_compiler()
    if real is None or os.environ.get("GEARSYM_TEST_MEMO_CC", "1") == "0" or hasattr(config, "workerinput"):
        return
    store = Path(tempfile.mkdtemp(prefix="gearsym-test-cc-"))
    front = store / "cc"
    front.write_text(f"#!/bin/sh\nexec {shlex.quote(sys.executable)} {shlex.quote(str(MEMO_CC))} \"$@\"\n")
    front.chmod(0o755)
    config._gearsym_memo_cc = (store, {k: os.environ.get(k) for k in ("CC", "GEARSYM_TEST_REAL_CC",
                                                                        "GEARSYM_TEST_CC_STORE")})
    os.environ.update(CC=str(front), GEARSYM_TEST_REAL_CC=real, GEARSYM_TEST_CC_STORE=str(store))


def pytest_unconfigure(config):
    memo = getattr(config, "_gearsym_memo_cc", None)
    if memo is None:
        return
    store, saved = memo
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    shutil.rmtree(store, ignore_errors=True)


@pytest.fixture
def unwritable_dir(tmp_path):
    """A directory in which this process cannot create a file, whoever runs the tests, root included.

    On Linux it is this process's own ``/proc/<pid>`` (owned by this user, mode 0555): the kernel refuses
    new files there to everyone, where a folder without write permission binds every user but root.
    Elsewhere it is such a folder (CI runs on Linux).
    """
    if sys.platform.startswith("linux"):
        folder = Path(f"/proc/{os.getpid()}")
        assert folder.is_dir() and not os.access(folder, os.W_OK)
        yield folder
        return
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        yield folder
    finally:
        folder.chmod(0o755)
