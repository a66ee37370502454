"""Sub-commands. Each ``add_*`` registers one and points it at a ``run_*``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gearsym.models.options import parse_option_args


def add_models(sub) -> None:
    p = sub.add_parser("models", help="list the built-in models and where their files live")
    p.set_defaults(run=run_models)


def run_models(args) -> int:
    from gearsym.models import builtin_models, load_train

    for name, path in builtin_models().items():
        train = load_train(path)
        print(f"{name:15s} {train.title}\n{'':15s} {path}")
    return 0


def _model_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", metavar="MODEL_OR_FILE", help="a built-in model name or a model file path")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="override a convention option (repeatable)")


def add_derive(sub) -> None:
    p = sub.add_parser("derive", help="print the reduced equations, state, parameters and groups of a model")
    _model_arguments(p)
    p.add_argument("--dimensional", action="store_true", help="keep physical units (no nondimensionalisation)")
    p.add_argument("--format", choices=("text", "latex", "json"), default="text")
    p.set_defaults(run=run_derive)


def run_derive(args) -> int:
    from gearsym.derive.pipeline import derive

    model = derive(args.model, options=parse_option_args(args.option) or None, dimensional=args.dimensional)
    if args.format == "json":
        print(json.dumps(model.as_dict(), indent=2))
    elif args.format == "latex":
        print(model.latex())
    else:
        print(model.text())
    return 0


def add_demo(sub) -> None:
    p = sub.add_parser("demo", help="derive a built-in model and write its equations to ./gearsym-out/")
    p.add_argument("--model", default="neither_shaft", help="built-in model to run (default neither_shaft)")
    p.add_argument("--out", default="gearsym-out", help="output directory (default ./gearsym-out)")
    p.set_defaults(run=run_demo)


def run_demo(args) -> int:
    from gearsym.derive.pipeline import derive

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = derive(args.model)
    text = model.text()
    (out / f"{model.name}.txt").write_text(text + "\n", encoding="utf-8")
    (out / f"{model.name}.tex").write_text(model.latex() + "\n", encoding="utf-8")
    (out / f"{model.name}.json").write_text(json.dumps(model.as_dict(), indent=2) + "\n", encoding="utf-8")
    print(text)
    print(f"\nwrote {out / model.name}.txt, .tex and .json")
    return 0


def add_doc(sub) -> None:
    p = sub.add_parser("doc", help="regenerate a page of the documentation")
    p.add_argument("page", choices=("models",), help="which page")
    p.add_argument("--out", default="docs/models.md", help="file to write (default docs/models.md)")
    p.set_defaults(run=run_doc)


def run_doc(args) -> int:
    from gearsym.derive.docpage import render_models_page

    Path(args.out).write_text(render_models_page(), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


def add_generate(sub) -> None:
    p = sub.add_parser("generate", help="write generated/<model>/ (C, Python, README) for built-in models")
    p.add_argument("models", nargs="*", metavar="MODEL", help="models to generate (default: every built-in)")
    p.add_argument("--out", default="generated", help="output directory (default ./generated)")
    p.add_argument("--check", action="store_true",
                   help="regenerate into a temporary directory and exit 1, naming each stale file, if anything differs")
    p.set_defaults(run=run_generate)


def run_generate(args) -> int:
    import sys

    from gearsym.codegen.render import check_generated, write_bundle
    from gearsym.derive.pipeline import derive
    from gearsym.models import builtin_models

    names = args.models or list(builtin_models())
    bundles = []
    for name in names:
        print(f"generating {name} ...", file=sys.stderr, flush=True)
        bundles.append(derive(name).bundle)
    if args.check:
        stale = check_generated(bundles, Path(args.out))
        for path in stale:
            print(f"stale: {path}")
        if stale:
            print(f"gearsym: {len(stale)} generated file(s) are stale; run 'gearsym generate' and review the diff",
                  file=sys.stderr)
            return 1
        print(f"generated code is fresh ({len(bundles)} models)")
        return 0
    for bundle in bundles:
        for path in write_bundle(bundle, Path(args.out)):
            print(f"wrote {path}")
    return 0


REGISTRY = (add_models, add_derive, add_generate, add_demo, add_doc)
