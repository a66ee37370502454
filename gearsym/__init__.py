"""gearsym: symbolic derivation, code generation and non-smooth analysis of gear-train dynamics.

The pipeline stages can be called one by one; each returns a plain value:

>>> import gearsym
>>> train = gearsym.load_train("neither_shaft")
>>> model = gearsym.derive(train)                 # symbolic values (sympy)
>>> model.state_names
('x_m', 'x_m_d')
>>> bundle = gearsym.generate(model)              # the generated sources
>>> system = gearsym.load_system(model)           # compiled, through the cache
>>> system.params == model.params
True

``gearsym.load_system("neither_shaft")`` gives the same system from the
model's name or file; once cached it derives nothing and imports no sympy.

Importing ``gearsym`` loads nothing heavy: every public name is imported on
first use, so the engine and the analyses run without sympy or jinja2 loaded.
"""

from __future__ import annotations

import importlib
from typing import Any

from gearsym._version import __version__

# public name -> module that defines it
_EXPORTS: dict[str, str] = {
    # models and derivation (sympy)
    "Options": "gearsym.models",
    "Train": "gearsym.models",
    "builtin_models": "gearsym.models",
    "load_train": "gearsym.models",
    "lagrange": "gearsym.derive.lagrange",
    "reduce_rigid_body": "gearsym.derive.reduce",
    "apply_mesh_coordinate": "gearsym.derive.mesh_coordinate",
    "nondimensionalise": "gearsym.derive.nondim",
    "first_order": "gearsym.derive.first_order",
    "DerivedModel": "gearsym.derive.pipeline",
    "load_model": "gearsym.derive.pipeline",
    "OdeModel": "gearsym.derive.ode",
    "derivation_settings": "gearsym.budget",
    # code generation and compiled systems
    "CodeBundle": "gearsym.codegen.render",
    "generate": "gearsym.codegen.render",
    "System": "gearsym.compile.system",
    "load_system": "gearsym.build",
    # engine and analyses (no sympy)
    "Settings": "gearsym.engine.settings",
    "Flow": "gearsym.engine.integrate",
    "flow": "gearsym.engine.integrate",
    "PeriodicOrbit": "gearsym.analysis.shooting",
    "ShootingSettings": "gearsym.analysis.shooting",
    "shoot": "gearsym.analysis.shooting",
    "Branch": "gearsym.analysis.continuation",
    "BranchEnd": "gearsym.analysis.continuation",
    "BranchPoint": "gearsym.analysis.continuation",
    "ContinuationSettings": "gearsym.analysis.continuation",
    "resonance_curve": "gearsym.analysis.continuation",
    "ResonanceCurve": "gearsym.analysis.continuation",
    "EndReason": "gearsym.analysis.continuation",
    # simulation and the chaos tools (no sympy)
    "simulate": "gearsym.engine.simulate",
    "Simulation": "gearsym.engine.simulate",
    "Events": "gearsym.engine.simulate",
    "bifurcation_diagram": "gearsym.analysis.bifurcation",
    "SweepSettings": "gearsym.analysis.sweep",
    "SweepTable": "gearsym.analysis.sweep",
    "SweepPoint": "gearsym.analysis.sweep",
    "poincare": "gearsym.analysis.poincare",
    "PoincareSettings": "gearsym.analysis.poincare",
    "PoincareResult": "gearsym.analysis.poincare",
    "PhaseSection": "gearsym.analysis.poincare",
    "SurfaceSection": "gearsym.analysis.poincare",
    "PlaneSection": "gearsym.analysis.poincare",
    "lyapunov": "gearsym.analysis.lyapunov",
    "tangent_run": "gearsym.analysis.lyapunov",
    "LyapunovSettings": "gearsym.analysis.lyapunov",
    "LyapunovResult": "gearsym.analysis.lyapunov",
    "classify": "gearsym.analysis.classify",
    "ClassifySettings": "gearsym.analysis.classify",
    "Motion": "gearsym.analysis.classify",
    "timeseries": "gearsym.analysis.spectra",
    "TimeSeriesSettings": "gearsym.analysis.spectra",
    "TimeSeries": "gearsym.analysis.spectra",
    "amplitude_spectrum": "gearsym.analysis.spectra",
    "Locus": "gearsym.analysis.loci",
    "LocusSettings": "gearsym.analysis.loci",
    "continue_locus": "gearsym.analysis.loci",
    "locus_point": "gearsym.analysis.loci",
    # stability charts and basins (no sympy)
    "stability_chart": "gearsym.analysis.chart",
    "Chart": "gearsym.analysis.chart",
    "ChartSettings": "gearsym.analysis.chart",
    "basins": "gearsym.analysis.basins",
    "BasinMap": "gearsym.analysis.basins",
    "BasinSettings": "gearsym.analysis.basins",
    # errors
    "GearsymError": "gearsym.errors",
    "InputError": "gearsym.errors",
    "ModelFileError": "gearsym.errors",
    "UnknownModelError": "gearsym.errors",
    "OptionError": "gearsym.errors",
    "ParameterError": "gearsym.errors",
    "DerivationError": "gearsym.errors",
    "DerivationBudgetError": "gearsym.errors",
    "CompileError": "gearsym.errors",
    "SettingsError": "gearsym.errors",
    "SettingsTypeError": "gearsym.errors",
    "ArgumentError": "gearsym.errors",
    "NoSolutionError": "gearsym.errors",
    "IntegrationError": "gearsym.errors",
    "ShootingError": "gearsym.errors",
    "EquilibriumError": "gearsym.errors",
    "UnforcedModelError": "gearsym.errors",
    "AperiodicForcingError": "gearsym.errors",
    "NoMeshError": "gearsym.errors",
    "PhysicalUnitsError": "gearsym.errors",
    "Interrupted": "gearsym.errors",
}

_SUBPACKAGES = ("derive",)
"""Public names that are subpackages: ``gearsym.derive`` is the package, and calling it derives."""

__all__ = sorted([*_EXPORTS, *_SUBPACKAGES, "__version__"])


def __getattr__(name: str) -> Any:
    if name in _SUBPACKAGES:
        return importlib.import_module(f"gearsym.{name}")   # the import records it as this attribute
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'gearsym' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
