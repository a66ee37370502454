"""Where gearsym's shipped files live (importable without sympy)."""

from __future__ import annotations

from pathlib import Path


def templates_dir() -> Path:
    """The ``templates/`` folder: ``gearsym/templates`` when installed, the checkout's ``templates/`` otherwise."""
    package = Path(__file__).resolve().parent
    installed = package / "templates"
    if (installed / "c").is_dir():
        return installed
    return package.parent / "templates"
