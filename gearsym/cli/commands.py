"""Sub-commands. Each ``add_*`` registers one and points it at a ``run_*``
(:data:`gearsym.cli.main.COMMANDS` names the module and function of each).

Every option that several commands take is declared once, in
:mod:`gearsym.cli.options`; the others beside their command. Every number,
model name and output path has a rule of :mod:`gearsym.cli.validate`, so by
the time a ``run_*`` is called its arguments are checked and converted, and
every output path is known to be writable. Files are written atomically
(:mod:`gearsym.io.atomic`), and every line is printed through
:func:`gearsym.io.terminal.say`.
"""

from __future__ import annotations

from pathlib import Path

from gearsym.abi import HEADER_NAME
from gearsym.cli import options as o
from gearsym.cli import validate as v
from gearsym.io import paths
from gearsym.io.terminal import say


# --- models, derive --------------------------------------------------------------------------------

def add_models(sub) -> None:
    p = sub.add_parser("models", help="list the built-in models and where their files live")
    p.set_defaults(run=run_models)


def run_models(args) -> int:
    from gearsym.models import builtin_models, load_train

    for name, path in builtin_models().items():
        train = load_train(path)
        say(f"{name:15s} {train.title}\n{'':15s} {path}")
    return 0


def add_derive(sub) -> None:
    p = sub.add_parser("derive", help="print the reduced equations, state, parameters and groups of a model")
    o.add(p, o.MODEL, o.OPTION)
    p.add_argument("--dimensional", action="store_true", help="keep physical units (no nondimensionalisation)")
    o.add(p, o.DERIVE_FORMAT)
    p.set_defaults(run=run_derive)


def run_derive(args) -> int:
    from gearsym.derive.pipeline import derive
    from gearsym.io.tables import dumps

    model = derive(args.model, options=args.option, dimensional=args.dimensional)
    if args.format == "json":
        say(dumps(model.as_dict()))
    elif args.format == "latex":
        say(model.latex())
    else:
        say(model.text())
    return 0


# --- generate, doc ---------------------------------------------------------------------------------

def add_generate(sub) -> None:
    p = sub.add_parser("generate", help="write generated/<model>/ (C, Python, README) for built-in models")
    v.option(p, "models", rule=v.models, nargs="*", metavar="MODEL",
             help="models to generate (default: every built-in)")
    o.add(p, o.GENERATE_OUT, o.CHECK)
    v.cross(p, lambda a: [] if a.check else [f"--out '{a.out}': {q}" for q in paths.directory_problems(a.out)],
            needs=())
    v.plan(p, lambda a: [] if a.check else _bundle_outputs(Path(a.out), [n for n in a.models or _builtin_names()
                                                                          if n in _builtin_names()]),
           needs=("models",))
    p.set_defaults(run=run_generate)


BUNDLE_FILES = ("README.md", "model.c", "model.py")
"""The files of ``generate --out DIR``'s folder ``DIR/<model>/`` (gearsym.codegen.render's bundle)."""


def _builtin_names() -> list[str]:
    from gearsym.models.registry import builtin_models

    return list(builtin_models())


def _bundle_outputs(out: Path, names, *, label: str = "--out", root: Path | None = None) -> list[paths.Output]:
    """The folder ``out/<name>`` of each model and its files, each below the output root (``out``)."""
    root = out if root is None else root
    found = []
    for name in names:
        folder = out / name
        found.append(paths.Output(label, folder, f"the folder of {name}", folder=True, root=root))
        found += [paths.Output(label, folder / f, f"a file of {name}", root=root) for f in BUNDLE_FILES]
    if found:
        found.append(paths.Output(label, out / HEADER_NAME, "the ABI header the models include", root=root))
    return found


