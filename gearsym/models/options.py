"""Convention options of a gear train.

The source papers leave some modelling choices open. Each choice is a named
option with a default; a model file may set its own defaults in
``[options]`` and a user may override any of them (``--option key=value``).
Options are validated once, here, and enter the model hash.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from gearsym.errors import OptionError
from gearsym.io.terminal import shown


@dataclass(frozen=True)
class OptionSpec:
    """One option: its accepted words, whether a number is accepted, and why.

    ``number`` is ``"positive"`` (a positive finite number, at least
    ``minimum`` and at most ``maximum`` when they are given) or ``"int>=1"``
    (a whole number from 1 to ``maximum``) when a number is accepted.
    """

    name: str
    default: Any
    choices: tuple[str, ...]
    number: str | None
    doc: str
    maximum: float | None = None
    minimum: float | None = None


OPTION_SPECS: tuple[OptionSpec, ...] = (
    OptionSpec(
        "mesh_coordinate", "relative", ("relative", "dte"), None,
        "`relative`: the state holds x = ra*theta_a - rb*theta_b and the error sits inside "
        "f(x - e). `dte`: the state holds the dynamic transmission error u = x - e and "
        "-m_e*e'' appears as forcing (Huang Eq. 6). Both describe the same dynamics.",
    ),
    OptionSpec(
        "backlash_origin", "center", ("center", "contact"), None,
        "`center`: dead zone abs(delta) <= b (Huang Eq. 4). `contact`: origin at drive-side "
        "contact, dead zone -2b < delta < 0. The two are the same system shifted by b.",
    ),
    OptionSpec(
        "backlash_eta", "half", ("half", "total"), None,
        "What the dimensionless backlash eta measures: `half` the half-backlash b/L, "
        "`total` the whole clearance 2b/L.",
    ),
    OptionSpec(
        "mesh_damping", "always", ("always", "contact"), None,
        "`always`: viscous mesh damping acts in every region (Kahraman-Singh, Huang). "
        "`contact`: it acts only while teeth touch, so the mesh force jumps at separation.",
    ),
    OptionSpec(
        "time_scale", "mesh", ("mesh", "gear", "paper"), "positive",
        "Factor c1 multiplying every dimensionless force term: `mesh` c1 = 1 "
        "(omega_n = sqrt(k/m_e)), `gear` c1 = 1/mu (omega_n = sqrt(k r_a^2/I_a)), "
        "`paper` c1 = 1/2 (the reading that fits Aihara & Sakamoto), or a number from 1e-6 to 1e6.",
        maximum=1e6, minimum=1e-6,
    ),
    OptionSpec(
        "length_scale", "static_deflection", ("static_deflection", "half_backlash"), "positive",
        "Length L of the dimensionless coordinates: `static_deflection` L = F_m/k, "
        "`half_backlash` L = b, or a length in metres from 1e-12 to 1e3.",
        maximum=1e3, minimum=1e-12,
    ),
    OptionSpec(
        "shaft_damping", "physical", ("physical", "fraction"), None,
        "`physical`: zeta_s = C_s/(2 sqrt(c1 K_s I_gear)). `fraction`: a term 2 zeta_s Theta' "
        "written in the dimensionless shaft force, as the mesh's 2 zeta is.",
    ),
    OptionSpec(
        "loading", "constant_torque", ("constant_torque", "constant_power"), None,
        "`constant_torque`: the mean drive torque is fixed. `constant_power`: "
        "T_Dm = P/Omega_pinion, so the mean force falls as 1/omega along a sweep (Huang 3.1).",
    ),
    OptionSpec(
        "frequency_definition", "mesh", ("mesh", "paper"), None,
        "`mesh`: omega = mesh frequency / omega_n. `paper` (pair-summed stiffness only): "
        "omega is Huang's Omega_k = omega_k/(eps omega_n), so the mesh frequency is eps^2 omega.",
    ),
    OptionSpec(
        "profile_harmonics", 16, (), "int>=1",
        "Number N_D of mesh harmonics onto which the pair-summed profile deviation D is "
        "projected before it is differentiated (Huang's 'further Fourier transform').",
        maximum=256,
    ),
)

_BY_NAME = {spec.name: spec for spec in OPTION_SPECS}


@dataclass(frozen=True)
class Options:
    """The validated convention options of one train. See :data:`OPTION_SPECS`."""

    mesh_coordinate: str = "relative"
    backlash_origin: str = "center"
    backlash_eta: str = "half"
    mesh_damping: str = "always"
    time_scale: str | float = "mesh"
    length_scale: str | float = "static_deflection"
    shaft_damping: str = "physical"
    loading: str = "constant_torque"
    frequency_definition: str = "mesh"
    profile_harmonics: int = 16

    def __post_init__(self) -> None:
        """Every value checked by :func:`coerce_option`, as a file's or a dict's are: ``Options(time_scale="abc")``
        made directly is an :class:`~gearsym.errors.OptionError`, not a value found wrong deep in a derivation."""
        problems = []
        for f in fields(self):
            try:
                object.__setattr__(self, f.name, coerce_option(f.name, getattr(self, f.name)))
            except OptionError as err:
                problems += err.problems
        if problems:
            raise OptionError(problems)

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def updated(self, changes: dict[str, Any], *, where: str = "option") -> "Options":
        """Return a copy with ``changes`` applied, validating every one of them."""
        if not isinstance(changes, Mapping):
            raise OptionError(f"{where} must be a table of option = value, not {type(changes).__name__}")
        values, problems = {}, []
        for key, raw in changes.items():
            try:
                values[key] = coerce_option(key, raw)
            except OptionError as err:
                problems.extend(f"{where} {p}" for p in err.problems)
        if problems:
            raise OptionError(problems)
        return replace(self, **values)


def coerce_option(key: str, raw: Any) -> Any:
    """Validate one option value (a word, a number, or a string holding one).

    Examples
    --------
    >>> coerce_option("time_scale", "0.5"), coerce_option("profile_harmonics", 8.0)
    (0.5, 8)
    >>> coerce_option("time_scale", "inf")
    Traceback (most recent call last):
    ...
    gearsym.errors.OptionError: 'time_scale' = 'inf' is not accepted (accepted: mesh, gear, paper, a number from 1e-06 to 1e+06)
    """
    spec = _BY_NAME.get(key) if isinstance(key, str) else None
    if spec is None:
        known = ", ".join(sorted(_BY_NAME))
        raise OptionError(f"{shown(key)} is not an option (known: {known})")
    if isinstance(raw, str) and raw in spec.choices:
        return raw
    if spec.number is not None and not isinstance(raw, bool):
        number = _as_number(raw)
        if number is not None and math.isfinite(number):
            if spec.number == "int>=1" and number.is_integer() and 1 <= number <= (spec.maximum or math.inf):
                return int(number)
            if spec.number == "positive" and number > 0 and (spec.minimum or 0) <= number <= (spec.maximum or math.inf):
                return float(number)
    accepted = list(spec.choices)
    if spec.number == "positive":
        accepted.append(f"a number from {spec.minimum:g} to {spec.maximum:g}" if spec.maximum else
                        "a positive finite number")
    if spec.number == "int>=1":
        accepted.append(f"a whole number from 1 to {spec.maximum}" if spec.maximum else "a whole number >= 1")
    raise OptionError(f"'{key}' = {shown(raw)} is not accepted (accepted: {', '.join(accepted)})")


def _as_number(raw: Any) -> float | None:
    """``raw`` as a float, if it is a number or a string holding a plain decimal number."""
    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        try:
            return float(raw)
        except OverflowError:  # an integer beyond the floats
            return math.inf
    if isinstance(raw, str) and len(raw) <= 64:
        from gearsym.io.plain import plain_number

        return plain_number(raw)   # a plain decimal: not '1_0', whatever float() takes
    return None


def option_overrides(options: Any) -> dict[str, Any]:
    """Check the ``options`` argument of the Python API: ``None`` or a mapping of option names.

    Examples
    --------
    >>> option_overrides(None), option_overrides({"time_scale": "gear"})
    ({}, {'time_scale': 'gear'})
    >>> option_overrides("time_scale=gear")
    Traceback (most recent call last):
    ...
    gearsym.errors.OptionError: options must be a dict of option name to value (or None), not str
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise OptionError(f"options must be a dict of option name to value (or None), not {type(options).__name__}")
    bad = [k for k in options if not isinstance(k, str)]
    if bad:
        raise OptionError([f"option names are strings, not {shown(k)}" for k in bad])
    return dict(options)


def parse_option_args(items: list[str]) -> dict[str, str]:
    """Split ``key=value`` strings from the command line, gathering every malformed one.

    Examples
    --------
    >>> parse_option_args(["time_scale = gear", "profile_harmonics=8"])
    {'time_scale': 'gear', 'profile_harmonics': '8'}
    """
    out, problems = {}, []
    for item in items:
        if not isinstance(item, str):
            problems.append(f"--option {shown(item)} is not of the form key=value")
            continue
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            problems.append(f"--option {shown(item)} is not of the form key=value")
        elif key in out:
            problems.append(f"--option {shown(key)} is given more than once")
        else:
            out[key] = value.strip()
    if problems:
        raise OptionError(problems)
    return out
