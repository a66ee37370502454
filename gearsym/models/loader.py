"""Load a model file (TOML) into a validated :class:`~gearsym.models.train.Train`.

The whole file is checked before anything is built, and every problem is
reported at once in a :class:`~gearsym.errors.ModelFileError`: unknown keys,
dangling names, a disconnected or looped train, non-positive inertias and
stiffnesses, names that are not identifiers, and options that do not fit.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

from gearsym.errors import ModelFileError, OptionError
from gearsym.models.elements import MAX_HARMONIC_ORDER, read_drive, read_inertia, read_loads, read_mesh, read_shaft
from gearsym.models.kinematics import analyse, frequency_ratios, mesh_frequency
from gearsym.models.names import shown
from gearsym.models.options import Options
from gearsym.models.planetary import phase_meshes, read_planetary
from gearsym.models.quantities import check_symbols, length_symbols
from gearsym.models.schema import Problems, Reader
from gearsym.models.train import Planetary, Train

TOP_KEYS = {"kind", "name", "title", "options", "names", "inertias", "shafts", "meshes", "planetary",
            "drive", "load", "operating"}


MAX_FILE_BYTES = 1_048_576
"""Largest model file read (1 MiB; the built-in models are about 1 kB)."""
MAX_NESTING = 16
"""Deepest nesting of tables and arrays in a model file (the built-in models use 5)."""


def read_model_file(path: str | Path) -> dict[str, Any]:
    """Read a TOML model file, turning every way it can be unreadable into one clear error.

    The file must be at most :data:`MAX_FILE_BYTES` of UTF-8 text (a leading
    byte-order mark is allowed), valid TOML, and nested at most
    :data:`MAX_NESTING` deep.
    """
    path = Path(path)
    return parse_model_bytes(read_model_bytes(path), source=str(path))


def read_model_bytes(path: str | Path) -> bytes:
    """The bytes of a model file, at most :data:`MAX_FILE_BYTES` of them (else a :class:`ModelFileError`)."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ModelFileError(f"cannot read the file ({err.strerror or err})", source=str(path)) from None
    if len(raw) > MAX_FILE_BYTES:
        raise ModelFileError(f"is larger than {MAX_FILE_BYTES} bytes; a model file is at most 1 MiB",
                             source=str(path))
    return raw


