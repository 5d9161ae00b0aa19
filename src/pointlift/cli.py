"""`pointlift` command line: one sub-command per module in pointlift.commands.

Each module in ``COMMANDS`` defines ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args)``. Modules are imported only when their command runs (torch is
slow to import), except for ``--help``, which imports them all to list flags.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from types import ModuleType

from .errors import PointliftError

# command name -> module under pointlift.commands
COMMANDS = {
    "human": "human",
    "sample": "sample",
    "generate": "generate",
    "merge": "merge",
    "split": "split",
    "join": "join",
    "sheet": "sheet",
    "fit-size": "fit_size",
    "train": "train",
    "eval": "evaluate",
    "export": "export",
    "view": "view",
}


def _load(module: str) -> ModuleType:
    return importlib.import_module(f"pointlift.commands.{module}")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="pointlift",
        description="Sparse point-cloud humans made photoreal, in real time, in VR.",
    )
    parser.add_argument("--version", action="version", version=f"pointlift {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        if only is not None and name != only:
            # cheap placeholder so the top-level --help still lists every command
            sub.add_parser(name, help=_help_line(module), add_help=False)
            continue
        try:
            mod = _load(module)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("pointlift.commands"):
                continue  # command not built yet
            raise
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _help_line(module: str) -> str:
    try:
        return _load(module).HELP
    except Exception:
        return ""


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    only = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(only if only in COMMANDS else None)
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0 if not argv else 2
    try:
        return int(args._run(args) or 0)
    except PointliftError as exc:
        print(f"pointlift {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pointlift {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
