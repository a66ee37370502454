"""Two figures of docs/gear-quantities.md from the Python API: a K_v curve coloured by regime, a mesh-force spectrum.

    python docs/examples/gear_figures.py kv docs/figures/neither_shaft_dynamic_factor.png
    python docs/examples/gear_figures.py force docs/figures/kahraman_sdof_mesh_force.png

``kv``: the resonance curve of ``neither_shaft`` with a smaller backlash (``eta = 0.6``) over omega in [0.3, 2],
each orbit measured per mesh (``ContinuationSettings(mesh_quantities=True, grazing=True)``): the dynamic factor
``K_v = max W / W_static`` of each orbit, each segment in the colour of its impact regime, unstable orbits
dashed, folds, period doublings and grazing points marked. ``force``: the mesh force of ``kahraman_sdof``'s
periodic orbit (defaults, omega = 0.5) in N against time in ms, over three periods, and its amplitude spectrum in
Hz over 64 periods (whole periods: exact lines at the multiples of the mesh frequency), with the physical scales of
the model file (``System.physical_scales``).
"""

from __future__ import annotations

import sys

import numpy as np

import gearsym
from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
from gearsym.analysis.gear_quantities import REGIMES, frequency_hz, run_quantities
from gearsym.analysis.shooting import shoot
from gearsym.analysis.spectra import amplitude_spectrum
from gearsym.engine.settings import Settings
from gearsym.plot.figures import paper_style, save

REGIME_LINES = {"no-impact": "tab:green", "single-sided": "tab:orange", "double-sided": "tab:red"}
MARKS = {"fold": dict(marker="o", mfc="white", mec="black"), "period-doubling": dict(marker="s", mfc="white",
                                                                                       mec="black"),
         "grazing": dict(marker="v", mfc="white", mec="teal")}


def kv_figure(path: str) -> None:
    import matplotlib.pyplot as plt

    system = gearsym.load_system("neither_shaft").with_params(eta=0.6)
    curve = resonance_curve(system, start=0.3, stop=2.0, settings=Settings(steps=256),
                            cont=ContinuationSettings(mesh_quantities=True, grazing=True, subharmonics=()))
    with paper_style():
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for branch in curve:
            pts = branch.points
            for a, b in zip(pts, pts[1:]):
                regime = a.quantities[0].regime if not b.label.startswith("grazing") else b.quantities[0].regime
                ax.plot([a.value, b.value], [a.quantities[0].dynamic_factor, b.quantities[0].dynamic_factor],
                        color=REGIME_LINES[regime], linestyle="-" if a.stable and b.stable else "--", linewidth=1.3)
            for p in pts:
                kind = "grazing" if p.label.startswith("grazing") else p.label
                if kind in MARKS:
                    ax.plot([p.value], [p.quantities[0].dynamic_factor], linestyle="none", ms=5, **MARKS[kind])
        handles = [plt.Line2D([], [], color=REGIME_LINES[r], label=r) for r in REGIMES]
        handles += [plt.Line2D([], [], color="0.3", linestyle="--", label="unstable")]
        handles += [plt.Line2D([], [], linestyle="none", ms=5, label=k, **m) for k, m in MARKS.items()]
        ax.legend(handles=handles, loc="upper right", frameon=False, fontsize=8)
        ax.set_xlabel(r"$\omega$")
        ax.set_ylabel(r"$K_v$ (max mesh force / static mesh force)")
        ax.set_title(f"{system.name}, eta = 0.6: dynamic factor of the period-1 orbits")
        save(fig, path)


def force_figure(path: str) -> None:
    import matplotlib.pyplot as plt

    system = gearsym.load_system("kahraman_sdof")
    orbit = shoot(system)
    sc = system.physical_scales()
    periods, steps = 64, 512
    run = run_quantities(system, orbit.state, 0.0, periods * orbit.period, steps=periods * steps)
    t_ms = run.times * sc["time"] * 1e3
    force = run.forces[:, 0] * sc["force"]
    static = run.meshes[0].static_force * sc["force"]
    spectrum = amplitude_spectrum(force[:-1], (run.times[1] - run.times[0]) * sc["time"])   # cycles per s: Hz
    f_mesh = frequency_hz(system.params["omega"], sc)
    with paper_style():
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 5.6))
        shown = run.times <= 3 * orbit.period
        top.plot(t_ms[shown], force[shown], color="black", linewidth=1.0, label="mesh force")
        top.axhline(static, color="tab:blue", linestyle="--", linewidth=0.9, label=f"static {static:.0f} N")
        top.axhline(0.0, color="0.5", linewidth=0.6)
        top.set_xlabel("t [ms]")
        top.set_ylabel("W [N]")
        top.legend(loc="upper right", frameon=False, fontsize=8)
        m = run.meshes[0]
        top.set_title(f"{system.name}, omega = {system.params['omega']:g} ({f_mesh:.1f} Hz): {m.regime}, "
                      f"contact loss {100 * m.contact_loss:.1f} %, K_v = {m.dynamic_factor:.3f}")
        keep = spectrum.frequency <= 8.5 * f_mesh
        bottom.vlines(spectrum.frequency[keep], 0.0, spectrum.amplitude[0][keep], color="black", linewidth=1.2)
        bottom.set_xlabel(f"f [Hz] (ticks at the multiples of the mesh frequency f_m = {f_mesh:.1f} Hz)")
        bottom.set_ylabel("amplitude of W [N]")
        bottom.set_xticks([k * f_mesh for k in range(9)], [f"{k * f_mesh:.0f}" for k in range(9)])
        bottom.set_xlim(0.0, 8.5 * f_mesh)
        fig.tight_layout()
        save(fig, path)


def main(argv: list[str]) -> int:
    figures = {"kv": kv_figure, "force": force_figure}
    if len(argv) != 2 or argv[0] not in figures:
        print(f"usage: python docs/examples/gear_figures.py {{{','.join(figures)}}} FIGURE.png", file=sys.stderr)
        return 2
    figures[argv[0]](argv[1])
    print(f"wrote {argv[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
