"""The built-in models: model files shipped inside the package."""

from __future__ import annotations

from pathlib import Path

from gearsym.errors import UnknownModelError

BUILTIN_DIR = Path(__file__).parent / "builtin"


def builtin_models() -> dict[str, Path]:
    """Map each built-in model name to its model file."""
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.toml"))}


def resolve(name_or_path: str | Path) -> Path:
    """Return the model file of a built-in name or of an existing path."""
    builtins = builtin_models()
    key = str(name_or_path)
    if key in builtins:
        return builtins[key]
    path = Path(key)
    if path.is_file():
        return path
    known = ", ".join(builtins)
    raise UnknownModelError(f"'{key}' is neither a built-in model ({known}) nor a model file")
