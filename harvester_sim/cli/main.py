"""Entry point of ``harvester-sim``.

Every module in :mod:`harvester_sim.cli.commands` defines ``register(subparsers)``,
adding its sub-commands with ``set_defaults(func=...)``; this module discovers them, so
a new command is one new file. Commands import heavy dependencies inside ``func``, which
keeps ``harvester-sim --help`` fast. Every option is checked (:func:`.common.check_arguments`:
what it needs, its range or name, output paths by writing them) before a command starts;
bad input is one line on stderr and exit status 2, a missing optional package or a failing
disk one line and 1.
"""
from __future__ import annotations

import importlib
import pkgutil
import sys

from .. import __version__
from . import commands
from .common import check_arguments
from .parser import Parser


def build_parser() -> Parser:
    """The parser of every sub-command (``commands`` maps each name to its parser)."""
    parser = Parser(prog="harvester-sim",
                     description="Piezoelectric harvester on a pitch-plunge-flap aerofoil: "
                                 "NFOM/NROM analyses, the live ROS 2 node and its logs.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_commands(dest="command", metavar="COMMAND")
    sub.required = True
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"{commands.__name__}.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    command = parser.commands[args.command]
    if extra and not getattr(args, "accepts_extra", False):
        close = command.closest_option(extra[0]) if extra[0].startswith("-") else None
        parser.error(f"unrecognized arguments: {' '.join(extra)}"
                     + (f" (closest option: {close})" if close else ""))
    args.extra = extra
    try:
        check_arguments(args, command)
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
