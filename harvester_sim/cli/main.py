"""Entry point of ``harvester-sim``.

Every module in :mod:`harvester_sim.cli.commands` defines ``register(subparsers)``,
adding its sub-commands with ``set_defaults(func=...)``; this module discovers them, so
a new command is one new file. Commands import heavy dependencies inside ``func``, which
keeps ``harvester-sim --help`` fast. Every number and output path is checked
(:func:`.common.check_arguments`) before a command starts; bad input is one line on
stderr and exit status 2, a missing optional package or a failing disk one line and 1.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from .. import __version__
from . import commands
from .common import check_arguments


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2, no usage dump)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="harvester-sim",
                     description="Piezoelectric harvester on a pitch-plunge-flap aerofoil: "
                                 "NFOM/NROM analyses, the live ROS 2 node and its logs.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"{commands.__name__}.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "accepts_extra", False):
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    args.extra = extra
    try:
        check_arguments(args)
        return int(args.func(args) or 0)
    except ValueError as exc:
        print(f"harvester-sim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:        # an optional package this command needs
        print(f"harvester-sim {args.command}: error: needs the Python package "
              f"{(exc.name or str(exc)).split('.')[0]}, which is not installed", file=sys.stderr)
        return 1
    except OSError as exc:            # the disk, after the paths were checked
        print(f"harvester-sim {args.command}: error: {exc.strerror or exc}"
              f"{f': {exc.filename}' if exc.filename else ''}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"harvester-sim {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