def run_generate(args) -> int:
    from gearsym.codegen.render import check_generated, generate, write_bundle
    from gearsym.derive.pipeline import derive
    from gearsym.models import builtin_models

    from gearsym.io.folders import confined, make_folders

    names = args.models or list(builtin_models())
    bundles = []
    for name in names:
        say(f"generating {name} ...", err=True)
        bundles.append(generate(derive(name)))
    if not args.check:   # a model file's folder is named after its model, known only now: checked before any write
        twice = [f"two models are named {b.name!r}: their folders would be one" for k, b in enumerate(bundles)
                 if b.name in [c.name for c in bundles[:k]]]
        if twice:
            from gearsym.errors import UsageError

            raise UsageError(twice)
        v.refuse(_bundle_outputs(Path(args.out), [b.name for b in bundles]))
    if args.check:
        stale = check_generated(bundles, Path(args.out))
        for path in stale:
            say(f"stale: {path}")
        if stale:
            say(f"gearsym: {len(stale)} generated file(s) are stale; run 'gearsym generate' and review the diff",
                err=True)
            return 1
        say(f"generated code is fresh ({len(bundles)} models)")
        return 0
    with confined(args.out):   # no write follows a link below --out
        make_folders(args.out, *[b.name for b in bundles])
        written = []
        for bundle in bundles:
            written += [path for path in write_bundle(bundle, Path(args.out)) if path not in written]
        for path in written:
            say(f"wrote {path}")
    return 0


def add_doc(sub) -> None:
    p = sub.add_parser("doc", help="regenerate a page of the documentation")
    p.add_argument("page", choices=("models",), help="which page")
    o.add(p, o.DOC_OUT, o.CHECK)
    v.cross(p, lambda a: [] if a.check else
            [f"--out '{a.out}': {q}" for q in paths.file_problems(a.out, suffixes=paths.MARKDOWN)], needs=())
    p.set_defaults(run=run_doc)


def run_doc(args) -> int:
    from gearsym.derive.docpage import render_models_page
    from gearsym.io.atomic import write_text

    page = render_models_page()
    path = Path(args.out)
    if args.check:
        if not path.is_file() or path.read_text(encoding="utf-8") != page:
            say(f"stale: {path}")
            return 1
        say(f"{path} is fresh")
        return 0
    write_text(path, page)
    say(f"wrote {args.out}")
    return 0


# --- periodic --------------------------------------------------------------------------------------

def add_periodic(sub) -> None:
    p = sub.add_parser("periodic", help="find one periodic solution by shooting, with its Floquet multipliers")
    o.add(p, o.MODEL, o.OPTION, o.SET)
    v.option(p, "--multiple", rule=v.whole(1, v.MAX_MULTIPLE), default="1",
             help=f"period in forcing periods, 1 to {v.MAX_MULTIPLE} (2 for the 1/2 subharmonic)")
    o.add(p, o.STEPS)
    p.add_argument("--events", choices=("locate", "paper"), default="locate",
                   help="locate switching crossings exactly (default) or use the papers' step/10 refinement")
    o.add(p, o.UNITS, o.JSON)
    v.cross(p, lambda a: v.steps_per_orbit(a.steps, a.multiple, "--multiple"), needs=("steps", "multiple"))
    p.set_defaults(run=run_periodic)


MODEL_UNIT_FIELDS = ("period", "state", "amplitude", "residual", "params", "monodromy")
"""The fields of ``periodic --json`` that are in the model's units whatever ``--units`` is (``field_units``)."""


