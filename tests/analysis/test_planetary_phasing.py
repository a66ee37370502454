"""Mesh phasing seen in the spectrum of the sun's net mesh torque (Parker & Lin 2004).

With N equally spaced identical planets, the sun-planet mesh of planet n
runs ``gamma_n = frac(Z_s (n - 1) / N)`` of a mesh period behind planet 1's
(docs/drivetrains.md, gearsym/models/planetary.py), and by the set's cyclic
symmetry its force is planet 1's delayed by ``gamma_n T``. Harmonic l of the
mesh frequency in the sum of the N forces therefore carries the factor
``sum_n exp(-2 pi i l Z_s (n - 1) / N)``: N when ``l Z_s / N`` is a whole
number, 0 otherwise. In phase (``Z_s`` divisible by N) every harmonic reaches
the sun; sequentially phased (``Z_s mod N = 1``) only the multiples of N do.

The test runs ``gearsym timeseries`` on two sets that differ only in their
teeth (28/112/42, in phase; the built-in's 29/111/41, sequential), loaded
heavily enough that no tooth separates and excited by transmission errors of
5 harmonics (and the stiffness variation). It computes each sun-planet
mesh force from the recorded states with the force law written here
(``F / (k b) = kappa(tau) (delta - 1) + 2 zeta delta'``, ``delta = x - e(tau)``,
stiffness and error lagging by the phases computed here) and reads the
harmonics of their sum from an FFT over 16 whole mesh periods after the
transient.
"""

import csv
import json
import math
import tomllib

import numpy as np
import pytest

from gearsym.cli.main import main
from gearsym.models import resolve

N = 4
PERIODS, SAMPLES = 16, 32
SUN_ERROR = [(1, 2.0e-6, 0.0), (2, 1.0e-6, 0.5), (3, 6.0e-7, -0.7), (4, 4.0e-7, 1.1), (5, 3.0e-7, 0.2)]
RING_ERROR = [(1, 1.0e-6, 0.3), (3, 4.0e-7, 0.0)]


def terms(spec):
    return "[" + ", ".join(f"{{ order = {r}, amplitude = {a!r}, phase = {p!r} }}" for r, a, p in spec) + "]"


def model_text(teeth):
    text = resolve("planetary").read_text()
    text = text.replace("[planetary.sun_mesh]\n", f"[planetary.sun_mesh]\nerror = {{ terms = {terms(SUN_ERROR)} }}\n")
    text = text.replace("[planetary.ring_mesh]\n",
                        f"[planetary.ring_mesh]\nerror = {{ terms = {terms(RING_ERROR)} }}\n")
    zs, zr, zp = teeth
    old = "teeth = { sun = 29, ring = 111, planet = 41 }"
    assert old in text
    return text.replace(old, f"teeth = {{ sun = {zs}, ring = {zr}, planet = {zp} }}")


def sun_torque_harmonics(tmp_path, capsys, teeth):
    """Amplitudes of harmonics 0..8 of the sum of the sun-planet mesh forces, and the smallest deflection."""
    path = tmp_path / f"planetary_{teeth[0]}.toml"
    path.write_text(model_text(teeth))
    out = tmp_path / f"series_{teeth[0]}.csv"
    code = main(["timeseries", str(path), "--set", "Fm=20", "--transient", "200", "--duration", str(PERIODS),
                 "--samples-per-period", str(SAMPLES), "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))[:-1]           # PERIODS whole periods: drop the closing sample
    assert len(rows) == PERIODS * SAMPLES
    params = json.loads(out.with_suffix(".json").read_text())["params"]
    block = tomllib.loads(path.read_text())["planetary"][0]
    b = block["sun_mesh"]["backlash"]
    ka = block["sun_mesh"]["stiffness"]["terms"][0]["amplitude"]
    omega, zeta = params["omega"], params["zeta"]
    t = np.array([float(r["t"]) for r in rows])
    total = np.zeros_like(t)
    smallest = math.inf
    for n in range(1, N + 1):
        lag = 2 * math.pi * ((teeth[0] * (n - 1) / N) % 1)        # Parker & Lin: frac(Z_s psi_n / 2 pi)
        arg = omega * t - lag
        e = sum(a / b * np.cos(r * arg + p) for r, a, p in SUN_ERROR)
        de = sum(-a / b * r * omega * np.sin(r * arg + p) for r, a, p in SUN_ERROR)
        x = np.array([float(row[f"x_sp{n}"]) for row in rows])
        xd = np.array([float(row[f"x_sp{n}_d"]) for row in rows])
        delta, rate = x - e, xd - de
        smallest = min(smallest, delta.min())
        total += (1 + ka * np.cos(arg)) * (delta - 1) + 2 * zeta * rate
    spectrum = np.abs(np.fft.rfft(total)) / len(total)
    # the mean: the sun's torque balance, r_s sum F = T_D, that is sum F / (k b) = Fm (the force law is right)
    assert spectrum[0] == pytest.approx(params["Fm"], rel=1e-9)
    return spectrum[[l * PERIODS for l in range(9)]], spectrum, smallest


@pytest.mark.slow
@pytest.mark.parametrize("teeth, passes", [
    ((28, 112, 42), set(range(1, 9))),          # in phase: Z_s / N = 7, every harmonic
    ((29, 111, 41), {4, 8}),                     # sequential: l * 29 / 4 whole only for l = 4, 8
])
def test_sun_torque_harmonics_follow_parker_and_lin(tmp_path, capsys, teeth, passes):
    harmonics, spectrum, smallest = sun_torque_harmonics(tmp_path, capsys, teeth)
    assert smallest > 1.0, "every sun-planet mesh stays in contact (linear contact)"
    present = [harmonics[l] for l in passes]
    scale = max(present)
    between = np.arange(len(spectrum)) % PERIODS != 0        # bins between the harmonics of the mesh frequency
    noise = spectrum[between].max()
    assert noise < 1e-9 * scale, "the transient has died and the window holds whole periods"
    for l in range(1, 9):
        if l in passes:
            assert harmonics[l] > 1e-6 * scale and harmonics[l] > 1e3 * noise, (l, harmonics[l], scale)
        else:
            assert harmonics[l] < 1e-9 * scale, (l, harmonics[l], scale)
