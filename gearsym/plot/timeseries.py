"""The four panels of Huang & Xiong's Fig. 7: time history, phase portrait, Poincaré points, FFT spectrum."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gearsym.plot.figures import phase_axes, plt, save, text
from gearsym.plot.style import axis_label, styled, symbol

if TYPE_CHECKING:  # pragma: no cover
    from gearsym.analysis.spectra import TimeSeries


def plot_timeseries(series: TimeSeries, path: str | Path, *, coordinate: int = 0, title: str = "",
                    window: float = 20.0, max_frequency: float = 5.0, size: tuple[float, float] | None = None,
                    style: str = "paper") -> Path:
    """Draw the four panels and save to ``path``.

    ``window``: the time history shows the last ``window`` forcing periods
    (model time if autonomous); ``max_frequency``: the spectrum's upper limit
    in its unit (the forcing frequency). ``title``, ``size`` (inches) and ``style`` (``"paper"``,
    ``"screen"``): the figure options of :mod:`gearsym.plot.style`.
    """
    with styled(title=title, size=size, style=style) as look:
        i, j = phase_axes(series.state_names, coordinate)
        unit = series.period or 1.0
        name, rate = symbol(series.state_names[i]), symbol(series.state_names[j])
        fig, axes = plt.subplots(2, 2, figsize=look.figsize((8, 6)))
        (a, b), (c, d) = axes
        keep = series.t >= series.t[-1] - window * unit
        a.plot(series.t[keep], series.y[i, keep], color="black", lw=0.7)
        a.set_xlabel(axis_label("t", series.time_unit))
        a.set_ylabel(name)
        a.set_title("(a) time history")
        b.plot(series.y[i], series.y[j], color="black", lw=0.4)
        b.set_xlabel(name)
        b.set_ylabel(rate)
        b.set_title("(b) phase portrait")
        if len(series.poincare):
            c.plot(series.poincare[:, i], series.poincare[:, j], "o", ls="", ms=2, color="black")
        c.set_xlabel(name)
        c.set_ylabel(rate)
        c.set_title(f"(c) Poincaré points ({len(series.poincare)})")
        spec = series.spectrum
        show = spec.frequency <= max_frequency
        d.plot(spec.frequency[show], spec.amplitude[i, show], color="black", lw=0.7)
        d.set_xlabel(axis_label("f", spec.unit) if spec.unit == "Hz" else
                     "frequency / forcing frequency" if series.period else "frequency (cycles per unit time)")
        d.set_ylabel(f"amplitude of {name}")
        d.set_title("(d) FFT spectrum")
        d.set_xlim(0, max_frequency if np.any(show) else None)
        if title:
            fig.suptitle(text(title))
        fig.tight_layout()
        return save(fig, path, look)
