"""What a manifest is made of: a derived model's generated code and parameter domains (the cache-miss path).

This is the one place where the build layer reaches down into the
derivation and the code generator, always inside a function, so that a cache
hit (:func:`gearsym.build.load_system` finding a manifest) never imports
sympy or jinja2. :func:`manifest_of` turns a derived model into a
:class:`~gearsym.compile.manifest.Manifest`; :func:`parameter_check` gives
its parameter domains as plain data; :func:`value_identity` is what an
in-memory model's manifest key hashes in place of a file's bytes.
"""

from __future__ import annotations

import hashlib
import math
from typing import Any

from gearsym.compile.domains import ParameterCheck, Rule
from gearsym.compile.manifest import Manifest


def value_identity(value: Any) -> bytes:
    """The bytes that stand for an in-memory :class:`~gearsym.models.train.Train` or ``OdeSpec`` in a manifest key.

    Both are frozen dataclasses of text, whole numbers, floats and tuples of
    them, so their ``repr`` states every field (floats in the shortest text
    that reads back as the same double, the content hash, the source) and is
    the same in every process: two values with the same ``repr`` derive to
    the same code. A value changed with :func:`dataclasses.replace` has
    another ``repr``, so another key, even though it keeps the content hash
    of the file it came from.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from gearsym.models import load_train
    >>> train = load_train("neither_shaft")
    >>> value_identity(train) == value_identity(load_train("neither_shaft"))
    True
    >>> value_identity(replace(train, title="another")) == value_identity(train)
    False
    """
    return f"{type(value).__module__}.{type(value).__qualname__}\0{value!r}".encode()


def derived_manifest(key: str, spec, *, source: str, dimensional: bool) -> Manifest:
    """Derive and generate the model of ``spec`` (a Train or an ``OdeSpec``) into the manifest of ``key``."""
    from gearsym.errors import OptionError
    from gearsym.models.train import Train

    if isinstance(spec, Train):
        from gearsym.derive.pipeline import derive

        model = derive(spec, dimensional=dimensional)
    else:
        from gearsym.derive.ode import derive_ode

        if dimensional:
            raise OptionError(f"{spec.name}: an ode model has no dimensional form")
        model = derive_ode(spec)
    return manifest_of(model, key=key, source=source)


def manifest_of(model, *, key: str | None = None, source: str = "", bundle=None) -> Manifest:
    """The :class:`~gearsym.compile.manifest.Manifest` of a derived model, generating its code.

    Parameters
    ----------
    model : DerivedModel or OdeModel
    key : str, optional
        Its manifest key; by default the SHA-256 of the generated sources
        (for a model that is not cached).
    source : str
        The model file it came from (information only).
    bundle : CodeBundle, optional
        Code already generated from ``model`` (``gearsym.generate(model, chunk_ops=...)``).
    """
    if bundle is None:
        from gearsym.codegen.render import generate

        bundle = generate(model)
    kernel = bundle.kernel
    train = getattr(model, "train", None)
    if key is None:
        key = hashlib.sha256(f"{bundle.c_source}\0{bundle.py_source}".encode()).hexdigest()[:32]
    return Manifest(
        key=key, kind="ode" if train is None else "train", name=model.name, title=model.title,
        model_hash=bundle.model_hash, state_names=tuple(kernel.state_names), param_names=tuple(kernel.param_names),
        switching_names=tuple(kernel.switching_names), defaults={k: float(model.params[k]) for k in kernel.param_names},
        check=parameter_check(model),
        forced=kernel.period is not None, dimensional=bool(model.dimensional),
        options={} if train is None else train.options.as_dict(), c_source=bundle.c_source,
        py_source=bundle.py_source, source=source, **physical_scales(model))


def physical_scales(model) -> dict:
    """``{"scales": ..., "scales_missing": ...}`` of a derived model (see :class:`~gearsym.compile.manifest.Manifest`).

    The scales are the derived nondimensionalisation's at the model file's physical values: time
    ``1/omega_ref`` [s], length ``L_ref`` [m], force ``k L_ref`` [N] (``k``: the reference mesh's mean stiffness).
    A model in physical units has scales of 1.
    """
    if getattr(model, "train", None) is None:
        return {"scales": None, "scales_missing": (
            f"{model.name} is a model written as equations (kind = \"ode\"): it has no physical parameters (no "
            "masses, mesh stiffness or length scale) to give times in s, lengths in um and forces in N")}
    nd = model.nondim
    if nd is None:
        return with_rpm(model, {"scales": {"time": 1.0, "length": 1.0, "force": 1.0}, "scales_missing": ""})
    import sympy as sp

    physical = model.lagrange.catalogue.values
    sc = nd.scales
    needed = set().union(*(sp.sympify(e).free_symbols for e in (sc.mass_physical, sc.length_physical,
                                                                 sc.c1_physical, sc.stiffness)))
    missing = sorted(s.name for s in needed if physical.get(s) is None)
    if missing:
        return {"scales": None, "scales_missing": f"{model.name} has no physical value for {', '.join(missing)}, "
                                                  "which the physical scales are computed from"}
    length = nd.scale_values(physical)["L_ref"]
    return with_rpm(model, {"scales": {"time": 1.0 / nd.omega_ref(physical), "length": length,
                                       "force": float(physical[sc.stiffness]) * length}, "scales_missing": ""})


def with_rpm(model, found: dict) -> dict:
    """``found`` with the rpm scale, for a train whose file names ``operating.rpm_of``: ``scales["rpm"]``, the
    member's shaft speed in rpm per unit of the model's ``omega`` (the first mesh's frequency), and ``rpm_of``."""
    train = model.train
    if not train.rpm_of or found["scales"] is None or train.rpm_ratio is None:
        return found
    per_omega = train.rpm_ratio / found["scales"]["time"] * 60.0 / (2.0 * math.pi)   # rad/s of the mesh -> rpm
    return found | {"scales": found["scales"] | {"rpm": per_omega}, "rpm_of": train.rpm_of}


def parameter_check(model) -> ParameterCheck | None:
    """The domains a derived model's parameters must lie in, as plain data (picklable, no sympy to run).

    A gear train in dimensionless form: its groups' domains
    (:meth:`gearsym.derive.nondim.Nondimensionalisation.check`); in either
    form, that each time-varying mesh stiffness stays positive over its
    period (:attr:`~gearsym.derive.pipeline.DerivedModel.stiffness_rules`).
    An ``ode`` model: its ``[domains]`` and the rule that the
    forcing period is positive and finite
    (:meth:`gearsym.models.ode.OdeSpec.check_parameters`).
    """
    spec = getattr(model, "spec", None)
    if spec is not None:
        rules = tuple(Rule(name, d.kind, d.lo, d.hi) for name, d in spec.domains)
        code = None
        if spec.period is not None:
            import sympy as sp

            code = sp.pycode(model.period, fully_qualified_modules=True)
        return ParameterCheck("ode", rules, tuple(spec.parameters), spec.period, code)
    nondim = getattr(model, "nondim", None)
    stiffness = tuple(getattr(model, "stiffness_rules", ()))
    if nondim is None:
        return ParameterCheck("groups", stiffness=stiffness) if stiffness else None
    return ParameterCheck("groups", tuple(Rule(g.symbol.name, g.domain, text=g.text) for g in nondim.groups),
                          stiffness=stiffness)