def parse_model_bytes(raw: bytes, *, source: str) -> dict[str, Any]:
    """The table of a model file's bytes, checked as :func:`read_model_file` checks a file."""
    path = source
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        raise ModelFileError(f"is not UTF-8 text (byte 0x{raw[err.start]:02x} on line {line}); "
                             "save it as UTF-8", source=str(path)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ModelFileError(f"not valid TOML: {err}", source=str(path)) from None
    except RecursionError:
        raise ModelFileError(f"is nested too deeply (at most {MAX_NESTING} levels of tables and arrays)",
                             source=str(path)) from None
    except ValueError:  # an integer literal with thousands of digits
        raise ModelFileError("not valid TOML: a number literal is too long to read", source=str(path)) from None
    if nesting_depth(data) > MAX_NESTING:
        raise ModelFileError(f"is nested more than {MAX_NESTING} levels deep (tables and arrays)",
                             source=str(path))
    return data


def nesting_depth(value: Any) -> int:
    """How deep tables and arrays nest in ``value`` (a scalar is 0), without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, depth = stack.pop()
        children = item.values() if isinstance(item, dict) else item if isinstance(item, list) else None
        if children is None:
            continue
        deepest = max(deepest, depth)
        if depth <= MAX_NESTING:
            stack.extend((child, depth + 1) for child in children)
    return deepest


def train_from_table(data: dict[str, Any], *, source: str = "", options: dict[str, Any] | None = None) -> Train:
    """Validate a parsed model table and build the :class:`Train`.

    ``options`` override the file's ``[options]`` (as ``--option`` does).
    """
    problems = Problems()
    top = Reader(data, "", problems, TOP_KEYS)
    kind = top.text("kind", required=False) or "train"
    if kind != "train":
        hint = " (an ode model: use gearsym.derive or gearsym.load_model)" if kind == "ode" else ""
        problems.add("kind", f"{shown(kind)} is not a gear train{hint}; model kinds: train, ode")
        raise ModelFileError(problems.items, source=source)
    name = top.name("name") or "unnamed"
    title = top.title() or name

    opts = _options(top, options or {}, problems)
    inertia_tables = top.tables("inertias", required=not top.has("planetary"))
    shaft_tables, mesh_tables = top.tables("shafts"), top.tables("meshes")
    inertias = [read_inertia(n, e, problems) for n, e in inertia_tables]
    shafts = [read_shaft(n, e, problems) for n, e in shaft_tables]
    meshes = [read_mesh(n, e, problems) for n, e in mesh_tables]
    blocks, block_names, unbuilt = _planetaries(top, inertias, meshes, shafts, problems)
    drive = read_drive(top.sub("drive", {"inertia", "torque", "power", "fluctuation"}), problems)
    loads = read_loads(top, drive, problems)
    operating = top.sub("operating", {"mesh_frequency", "rpm_of"})
    mesh_frequency = rpm_of = None
    if operating is None:
        problems.add("operating", "is required (a table with mesh_frequency)")
    else:
        mesh_frequency = operating.quantity("mesh_frequency", "omega_m", sign="positive")
        rpm_of = operating.text("rpm_of", required=False)
    names = _renames(top, problems)

    inertias = [i for i in inertias if i is not None]
    shafts = [s for s in shafts if s is not None]
    meshes = [m for m in meshes if m is not None]
    # The topology is checked on the names as written, so that a bad value
    # elsewhere in an element does not also report it as missing.
    raw = [("shafts", n, [e.get("a"), e.get("b")]) for n, e in shaft_tables if isinstance(e, dict)]
    raw += [("meshes", n, [e.get("a"), e.get("b")]) for n, e in mesh_tables if isinstance(e, dict)]
    raw += [("planetary", m.name, list(m.members)) for b in blocks for m in meshes if m.block == b.name]
    load_names = [ld.inertia for ld in loads or ()]
    names_written = [n for n, _ in inertia_tables] + block_names
    # an inertia whose own name is refused (told once, at its table) is no missing inertia where it is used
    written = data.get("inertias")
    refused = (set(written) if isinstance(written, dict) else set()) - {n for n, _ in inertia_tables}
    connected = _check_topology(names_written, raw, drive.inertia if drive else None, load_names,
                                blocks, problems, unbuilt | refused)
    kin, rpm_ratio = None, None
    if rpm_of is not None and rpm_of in fixed_members(blocks):
        problems.add("operating.rpm_of", f"{shown(rpm_of)} is the fixed member of the planetary set "
                                         f"{shown(fixed_members(blocks)[rpm_of])}: it does not turn, so it has no "
                                         f"shaft speed (name a member that turns: {', '.join(names_written)})")
    elif rpm_of is not None and rpm_of not in names_written and rpm_of not in unbuilt:
        # (a member of a planetary block that could not be built is not known yet: its block's problems are said)
        known = ", ".join(names_written) or "none known yet, the planetary block has problems"
        problems.add("operating.rpm_of", f"{shown(rpm_of)} is not an inertia of this train (the member whose shaft "
                                         f"speed the rpm are of; inertias: {known})")
    if connected and not problems:
        kin = analyse(names_written, shafts, meshes, drive.inertia, problems, tuple(blocks))
    if kin is not None:
        rank = {n: k for k, n in enumerate(kin.order)}
        meshes = sorted(meshes, key=lambda m: min(rank[x] for x in m.members))
        for k, b in enumerate(blocks):
            blocks[k], meshes = phase_meshes(b, meshes, kin.speeds)
        _check_orientation(meshes, rank, kin.on_loop, problems)
        _check_turning(load_names, kin.speeds, problems)
        meshes = frequency_ratios(meshes, kin.speeds, tuple(blocks), problems, kin.exact)
        rpm_ratio = _rpm_ratio(rpm_of, names_written, meshes, kin.speeds, tuple(blocks), problems)
        meshes = meshes[:1] + [length_symbols(m, meshes[0].family) for m in meshes[1:]]
        if opts is not None and drive is not None:
            _check_option_fit(opts, drive, meshes, top, problems)
    check_symbols(inertias, shafts, meshes, drive, loads, mesh_frequency, problems)
    if problems:
        only_options = problems.options == len(problems.items) and not problems.dropped
        raise (OptionError if only_options else ModelFileError)(problems.items, source=source)

    def upstream(*ends) -> int:
        return min(rank[e] for e in ends if e is not None)

    train = Train(
        name=name,
        title=title,
        inertias=tuple(sorted(inertias, key=lambda i: rank[i.name])),
        shafts=tuple(sorted(shafts, key=lambda s: upstream(s.a, s.b))),
        meshes=tuple(meshes),
        drive=drive,
        loads=tuple(loads),
        mesh_frequency=mesh_frequency,
        options=opts,
        names=names,
        source=source,
        loops=kin.loops,
        planetaries=tuple(blocks),
        rpm_of=rpm_of or "",
        rpm_ratio=rpm_ratio,
    )
    return _with_hash(train, data, opts)


def load_train_file(path: str | Path, *, options: dict[str, Any] | None = None) -> Train:
    """Read and validate one model file."""
    return train_from_table(read_model_file(path), source=str(path), options=options)


def fixed_members(blocks) -> dict[str, str]:
    """The fixed members of the planetary sets as the file names them (``ring``, ``stage2_ring``), each with its
    set's name."""
    return {f"{b.name + '_' if b.name != 'planetary' else ''}{b.held}": b.name for b in blocks if b.support is None}


def _rpm_ratio(member: str | None, names: list[str], meshes, speeds, planetaries, problems: Problems) -> float | None:
    """``operating.rpm_of``: the member's shaft speed per unit of the first mesh's frequency (rad/s per rad/s),
    from the rigid rotation and the first mesh's teeth; ``None`` when not asked (or on a problem, added)."""
    if member is None or member not in names:
        return None
    per_drive = mesh_frequency(meshes[0], speeds, planetaries)
    if per_drive is None:
        problems.add("operating.rpm_of", f"the speed of {shown(member)} follows from the mesh frequency through "
                                         f"the teeth of the first mesh {shown(meshes[0].name)}: give its teeth_a "
                                         "or teeth_b")
        return None
    if not speeds.get(member):
        problems.add("operating.rpm_of", f"{shown(member)} does not turn in the rigid rotation; name a member "
                                         "that turns")
        return None
    return abs(speeds[member]) / per_drive


# ---------------------------------------------------------------- elements

def _options(top: Reader, overrides: dict[str, Any], problems: Problems) -> Options | None:
    file_opts = top.table.get("options", {})
    if not isinstance(file_opts, dict):
        problems.add("options", "must be a table")
        file_opts = {}
    try:
        opts = Options().updated(file_opts, where="options:")
        return opts.updated(overrides, where="--option")
    except OptionError as err:
        for p in err.problems:
            problems.add("", p)
        problems.options += len(err.problems)
        return None


def _planetaries(top: Reader, inertias, meshes, shafts, problems: Problems):
    """Expand every ``[[planetary]]`` block into the lists of elements.

    Returns the blocks, their inertias' names and the names a block with a
    problem would have made (so that nothing else reports them missing).
    """
    blocks, block_names, unbuilt = [], [], set()
    for k, entry in enumerate(top.array("planetary")):
        unnamed = any(b.name == "planetary" for b in blocks)
        got = read_planetary(k, entry, problems, unnamed)
        if got is None:
            name = entry.get("name") if isinstance(entry, dict) else None
            pre = f"{name}_" if isinstance(name, str) else ""
            unbuilt |= {pre + n for n in ("sun", "ring", "carrier")} | {f"{pre}p{j}" for j in range(1, 65)}
            unbuilt.add("")     # a block was meant: the train has meshes
            continue
        block, members, block_meshes, block_shafts = got
        inertias += members
        block_names += [i.name for i in members]
        meshes += block_meshes
        shafts += block_shafts
        blocks.append(block)
    return blocks, block_names, unbuilt


def _renames(top: Reader, problems: Problems) -> tuple[tuple[str, str], ...]:
    raw = top.table.get("names", {})
    if not isinstance(raw, dict):
        problems.add("names", "must be a table of default-group-name = new-name")
        return ()
    r = Reader(raw, "names", problems, set(raw))
    out = []
    for key in raw:
        new = r.name(key)
        if new is not None:
            out.append((key, new))
    targets = [n for _, n in out]
    for dup in sorted({n for n in targets if targets.count(n) > 1}):
        problems.add("names", f"{dup!r} is given to more than one group")
    return tuple(out)


# ---------------------------------------------------------------- whole-train checks

def _check_topology(names, elements, drive, loads, blocks, problems: Problems, unbuilt=frozenset()) -> bool:
    """Check the names as written: duplicates, dangling ends, the drive and loads; ``True`` when all are known.

    ``elements`` are ``(kind, name, ends)``; an end ``None`` of a shaft is a support (ground).
    """
    every = names + [el[1] for el in elements]   # a planetary block's meshes too: [meshes.sp1] beside its sp1
    every += [n for n in (b.support for b in blocks) if n]
    for dup in sorted({n for n in every if every.count(n) > 1}):
        problems.add("", f"the name {dup!r} is used by more than one element")
    known = set(names) | set(unbuilt)
    fixed = fixed_members(blocks)
    dangling = False

    def missing(where, ref):
        if ref in fixed:
            problems.add(where, f"names {ref!r}, the fixed member of the planetary set {fixed[ref]!r} (it does not "
                                "turn, so nothing can be joined to it)")
        else:
            problems.add(where, f"names the missing inertia {ref!r}")

    for kind, name, ends in elements:
        for end, other in zip(("a", "b"), ends):
            if isinstance(other, str) and other not in known:
                missing(f"{kind}.{name}.{end}", other)
                dangling = True
        if kind != "planetary" and not all(isinstance(e, str) for e in ends):
            dangling = True
            continue
        if kind != "planetary" and ends[0] == ends[1]:
            problems.add(f"{kind}.{name}", "joins an inertia to itself")
    for where, ref in [("drive.inertia", drive)] + [("load", ld) for ld in loads]:
        if ref is not None and ref not in known:
            missing(where, ref)
            dangling = True
    if not unbuilt and not any(el[0] in ("meshes", "planetary") for el in elements):
        problems.add("meshes", "a train needs at least one mesh")
    if drive is not None and drive in loads:
        problems.add("load.inertia", "must differ from the drive inertia")
    for dup in sorted({ld for ld in loads if loads.count(ld) > 1}):
        problems.add("load", f"names the load {dup!r} twice")
    _check_block_joins(elements, drive, loads, blocks, problems)
    return not dangling and drive is not None and drive in known and not unbuilt


def _check_block_joins(elements, drive, loads, blocks, problems: Problems) -> None:
    """Only a planetary set's input and output members join the rest of the train, the drive at its input."""
    for b in blocks:
        member = dict(b.members)
        role_of = {v: k for k, v in b.members} | {p: "planet" for p in b.planets}
        for kind, name, ends in elements:
            if kind == "planetary":
                continue
            for end in ends:
                if end in role_of and role_of[end] not in (b.input, b.output):
                    problems.add(f"{kind}.{name}", f"joins {end!r}, the {role_of[end]} of the planetary set "
                                                   f"{b.name!r}; only its input ({b.input}) and output ({b.output}) "
                                                   "members join the rest of the train")
        if drive in role_of and drive != member.get(b.input):
            problems.add("drive.inertia", f"{drive!r} is the {role_of[drive]} of the planetary set {b.name!r}, whose "
                                          f"input is its {b.input}")
        for ld in loads:
            if ld in role_of and ld != member.get(b.output):
                problems.add("load", f"{ld!r} is the {role_of[ld]} of the planetary set {b.name!r}, whose output "
                                     f"is its {b.output}")


def _check_orientation(meshes, rank, on_loop, problems: Problems) -> None:
    """Gear ``a`` of a pair mesh outside any loop is the drive-side gear (its mean load then gives ``delta > 0``)."""
    for m in meshes:
        if m.kind == "pair" and m.name not in on_loop and rank[m.a] > rank[m.b]:
            problems.add(f"meshes.{m.name}", f"gear a ({m.a!r}) must be the drive-side gear; swap a and b")


def _check_turning(loads, speeds, problems: Problems) -> None:
    for ld in loads:
        if abs(speeds[ld]) < 1e-12:
            problems.add("load", f"{ld!r} does not turn when the train turns (a member held by its support)")


def _check_option_fit(opts: Options, drive, meshes, top: Reader, problems: Problems) -> None:
    ref = meshes[0]
    idle = drive.torque is None and drive.power is None and isinstance(top.table.get("drive"), dict) \
        and "torque" in top.table["drive"]
    if opts.loading == "constant_power":
        if drive.power is None:
            problems.add("drive.power", "is required for loading = constant_power")
        if ref.teeth_a is None:
            problems.add(f"meshes.{ref.name}.teeth_a", "is required for loading = constant_power")
        if opts.length_scale == "static_deflection":
            problems.add("options", "length_scale = static_deflection needs a fixed torque; "
                                    "with constant_power use half_backlash or a length")
    elif drive.torque is None and not idle:
        problems.add("drive.torque", "is required for loading = constant_torque")
    elif idle and opts.length_scale == "static_deflection":
        problems.add("options", "length_scale = static_deflection needs a mean drive torque; with torque = 0 "
                                "use half_backlash or a length")
    if opts.length_scale == "half_backlash" and ref.backlash.value <= 0:
        problems.add(f"meshes.{ref.name}.backlash", "must be positive for length_scale = half_backlash")
    if opts.frequency_definition == "paper" and ref.stiffness.form != "pair_sum":
        problems.add("options", "frequency_definition = paper needs a pair_sum stiffness on the first mesh")


def _with_hash(train: Train, data: dict[str, Any], opts: Options) -> Train:
    blob = json.dumps({"model": data, "options": opts.as_dict()}, sort_keys=True, default=str)
    digest = hashlib.sha256(blob.encode()).hexdigest()[:16]
    return replace(train, content_hash=digest)
