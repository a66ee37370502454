"""Generated code does not depend on Python's hash seed: the committed generated/ must be reproducible.

The code is generated here, in this process (its own hash seed, random unless PYTHONHASHSEED is set, and
the derivations shared with the other tests), and in a fresh process with another fixed seed: one
derivation per model in a subprocess instead of three.
"""

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gearsym import generate
from tests.scenarios import model

ROOT = Path(__file__).parents[2]
NAMES = ("micro_segment", "two_stage")
SCRIPT = ("import hashlib, sys; from gearsym import derive, generate\n"
          "for name in sys.argv[1:]:\n"
          "    files = generate(derive(name)).files\n"
          "    print(hashlib.sha256(''.join(files[k] for k in sorted(files)).encode()).hexdigest())")


def _digest(files) -> str:
    return hashlib.sha256("".join(files[k] for k in sorted(files)).encode()).hexdigest()


@pytest.mark.slow
def test_generation_is_the_same_under_any_hash_seed():
    here = {name: _digest(generate(model(name)).files) for name in NAMES}
    seed = "1" if os.environ.get("PYTHONHASHSEED") == "0" else "0"
    out = subprocess.run([sys.executable, "-c", SCRIPT, *NAMES], capture_output=True, text=True, cwd=ROOT,
                         env=dict(os.environ, PYTHONHASHSEED=seed), timeout=900, check=True)
    there = dict(zip(NAMES, out.stdout.split()))
    for name in NAMES:
        assert here[name] == there[name], f"{name}: the generated code changes with the hash seed"