def run_periodic(args) -> int:
    from gearsym.analysis.shooting import shoot
    from gearsym.engine.integrate import Settings
    from gearsym.build import open_model

    from gearsym.analysis.gear_quantities import orbit_quantities, physical_frequency, summary_in_units

    system, model = open_model(args.model, options=args.option, backend="c", forced=True)
    system = v.configure(system, args.set)
    scales = system.physical_scales() if args.units == "physical" else None   # refused before the work
    settings = Settings(steps=args.steps, events=args.events)
    orbit = shoot(system, multiple=args.multiple, settings=settings)
    data = orbit.as_dict() | {"model": model.name, "hash": model.model_hash, "units": args.units}
    meshes = []
    if system.mesh_names and orbit.converged:
        run = orbit_quantities(system, orbit, settings=settings)
        meshes = [summary_in_units(m, scales) for m in run.meshes]
        data["meshes"] = meshes
        data["mesh_span"] = [run.t0, run.t1]   # what the quantities are over: one period, in model time
        time, force = (1.0, 1.0) if scales is None else (scales["time"], scales["force"])
        data["mesh_history"] = {"t": [float(t) * time for t in run.times],   # the force on the orbit's grid
                                "forces": {m: [float(f) * force for f in run.forces[:, j]]
                                           for j, m in enumerate(system.mesh_names)},
                                "units": {"t": "model" if scales is None else "s",
                                          "forces": "model" if scales is None else "N"}}
    # which fields --units converts: the orbit's own fields (and mesh_span) stay in the model's units, so that they
    # read back as the PeriodicOrbit; their physical values are in the physical block (period_s, mesh_span_s)
    data["field_units"] = {key: "model" for key in (*MODEL_UNIT_FIELDS, "mesh_span") if key in data} | {
        key: "model" if scales is None else f"physical ({where})"
        for key, where in (("meshes", "each mesh's units"), ("mesh_history", "mesh_history.units")) if key in data}
    if scales is not None:
        data["physical"] = {"scales": scales, "period_s": orbit.period * scales["time"]} | physical_frequency(
            system, scales)
        if "mesh_span" in data:
            data["physical"]["mesh_span_s"] = [t * scales["time"] for t in data["mesh_span"]]
        data["field_units"]["physical"] = "SI (s, Hz, rpm)"
    if args.json:
        from gearsym.io.tables import dumps

        say(dumps(data))
    else:
        q = system.period_multiple or 1
        each = "" if q == 1 else f" of {q} reference periods each: the common period"
        say(f"{model.name}: period {orbit.period:.10g} ({orbit.multiple} forcing period(s){each}), "
              f"{'converged' if orbit.converged else 'NOT converged'} in {orbit.iterations} Newton iterations "
              f"({orbit.reason}), |G| = {orbit.residual:.3g}")
        say("state at phase 0: " + ", ".join(f"{n} = {x:.12g}" for n, x in zip(orbit.state_names, orbit.state)))
        say(f"amplitude A = {orbit.amplitude:.12g}")
        say("multipliers: " + ", ".join(f"{z.real:.8g}{z.imag:+.8g}j (|{abs(z):.6g}|)" for z in orbit.multipliers))
        say({True: "stable", False: f"unstable ({orbit.label})", None: "stability not judged (not converged)"}[
            orbit.stable])
        if "omega_hz" in data.get("physical", {}):
            ph = data["physical"]
            say(f"omega = {ph['omega_hz']:.8g} Hz (mesh frequency), period {ph['period_s']:.8g} s"
                + (f", {ph['omega_rpm']:.8g} rpm of {ph['rpm_of']}" if "omega_rpm" in ph else ""))
        for m in meshes:
            unit = m["units"]
            say(f"mesh {m['mesh']}: {m['regime']}, contact loss {100 * m['contact_loss']:.4g} %, "
                f"max force {m['max_force']:.8g} {unit['force'] if scales else ''}".rstrip()
                + f", K_v {m['dynamic_factor']:.8g}, DTE {m['min_dte']:.8g} .. {m['max_dte']:.8g}"
                + (f" {unit['dte']}" if scales else "") + f", {m['impacts']} impact(s) per period")
    if not orbit.converged:
        say(f"gearsym: error: no periodic solution found: {orbit.reason}", err=True)
        return 3
    return 0


# --- resonance -------------------------------------------------------------------------------------

def add_resonance(sub) -> None:
    p = sub.add_parser("resonance", help="resonance curve by continuation, with stability and subharmonic branches")
    o.add(p, o.MODEL, o.OPTION, o.PARAM, o.RANGE, o.SUBHARMONICS, o.SET, o.STEPS, o.ARCLENGTH_STEP, o.GRAZING,
          o.MESH_QUANTITIES, o.TABLE, o.FORMAT, o.PLOT, o.UNITS, o.MAX_POINTS, o.TIME_LIMIT, o.QUIET)
    o.add_figure(p)
    v.cross(p, o.format_agrees, needs=("out", "format"))
    v.cross(p, lambda a: v.steps_per_orbit(a.steps, max(o.resolved(a, "subharmonics"), default=1),
                                           "the largest --subharmonics"), needs=("steps", "subharmonics"))
    v.cross(p, lambda a: v.swept(a, {a.param: f"--range (--param {a.param})"}), needs=("set",))
    p.set_defaults(run=run_resonance)


