"""The ``gearsym`` command: thin argument parsing over the Python API.

Every :class:`~gearsym.errors.GearsymError` is printed as one line per
problem on standard error, with its exit code (2 for bad input). No
traceback is shown for a user's mistake.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from gearsym.errors import GearsymError


def build_parser() -> argparse.ArgumentParser:
    from gearsym.cli import commands

    parser = argparse.ArgumentParser(
        prog="gearsym",
        description="Derive, generate and analyse the equations of motion of gear trains.",
    )
    from gearsym._version import __version__

    parser.add_argument("--version", action="version", version=f"gearsym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for register in commands.REGISTRY:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except GearsymError as err:
        first, *rest = str(err).splitlines()
        print(f"gearsym: error: {first}", file=sys.stderr)
        for line in rest:
            print(line, file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("gearsym: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
