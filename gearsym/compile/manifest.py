"""The manifest beside each cached model: everything a run needs, without sympy.

A manifest (``<key>.manifest.json`` in the cache directory) records what the
derivation and code generation of one model produced: the state, parameter
and switching names, the default parameter values (dimensionless, as the
derivation computes them), the parameter domains as a
:class:`~gearsym.compile.domains.ParameterCheck`, whether the model is forced,
the model hash, the resolved convention options, and the generated C and
Python sources. With it, :func:`gearsym.build.load_system` builds a
:class:`~gearsym.compile.system.System` from the cached library without
deriving, generating or importing sympy.

Its key (:func:`manifest_key`) hashes what determines the generated code,
never the code itself: the model file's bytes (or, for a model built in
memory, its value), the resolved options and the form (physical or
dimensionless), the gearsym version and ABI version, and a fingerprint of
the generator (:func:`generator_fingerprint`: the templates, the sources of
the model loader, the derivation, the code generator and the build layer,
and the sympy and jinja2 versions). The compiled library has its own key, which
adds the compiler, its version, the flags and the platform
(:func:`gearsym.compile.cache.cache_key`).

A manifest is written atomically (temporary file, ``fsync``, rename), under
the key's lock, and carries the SHA-256 of its own body. It is read like
every cache file (:func:`~gearsym.compile.entries.read_entry`: a regular
file of at most :data:`MANIFEST_LIMIT` bytes, checked before a byte is
read). One that is unreadable, truncated, altered or of another schema is
ignored, with one line on stderr, and rebuilt; one that is not a regular
file, or too large, is moved aside first.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from gearsym._version import __version__
from gearsym.abi import ABI_VERSION
from gearsym.compile.cache import _KEY, _locked, resolve_lock_timeout, usable_cache_dir
from gearsym.compile.domains import ParameterCheck
from gearsym.compile.entries import BadEntry, heal, lock_path, read_entry, say
from gearsym.errors import CompileError

SCHEMA = 1
"""The manifest layout version; a manifest of another version is rebuilt."""
SUFFIX = ".manifest.json"
MANIFEST_LIMIT = 64 << 20
"""A manifest larger than this many bytes (64 MiB) is neither read nor written."""
KINDS = ("train", "ode")
_PACKAGE = Path(__file__).resolve().parents[1]
GENERATOR_SOURCES = ("models", "derive", "codegen", "build")
"""The subpackages whose source determines the generated code and the manifest (with the templates)."""


@dataclass(frozen=True)
class Manifest:
    """What one cached model is, as plain data.

    Attributes
    ----------
    key : str
        Its :func:`manifest_key`.
    kind : {"train", "ode"}
    name, title, model_hash : str
    state_names, param_names, switching_names : tuple of str
    defaults : dict
        The model file's parameter set in the model's parameters.
    check : ParameterCheck or None
        The parameter domains (``None``: none, as for a physical-units train).
    forced : bool
        Whether the model has a forcing period.
    dimensional : bool
        Physical units instead of the dimensionless form.
    options : dict
        The resolved convention options (empty for ``ode`` models).
    c_source, py_source : str
        The generated ``model.c`` and ``model.py``.
    source : str
        The model file it was made from (information only).
    scales : dict or None
        The physical size of one unit of the model's time (s), length (m) and force (N), from the derived
        nondimensionalisation at the model file's physical values; ``None`` without physical parameters.
    scales_missing : str
        Why there are no scales (empty when there are).
    rpm_of : str
        The member whose shaft speed ``scales["rpm"]`` gives in rpm per unit of ``omega`` (the model file's
        ``operating.rpm_of``); empty when the file names none.
    """

    key: str
    kind: str
    name: str
    title: str
    model_hash: str
    state_names: tuple[str, ...]
    param_names: tuple[str, ...]
    switching_names: tuple[str, ...]
    defaults: dict[str, float]
    check: ParameterCheck | None
    forced: bool
    dimensional: bool
    options: dict[str, Any]
    c_source: str = field(repr=False)
    py_source: str = field(repr=False)
    source: str = ""
    scales: dict[str, float] | None = None
    scales_missing: str = ""
    rpm_of: str = ""

    def __post_init__(self) -> None:
        problems = []
        if not _KEY.fullmatch(self.key):
            problems.append(f"a key of letters, digits, '_' and '-', not {self.key!r}")
        if self.kind not in KINDS:
            problems.append(f"a kind in {KINDS}, not {self.kind!r}")
        if set(self.defaults) != set(self.param_names):
            problems.append("a default value for each parameter and no other")
        for name in ("name", "title", "model_hash", "c_source", "py_source", "source", "rpm_of"):
            if not isinstance(getattr(self, name), str):
                problems.append(f"{name} as text")
        if problems:
            raise ValueError("a manifest needs " + "; ".join(problems))

    def as_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "key": self.key, "kind": self.kind, "name": self.name, "title": self.title,
                "model_hash": self.model_hash, "state_names": list(self.state_names),
                "param_names": list(self.param_names), "switching_names": list(self.switching_names),
                "defaults": {k: float(self.defaults[k]) for k in self.param_names},
                "check": None if self.check is None else self.check.as_dict(), "forced": bool(self.forced),
                "dimensional": bool(self.dimensional), "options": dict(self.options), "source": self.source,
                "gearsym_version": __version__, "abi_version": ABI_VERSION,
                "c_source": self.c_source, "py_source": self.py_source,
                "scales": None if self.scales is None else {k: float(v) for k, v in self.scales.items()},
                "scales_missing": self.scales_missing, "rpm_of": self.rpm_of}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Manifest":
        """The manifest :meth:`as_dict` wrote; ``ValueError``, ``KeyError`` or ``TypeError`` if malformed."""
        if data.get("schema") != SCHEMA:
            raise ValueError(f"schema {data.get('schema')!r}, not {SCHEMA}")
        names = {k: tuple(_texts(data[k])) for k in ("state_names", "param_names", "switching_names")}
        raw = dict(data["defaults"])
        if set(raw) != set(names["param_names"]):
            raise ValueError("the defaults are not one value per parameter")
        defaults = {k: float(raw[k]) for k in names["param_names"]}  # in parameter order (the JSON is sorted)
        check = None if data["check"] is None else ParameterCheck.from_dict(data["check"])
        if not isinstance(data["forced"], bool) or not isinstance(data["dimensional"], bool):
            raise TypeError("forced and dimensional must be true or false")
        return cls(str(data["key"]), str(data["kind"]), data["name"], data["title"], data["model_hash"],
                   names["state_names"], names["param_names"], names["switching_names"], defaults, check,
                   data["forced"], data["dimensional"], dict(data["options"]), data["c_source"], data["py_source"],
                   data.get("source", ""),
                   None if data.get("scales") is None else {k: float(v) for k, v in dict(data["scales"]).items()},
                   str(data.get("scales_missing", "")), str(data.get("rpm_of", "")))


def _texts(values: Any) -> list[str]:
    if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
        raise TypeError("names must be a list of strings")
    return values


def installed_version(distribution: str) -> str:
    """The version of an installed distribution, as ``importlib.metadata.version`` reads it; ``"absent"`` if none.

    The first ``<name>-<version>.dist-info`` or ``.egg-info`` on ``sys.path`` whose name matches (normalised as
    importlib.metadata normalises it), and the ``Version`` field of its ``METADATA`` (or ``PKG-INFO``). Read
    directly because importing ``importlib.metadata`` (with the email package it parses metadata with) costs
    some 20 ms of every command's start, where this takes a fraction of a millisecond.
    """
    wanted = _normalised(distribution)
    for entry in sys.path:
        try:
            children = os.listdir(entry or ".")
        except OSError:   # not a directory (a zip file, a missing entry)
            continue
        for child in children:
            low = child.lower()
            if low.endswith((".dist-info", ".egg-info")) and _normalised(low.rpartition(".")[0].partition("-")[0]) \
                    == wanted:
                return _metadata_version(Path(entry or ".") / child)
    return "absent"


def _normalised(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower().replace("-", "_")


def _metadata_version(info: Path) -> str:
    """The ``Version`` field of the metadata in ``info`` (a ``.dist-info`` or ``.egg-info`` directory or file)."""
    for candidate in (info / "METADATA", info / "PKG-INFO", info):
        try:
            text = candidate.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        if not text:
            continue
        for line in text.splitlines():
            if not line.strip():
                break   # the end of the headers
            field, sep, value = line.partition(":")
            if sep and field.lower() == "version":
                return value.strip()
        return "absent"
    return "absent"


@lru_cache(maxsize=None)
def generator_fingerprint() -> str:
    """SHA-256 of everything besides the model file that determines the generated code.

    The template files, the Python sources of ``gearsym/models``,
    ``gearsym/derive``, ``gearsym/codegen`` and ``gearsym/build``, and the
    versions of sympy and jinja2 (read from the installed metadata, so
    neither is imported).
    Computed once per process; reading about fifty small files takes a
    millisecond or two.
    """
    from gearsym.paths import templates_dir

    h = hashlib.sha256()
    roots = [("templates", templates_dir())] + [(name, _PACKAGE / name) for name in GENERATOR_SOURCES]
    for label, root in roots:
        for relative in _source_files(root, suffix="" if label == "templates" else ".py"):
            h.update(f"{label}/{relative}\0".encode())
            h.update(hashlib.sha256((root / relative).read_bytes()).digest())
    h.update(f"sympy {installed_version('sympy')}\0jinja2 {installed_version('jinja2')}".encode())
    return h.hexdigest()


def _source_files(root: Path, *, suffix: str) -> list[str]:
    """The files under ``root`` whose names end in ``suffix``, outside ``__pycache__``, as sorted relative paths.

    What ``sorted(root.rglob("*" + suffix))`` lists (files only, symbolic links to directories not followed,
    in the order of their parts), in a tenth of its time.
    """
    if "__pycache__" in root.parts:
        return []
    found = []
    for here, folders, files in os.walk(root):
        folders[:] = sorted(f for f in folders if f != "__pycache__")
        base = Path(here).relative_to(root).parts
        found += [(*base, name) for name in folders + files
                  if name.endswith(suffix) and os.path.isfile(os.path.join(here, name))]
    return ["/".join(parts) for parts in sorted(found)]


ORIGINS = ("file", "train", "ode")
"""What a manifest key's identity bytes are: a model file's bytes, or an in-memory Train's or OdeSpec's value."""


def manifest_key(identity: bytes, *, options: Mapping[str, Any], dimensional: bool, origin: str = "file") -> str:
    """The 32-hex-digit key of a model's manifest.

    Parameters
    ----------
    identity : bytes
        The model file as read (``origin="file"``), or the value of a model
        held in memory (``"train"``, ``"ode"``:
        :func:`gearsym.build.manifests.value_identity`).
    options : mapping
        The resolved convention options (empty for ``ode`` models).
    dimensional : bool
        The physical form instead of the dimensionless one.
    origin : {"file", "train", "ode"}
        Which of the three ``identity`` is, so that they never share a key.
    """
    if origin not in ORIGINS:
        raise ValueError(f"origin must be one of {ORIGINS}, not {origin!r}")
    parts = [origin, hashlib.sha256(identity).hexdigest(), json.dumps(dict(options), sort_keys=True, default=str),
             "dimensional" if dimensional else "dimensionless", __version__, str(ABI_VERSION), str(SCHEMA),
             generator_fingerprint()]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:32]


def manifest_path(key: str, directory: Path | None = None) -> Path:
    """Where the manifest of ``key`` lives (in the usable cache directory)."""
    return usable_cache_dir(directory) / f"{key}{SUFFIX}"


def _body_digest(body: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def manifest_text(manifest: Manifest) -> str:
    """The manifest as JSON text, with the SHA-256 of its body."""
    body = manifest.as_dict()
    return json.dumps({"sha256": _body_digest(body), "manifest": body}, sort_keys=True) + "\n"


def _parse(text: str, key: str) -> tuple[Manifest | None, str | None]:
    """``(manifest, None)``, or ``(None, why it cannot be used)``."""
    try:
        outer = json.loads(text)
        body = outer["manifest"]
        recorded = outer["sha256"]
    except (ValueError, KeyError, TypeError):
        return None, "is not a readable manifest (truncated or altered)"
    if not isinstance(body, dict) or recorded != _body_digest(body):
        return None, "does not match its recorded SHA-256"
    if body.get("schema") != SCHEMA:
        return None, f"has schema {body.get('schema')!r}, not {SCHEMA}"
    if body.get("key") != key:
        return None, f"is filed under {key} but holds the key {body.get('key')!r}"
    try:
        return Manifest.from_dict(body), None
    except (ValueError, KeyError, TypeError) as exc:
        return None, f"is malformed ({exc})"


def _load(path: Path, key: str) -> tuple[Manifest | None, str | None, list[tuple[Path, str]]]:
    """``(manifest, why it cannot be used, its damage)``: ``(None, None, [])`` when there is none."""
    try:
        data = read_entry(path, limit=MANIFEST_LIMIT)  # it carries code (the Python backend's source): checked first
    except FileNotFoundError:
        return None, None, []
    except BadEntry as bad:
        return None, bad.reason, [(path, bad.reason)] if bad.damaged else []
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return None, "is not a readable manifest (not UTF-8 text)", []
    manifest, problem = _parse(text, key)
    return manifest, problem, []


def read_manifest(key: str, *, directory: Path | None = None, quiet: bool = False) -> Manifest | None:
    """The cached manifest of ``key``, or ``None`` if there is none or it cannot be used (saying why unless ``quiet``).

    It is read like every cache file (:func:`~gearsym.compile.entries.read_entry`): a regular file of
    this user, at most :data:`MANIFEST_LIMIT` bytes, checked before it is read.
    """
    path = manifest_path(key, directory)
    manifest, problem, _ = _load(path, key)
    if problem is not None and not quiet:
        say(f"the cached manifest {path} {problem}; rebuilding it")
    return manifest


def write_manifest(manifest: Manifest, *, directory: Path | None = None) -> Path:
    """Write ``manifest`` into the cache atomically; return its path.

    Raises
    ------
    CompileError
        The cache directory cannot be written.
    """
    path = manifest_path(manifest.key, directory)
    data = manifest_text(manifest).encode("utf-8")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{manifest.key}.", suffix=".json", dir=path.parent)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise CompileError(f"cannot write the manifest into the cache directory {path.parent} "
                           f"({exc.strerror or exc})") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


def cached_manifest(key: str, make: Callable[[], Manifest], *, directory: Path | None = None,
                    lock_timeout: float | None = None) -> tuple[Manifest, bool]:
    """The manifest of ``key``, made by ``make()`` and cached if there is none; and whether ``make`` ran.

    ``make`` runs under the key's lock, so parallel processes asking for the
    same model derive it once; the others wait and read the result.
    """
    path = manifest_path(key, directory)
    found, _, _ = _load(path, key)
    if found is not None:
        return found, False
    root = usable_cache_dir(directory)
    with _locked(lock_path(root, f"{key}.manifest.lock", key), resolve_lock_timeout(lock_timeout)):
        found, problem, damaged = _load(path, key)  # another process may have made it meanwhile
        if found is not None:
            return found, False
        if problem is not None:
            heal("cached manifest", path, problem, damaged, key)
        manifest = make()
        if manifest.key != key:
            raise ValueError(f"the manifest made for {key} holds the key {manifest.key}")
        size = len(manifest_text(manifest).encode("utf-8"))
        if size > MANIFEST_LIMIT:
            say(f"the manifest of {manifest.name} is {size} bytes, more than the cache's limit of {MANIFEST_LIMIT}; "
                "it is not cached, so the model is derived again next time")
        else:
            write_manifest(manifest, directory=directory)
    return manifest, True