def run_resonance(args) -> int:
    from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
    from gearsym.analysis.progress import StatusLine, limited, tick
    from gearsym.cli.results import (DeferredSignals, count_points, model_meta, run_limits, save_curve, settings_dict,
                                     stop_meta, stopped)
    from gearsym.engine.integrate import Settings
    from gearsym.errors import Interrupted
    from gearsym.build import open_model

    system, model = open_model(args.model, options=args.option, backend="c", forced=True)
    system = v.configure(system, args.set, param=args.param, ends=args.range)
    settings = Settings(steps=args.steps)
    cont = ContinuationSettings(**o.given(args, "subharmonics", "step"), grazing=bool(args.grazing),
                                mesh_quantities=bool(args.mesh_quantities))
    if cont.mesh_quantities:
        system.require_meshes("mesh quantities (max force, K_v, contact loss, regime)")   # before the work
    scales = system.physical_scales() if args.units == "physical" else None   # refused before the work
    interrupted = None
    line, shown = StatusLine(enabled=not args.quiet), []

    def progress(p) -> None:
        if shown and shown[-1] != p.branch:
            line.close()   # the last line of each branch stays on the screen
        shown.append(p.branch)
        line.show(f"  branch {p.branch} ({p.multiple}T): {p.param} = {p.value:.6g}, {p.points} points, "
                  f"{p.rate:.1f} points/s")
        tick()

    limits = run_limits(args)
    try:
        with limited(limits):
            branches = resonance_curve(system, param=args.param, start=args.range[0], stop=args.range[1],
                                       settings=settings, cont=cont, progress=progress)
    except Interrupted as err:
        interrupted, branches = err, list(err.partial or [])
    line.close()
    problems = [] if interrupted is not None else branches.problems()
    with DeferredSignals() as deferred:
        _summarise(branches, args.param)
        meta = model_meta(model, args.argv, args.option) | {
            "kind": "resonance curve", "param": args.param, "range": list(args.range), "params": system.params,
            "settings": settings.as_dict(), "continuation": settings_dict(cont),
            "complete": interrupted is None and not problems, "problems": problems, "units": args.units} | stop_meta(
            limits)
        points = count_points(branches)
        written = []
        if points and (interrupted is None or args.out or args.plot):
            written = save_curve(branches, out=args.out, plot=args.plot, state_names=system.state_names,
                                 param=args.param, meta=meta, scales=scales, system=system,
                                 **o.figure(args, model.title))
    if interrupted is not None:
        where = f"saved to {', '.join(str(p) for p in written)}" if written else (
            "nothing saved (no --out or --plot)" if points else "nothing to save")
        if limits.reason is not None:
            return stopped(limits, f"{points} points on {len(branches)} branch(es)", where)
        say(f"gearsym: interrupted after {points} points on {len(branches)} branch(es); {where}", err=True)
        return interrupted.exit_code
    for path in written:
        say(f"wrote {path}", err=True)
    for problem in problems:
        say(f"gearsym: incomplete resonance curve: {problem}", err=True)
    if deferred.received:
        raise KeyboardInterrupt
    return 3 if problems else 0


def _summarise(branches, param: str = "omega") -> None:
    """One line per branch: its span, each unstable stretch, its fold, period-doubling, Neimark-Sacker and
    branch points, and how it ended."""
    for br in branches:
        if not br.points:
            say(f"branch {br.id} ({br.multiple}T): no points; {br.end}")
            continue
        values = [p.value for p in br.points]
        stretches = br.unstable_stretches()
        parts = ["unstable on " + ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in stretches) if stretches
                 else "stable throughout"]
        for label, name in (("fold", "fold"), ("period-doubling", "period doubling"),
                            ("neimark-sacker", "Neimark-Sacker"), ("branch point", "branch point")):
            if found := br.labelled(label):
                parts.append(f"{name} at {', '.join(f'{v:.6g}' for v in found)}")
        for label in dict.fromkeys(p.label for p in br.points if p.label.startswith("grazing ")):
            parts.append(f"{label} at {', '.join(f'{v:.8g}' for v in br.labelled(label))}")
        say(f"branch {br.id} ({br.multiple}T): {len(br.points)} points on {param} = {min(values):.6g} "
              f"to {max(values):.6g}, max amplitude {max(p.amplitude for p in br.points):.6g}; "
              + "; ".join(parts) + f"; {br.end}")


# --- demo ------------------------------------------------------------------------------------------

def add_demo(sub) -> None:
    p = sub.add_parser("demo", help="derive, generate, simulate and plot a built-in model into ./gearsym-out/")
    v.option(p, "--model", rule=v.model, default="neither_shaft", help="model to run (default neither_shaft)")
    o.add(p, o.DEMO_OUT)
    o.add_figure(p, plot=False)
    v.plan(p, lambda a: _demo_outputs(Path(a.out), a.model) if a.model in _builtin_names() else [],
           needs=("model", "out"))
    p.set_defaults(run=run_demo)


