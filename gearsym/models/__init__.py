"""Model files: reading, validating and the built-in trains."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gearsym.models.loader import load_train_file, train_from_table
from gearsym.models.names import shown
from gearsym.models.options import OPTION_SPECS, Options, option_overrides
from gearsym.models.registry import builtin_models, resolve
from gearsym.models.train import Train


def load_train(name_or_path: str | Path, *, options: dict[str, Any] | None = None) -> Train:
    """Load a built-in model by name, or a model file by path, and validate it.

    Examples
    --------
    >>> train = load_train("neither_shaft")
    >>> [i.name for i in train.inertias]
    ['g1', 'g2']
    """
    return load_train_file(resolve(name_or_path), options=option_overrides(options) or None)


def load_spec(name_or_path: str | Path, *, options: dict[str, Any] | None = None):
    """Load any model file: a :class:`Train` (``kind = "train"``) or an ``OdeSpec`` (``kind = "ode"``).

    Only an ``ode`` file loads sympy (its expressions are checked by evaluating them); a train does not.
    """
    from gearsym.models.loader import read_model_file

    options = option_overrides(options)
    path = resolve(name_or_path)
    return spec_from_table(read_model_file(path), source=str(path), options=options)


def spec_from_table(data: dict[str, Any], *, source: str, options: dict[str, Any]):
    """:func:`load_spec` of a table already read (``options`` as :func:`option_overrides` returns them)."""
    if data.get("kind") == "ode":
        from gearsym.models.ode import ode_from_table

        check_ode_options(options, source=source)
        return ode_from_table(data, source=source)
    return train_from_table(data, source=source, options=options or None)


def check_ode_options(options: dict[str, Any], *, source: str) -> None:
    """An ``ode`` model takes no convention options: an :class:`OptionError` naming those given."""
    from gearsym.errors import OptionError

    if options:
        raise OptionError(f"an ode model has no convention options ({', '.join(map(shown, options))})", source=source)


__all__ = ["load_spec", "spec_from_table", "check_ode_options", "OPTION_SPECS", "Options", "Train", "builtin_models", "load_train", "resolve", "train_from_table"]
