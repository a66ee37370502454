"""Render a derived model into source files through the jinja2 templates.

``generate(model)`` returns a :class:`CodeBundle` (file name to text).
``write_bundle`` writes it, with the ABI header its ``model.c`` includes
(rendered from :mod:`gearsym.abi`); ``check_generated`` regenerates into a
temporary directory and lists the files that differ from the committed ones.
"""

from __future__ import annotations

import html
import json
import re
import tempfile
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import jinja2
import sympy as sp

from gearsym._version import __version__
from gearsym.abi import ABI_VERSION, HEADER_NAME, c_header
from gearsym.codegen.kernel import HARMONIC_TABLE, NOTE_LIMIT, Kernel, build_kernel
from gearsym.codegen.printers import c_code, py_code
from gearsym.errors import SettingsError, printable
from gearsym.paths import templates_dir


@dataclass(frozen=True)
class CodeBundle:
    """Generated sources of one model: ``files`` maps a file name to its text."""

    name: str
    model_hash: str
    files: dict[str, str]
    kernel: Kernel

    @property
    def c_source(self) -> str:
        return self.files["model.c"]

    @property
    def py_source(self) -> str:
        return self.files["model.py"]


def markdown_text(text: str) -> str:
    """``text`` as literal Markdown: no markup, no HTML, no control characters.

    Model titles reach the generated README only through this filter (and
    never reach generated code at all).
    """
    text = "".join(c if c.isprintable() else " " for c in str(text))
    text = re.sub(r"([\\`*_{}\[\]()#+\-.!|~$])", r"\\\1", text)   # Markdown's punctuation, and $ (math)
    return html.escape(text, quote=False)   # &, < and > as entities: no HTML


def fence(text: str) -> str:
    """A Markdown code fence longer than any run of backticks inside ``text``."""
    longest = max((len(run) for run in re.findall(r"`+", str(text))), default=0)
    return "`" * max(3, longest + 1)


def c_comment(text: str) -> str:
    """``text`` safe inside a C block comment: one line, no comment delimiters."""
    text = " ".join(str(text).split())
    return text.replace("*/", "* /").replace("/*", "/ *")


_LANE_ARRAYS = {"y": "_Y", "p": "_P", "ex": "_EX", "side": "_S", "f": "_F"}
_LANE_ENTRY = re.compile(r"(?<![A-Za-z0-9_])_(y|p|ex|side|f)\[(\d+)\]")


def lane_code(text: str) -> str:
    """C code of one lane of the lane functions (``gs_field_lanes``): each entry ``_y[i]``, ``_p[i]``, ``_ex[i]``,
    ``_side[i]`` or ``_f[i]`` of the scalar functions' arrays read as lane ``_l``'s entry of the structure of
    arrays (``_Y[i * GS_LW + _l]`` ...); nothing else changes.

    Examples
    --------
    >>> lane_code("_side[1] < 0 ? x_p[2] + _p[10] : _ex[0]")
    '_S[1 * GS_LW + _l] < 0 ? x_p[2] + _P[10 * GS_LW + _l] : _EX[0 * GS_LW + _l]'
    """
    return _LANE_ENTRY.sub(lambda m: f"{_LANE_ARRAYS[m[1]]}[{m[2]} * GS_LW + _l]", str(text))