def _demo_outputs(out: Path, name: str) -> list[paths.Output]:
    """Everything ``demo --out DIR`` writes for the model ``name``, below the output root ``DIR``."""
    found = [paths.Output("--out", out / "generated", "the folder of the generated code", folder=True, root=out)]
    found += _bundle_outputs(out / "generated", [name], root=out)
    found += [paths.Output("--out", out / f"{name}{end}", "a file of the demo", root=out)
              for end in (".txt", ".tex", ".json", "_resonance.csv", "_resonance.json", "_resonance.png")]
    return found


def run_demo(args) -> int:
    """derive -> generate -> compile -> periodic orbit -> resonance curve with its 1/2 subharmonic -> plot."""
    from gearsym.derive.pipeline import derive
    from gearsym.io.folders import confined

    out = Path(args.out)
    model = derive(args.model)
    v.refuse(_demo_outputs(out, model.name))   # a model file's names are known only now; before any write
    with confined(out):   # no write follows a link below --out
        return _demo(args, out, model)


def _demo(args, out: Path, model) -> int:
    from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
    from gearsym.analysis.progress import StatusLine
    from gearsym.analysis.shooting import shoot
    from gearsym.cli.results import DeferredSignals, count_points, model_meta, save_curve
    from gearsym.build import load_system
    from gearsym.codegen.render import generate, write_bundle
    from gearsym.errors import Interrupted
    from gearsym.io.atomic import write_files
    from gearsym.io.folders import make_folders
    from gearsym.io.tables import dumps

    text = model.text()
    write_files({out / f"{model.name}.txt": text + "\n", out / f"{model.name}.tex": model.latex() + "\n",
                 out / f"{model.name}.json": dumps(model.as_dict()) + "\n"})
    say(text)
    make_folders(out, "generated", f"generated/{model.name}")   # made here without following a link
    written = write_bundle(generate(model), out / "generated")
    say(f"\ngenerated {', '.join(str(p) for p in written)}")
    system = load_system(model, backend="c")
    say(f"compiled with the {system.backend} backend")
    if system.forcing_period is None or "omega" not in system.param_names:
        return 0
    orbit = shoot(system)
    say(f"periodic orbit at omega = {system.params['omega']:.6g}: amplitude {orbit.amplitude:.6g}, "
          f"{'stable' if orbit.stable else 'unstable (' + orbit.label + ')'}, {orbit.iterations} Newton iterations")
    say("tracing the resonance curve over omega in [0.5, 2.0] with its 1/2-subharmonic branch ...", err=True)
    interrupted = None
    line = StatusLine(enabled=True)
    try:
        branches = resonance_curve(system, start=0.5, stop=2.0, cont=ContinuationSettings(subharmonics=(2,)),
                                   progress=lambda p: line.show(f"  branch {p.branch} ({p.multiple}T): omega = "
                                                                f"{p.value:.6g}, {p.points} points"))
    except Interrupted as err:
        interrupted, branches = err, list(err.partial or [])
    line.close()
    csv_path, png_path = out / f"{model.name}_resonance.csv", out / f"{model.name}_resonance.png"
    problems = [] if interrupted is not None else branches.problems()
    with DeferredSignals() as deferred:
        meta = model_meta(model, args.argv, None) | {
            "kind": "resonance curve", "range": [0.5, 2.0], "params": system.params,
            "complete": interrupted is None and not problems, "problems": problems}
        saved = save_curve(branches, out=csv_path, plot=png_path, state_names=system.state_names, param="omega",
                           meta=meta, **o.figure(args, model.title)) if count_points(branches) else []
    if interrupted is not None:
        where = f"saved to {', '.join(str(p) for p in saved)}" if saved else "nothing to save"
        say(f"gearsym: interrupted after {count_points(branches)} points; {where}", err=True)
        return interrupted.exit_code
    _summarise(branches)
    say(f"wrote {out}/{model.name}.txt, .tex, .json, _resonance.csv (+ .json sidecar) and _resonance.png")
    for problem in problems:
        say(f"gearsym: incomplete resonance curve: {problem}", err=True)
    if deferred.received:
        raise KeyboardInterrupt
    return 3 if problems else 0