_LANE_VECTOR = re.compile(r"(?<![A-Za-z0-9_])_(y|p|ex|f)\[(\d+)\]")
_NOT_VECTOR = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\s*\(|[?<>!&|]|(?<![A-Za-z0-9_])_side\[")


def lane_vector_code(text: str) -> str:
    """C code of the vector lane functions: ``_y[i]`` (``_p``, ``_ex``, ``_f``) read as the vector of lanes ``_c``
    and ``_c + 1``, ``gs_lload(_Y + i * GS_LW + _c)``.

    Examples
    --------
    >>> lane_vector_code("-_ex[1] + x_m*_p[2]")
    '-gs_lload(_EX + 1 * GS_LW + _c) + x_m*gs_lload(_P + 2 * GS_LW + _c)'
    """
    return _LANE_VECTOR.sub(lambda m: f"gs_lload({_LANE_ARRAYS[m[1]]} + {m[2]} * GS_LW + _c)", str(text))


def lanes_vectorise(context: dict) -> bool:
    """Whether a model's lane functions can be written on vectors: its field's and rates' statements are plain
    arithmetic of names and numbers (no call, no comparison or condition, no side read in a statement; the
    mesh laws' sides are selected apart from them)."""
    codes = [c for _, c in context["law_statements"] + context["shared"] + context["switching"]
             + context["switching_grad"]] + context["rhs_out"] + context["switching_out"] + context["switching_rates"]
    return not any(_NOT_VECTOR.search(str(c)) for c in codes)


def py_comment(text: str) -> str:
    """``text`` safe after ``#``: one line."""
    return " ".join(str(text).split())


def _environment(directory: Path | None = None) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(directory or templates_dir())),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["markdown_text"] = markdown_text
    env.filters["fence"] = fence
    env.filters["c_comment"] = c_comment
    env.filters["py_comment"] = py_comment
    env.filters["lane"] = lane_code
    env.filters["lane_vector"] = lane_vector_code
    return env


def _context(k: Kernel, printer) -> dict:
    def stmts(items):
        return [(name, printer(expr)) for name, expr in items]

    return {
        "code": printer,
        "prepare": stmts(k.prepare),
        "excite_angles": stmts(k.excite_angles),
        "excite": stmts(k.excite),
        "excite_out": [printer(e) for e in k.excite_out],
        "law_statements": stmts(k.law_statements),
        "shared": stmts(k.shared),
        "rhs_out": [printer(e) for e in k.rhs_out],
        "jac_only": stmts(k.jac_only),
        "jac_out": [(r, c, printer(e)) for r, c, e in k.jac_out],
        "chunks": [
            {"index": ch.index, "statements": stmts(ch.statements),
             "outputs": [(r, c, printer(e)) for r, c, e in ch.outputs]}
            for ch in k.chunks
        ],
        "switching": stmts(k.switching),
        "switching_out": [printer(e) for e in k.switching_out],
        "switching_grad": stmts(k.switching_grad),
        "switching_dy": [(i, j, printer(e)) for i, j, e in k.switching_dy],
        "switching_dt": [printer(e) for e in k.switching_dt],
        "switching_rates": [_rate(k, i, printer) for i in range(len(k.switching_dt))],
        "period": printer(k.period) if k.period is not None else "0.0",
        "ratios": [printer(r) for r in k.ratios],
        "events": [(printer(r), printer(o)) for r, o in k.events],
        "mesh_statements": stmts(k.mesh_statements),
        "mesh_out": [(printer(f), printer(d)) for f, d in k.mesh_out],
        "static_statements": stmts(k.static_statements),
        "static_out": [printer(e) for e in k.static_out],
    }


def _rate(k, i: int, printer) -> str:
    """The rate of surface ``i`` along a field ``_f``: ``dh/dt + sum_j dh/dy_j _f[j]``, the nonzero terms in order."""
    code = "" if k.switching_dt[i] == 0 else printer(k.switching_dt[i])
    for row, j, e in k.switching_dy:
        if row != i:
            continue
        if e == -1:
            code += f" - _f[{j}]" if code else f"-_f[{j}]"
        else:
            term = f"_f[{j}]" if e == 1 else f"({printer(e)})*_f[{j}]"
            code += f" + {term}" if code else term
    return code or "0.0"


def _notes(model) -> dict[str, tuple[str, ...]]:
    """What each generated function computes, in the derived equations' own text (never model-file text)."""
    eq = model.equations
    field, excite = [], []
    if hasattr(model, "second_order"):  # a gear train: the displayed second-order equations
        from gearsym.derive.display import _equation_rows, _law_lines

        mark = "_ddot" if model.dimensional else "''"
        k = 0
        for c, rhs in _equation_rows(model):
            field += [f"dy[{k}] = {c.symbol}' = {c.rate}", f"dy[{k + 1}] = {c.symbol}{mark} = {rhs}"]
            k += 2
        field += [f"{lhs} = {rhs}" for lhs, rhs in _law_lines(model, latex=False)]
        tvar = eq.time
        for e in eq.excitations:
            if e.kind == "profile_coefficient":
                continue
            text = str(e.definition)
            excite.append(f"{e.symbol}({tvar}) = {text}" if len(text) <= NOTE_LIMIT
                          else f"{e.symbol}({tvar}): {e.text} ({len(text)} characters: gearsym derive {model.name} "
                               "--format json)")
    else:
        rhs = getattr(model, "source_rhs", ()) or eq.rhs
        field = [f"dy[{i}] = {s}' = {f}" for i, (s, f) in enumerate(zip(eq.states, rhs))]
    switching = [f"{s.name} = {s.expr}" for s in model.switching]
    return {"field": tuple(field), "excite": tuple(excite), "switching": tuple(switching)}


def generate(model, *, chunk_ops: int = 4000, template_dir: Path | None = None) -> CodeBundle:
    """Generate the C and Python sources and the README of a derived model: the code generation stage.

    ``model`` is a :class:`~gearsym.derive.pipeline.DerivedModel` (or any
    object with ``name``, ``model_hash``, ``equations``, ``switching``,
    ``period`` and ``text()``; ``code_rhs``, when present, is the form of
    ``F`` to print), or a built-in name or model file to derive first. A
    derived gear train is generated under its derivation's time budget
    (stage "generating code"). Compiling is the build layer's
    (:func:`gearsym.load_system`).

    Examples
    --------
    >>> from gearsym.derive.pipeline import derive
    >>> bundle = generate(derive("kahraman_sdof"))
    >>> sorted(bundle.files)
    ['README.md', 'model.c', 'model.py']
    """
    if isinstance(model, (str, Path)):
        from gearsym.derive.pipeline import derive

        model = derive(model)
    if not all(hasattr(model, a) for a in ("name", "model_hash", "equations", "switching", "period")):
        raise SettingsError(f"generate needs a derived model (gearsym.derive(...)) or a model name, not {model!r}")
    if isinstance(chunk_ops, bool) or not isinstance(chunk_ops, int) or chunk_ops < 1:
        raise SettingsError(f"chunk_ops must be a whole number >= 1, not {chunk_ops!r}")
    if template_dir is not None and (not isinstance(template_dir, (str, Path)) or not Path(template_dir).is_dir()):
        raise SettingsError(f"template_dir must be a folder of templates, not {printable(repr(template_dir))[:80]}")
    stage = getattr(model, "tracked_stage", None)
    with stage("generating code") if stage is not None else nullcontext():
        return _render(model, chunk_ops, template_dir)


def _render(model, chunk_ops: int, template_dir: Path | None) -> CodeBundle:
    switching = [(s.name, s.expr) for s in model.switching]
    meshes = static = None
    if model.equations.laws and hasattr(model, "reduced"):   # a gear train: its mesh quantities, with the equations
        from gearsym.derive.mesh_forces import mesh_quantities, static_system

        meshes = mesh_quantities(model)
        static = static_system(model, [q.force for q in meshes])
    kernel = build_kernel(model.name, model.model_hash, model.equations, switching, model.period,
                          chunk_ops=chunk_ops, rhs=getattr(model, "code_rhs", None), notes=_notes(model),
                          meshes=meshes, static=static)
    env = _environment(template_dir)
    header = {"title": model.title, "gearsym": __version__, "sympy": sp.__version__, "abi": ABI_VERSION}
    names = json.dumps({"state": list(kernel.state_names), "param": list(kernel.param_names),
                        "derived": list(kernel.derived_names), "switching": list(kernel.switching_names),
                        "mesh": [law.name for law in kernel.laws], "ratios": [str(r) for r in kernel.ratios]})
    c_context = _context(kernel, c_code)
    files = {
        "model.c": env.get_template("c/model.c.j2").render(
            k=kernel, header=header, names_json=names.replace('"', '\\"'), harmonic_table=HARMONIC_TABLE,
            lane_vector=lanes_vectorise(c_context), **c_context),
        "model.py": env.get_template("python/model.py.j2").render(k=kernel, header=header, **_context(kernel, py_code)),
        "README.md": env.get_template("md/README.md.j2").render(k=kernel, header=header,
                                                                equations_text=model.text()),
    }
    return CodeBundle(model.name, model.model_hash, files, kernel)


def write_bundle(bundle: CodeBundle, out: Path) -> list[Path]:
    """Write the bundle into ``out/<model>/`` atomically (:mod:`gearsym.io.atomic`), and beside it the ABI header
    ``out/gearsym_model.h`` that its ``model.c`` includes (rendered from :mod:`gearsym.abi`); return the paths
    written."""
    from gearsym.errors import OutputError
    from gearsym.io.atomic import write_files

    folder = Path(out) / bundle.name
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create {folder}: {err.strerror or err}") from err
    files = {folder / name: text for name, text in sorted(bundle.files.items())}
    files[Path(out) / HEADER_NAME] = c_header()
    return write_files(files)


HEADER = re.compile(r"Generated by gearsym (\S+) with sympy (\S+)")


def committed_sympy_versions(bundles: list[CodeBundle], out: Path) -> dict[str, str]:
    """The sympy version named in the header of each committed ``model.c`` (missing files are left out)."""
    found = {}
    for bundle in bundles:
        path = Path(out) / bundle.name / "model.c"
        if path.is_file():
            match = HEADER.search(path.read_text(encoding="utf-8")[:2000])
            if match:
                found[str(path)] = match.group(2)
    return found


def check_generated(bundles: list[CodeBundle], out: Path) -> list[str]:
    """Regenerate into a temporary directory; return the committed files that are stale or missing.

    Raises
    ------
    GeneratorVersionError
        The committed files were generated with another sympy version than
        the one running: their text is not comparable (the message says
        which version to install).
    """
    from gearsym.errors import GeneratorVersionError

    other = {path: v for path, v in committed_sympy_versions(bundles, out).items() if v != sp.__version__}
    if other:
        versions = sorted(set(other.values()))
        raise GeneratorVersionError(
            f"the committed code in {out} was generated with sympy {', '.join(versions)}, but this is sympy "
            f"{sp.__version__}; generated text depends on the sympy version, so compare with that version "
            f"(pip install 'sympy=={versions[0]}', the version the test extra pins) or regenerate and "
            "commit the result")
    stale = []
    with tempfile.TemporaryDirectory(prefix="gearsym-check-") as tmp:
        for bundle in bundles:
            for fresh in write_bundle(bundle, Path(tmp)):
                committed = Path(out) / fresh.relative_to(tmp)
                if str(committed) in stale:
                    continue
                if not committed.is_file() or committed.read_text(encoding="utf-8") != fresh.read_text(encoding="utf-8"):
                    stale.append(str(committed))
    return stale
