"""The argument parser of ``harvester-sim`` with the bad-input contract built in.

Every option either changes the result or is refused. An option declares, where it is
added, what it needs to act: ``needs=`` one or more :class:`Needs` (another option, or one
of its values, without which it has no effect, or with which it has none), ``unused=``
why it never acts on this sub-command (kept so old command lines get a reason, not a
silent pass). :func:`check_rules` enforces the declarations for the options given on the
command line, and an option given twice (argparse would keep the last value and drop the
first); the parser names the closest option for an unknown one. Every error is one line,
exit status 2.
"""
from __future__ import annotations

import argparse
import difflib
import re
from dataclasses import dataclass

GIVEN = "given_options"
"""Namespace attribute: {dest: option string} of the options on the command line."""
_INVALID_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)")
TWICE = "options_given_twice"
"""Namespace attribute: the value options given more than once."""


@dataclass(frozen=True)
class Needs:
    """``option`` (or its ``alternative``) must be in effect, with one of ``values`` when
    they are listed, for the option that declares it to act; with ``without`` the declaring
    option acts only when ``option`` is *not* in effect. An option is in effect when its
    value is not None, False or 0 (a zero delay is no delay)."""

    option: str
    values: tuple[str, ...] = ()
    without: bool = False
    alternative: str | None = None

    def met(self, args) -> bool:
        present = any(
            value not in (None, False) and (not self.values or value in self.values)
            for value in (getattr(args, _dest(o), None) for o in (self.option, self.alternative)
                          if o))
        return present != self.without

    def __str__(self) -> str:
        name = self.option + (f" or {self.alternative}" if self.alternative else "")
        return f"{name} {' | '.join(self.values)}" if self.values else name


def _dest(option: str) -> str:
    return option.lstrip("-").replace("-", "_")


def _marking(base):
    """``base`` (an argparse action class) that records the options given, and the value
    options given twice (:func:`check_rules` refuses them)."""

    class Marked(base):
        def __call__(self, parser, namespace, values, option_string=None):
            if option_string is not None:
                given = vars(namespace).setdefault(GIVEN, {})
                if self.dest in given and self.nargs != 0 and base is not argparse._AppendAction:
                    vars(namespace).setdefault(TWICE, []).append(self.option_strings[-1])
                given[self.dest] = self.option_strings[-1]
            super().__call__(parser, namespace, values, option_string)

    Marked.__name__ = f"Marked{base.__name__}"
    return Marked


_ACTIONS = {name: _marking(cls) for name, cls in (
    (None, argparse._StoreAction), ("store", argparse._StoreAction),
    ("store_const", argparse._StoreConstAction), ("store_true", argparse._StoreTrueAction),
    ("store_false", argparse._StoreFalseAction), ("append", argparse._AppendAction))}


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2, no usage dump), options that declare
    what they need (``needs=``, ``unused=``: module doc) and a record of the options given.

    ``options`` lists the options added, in order; ``commands`` maps each sub-command to
    its parser once :meth:`add_commands` made them.
    """

    def __init__(self, *args, **kwargs):
        self.options: list[argparse.Action] = []      # filled from here on (--help first)
        self.commands: dict[str, Parser] = {}
        super().__init__(*args, **kwargs)
        for name, cls in _ACTIONS.items():
            self.register("action", name, cls)

    def add_argument(self, *args, needs=(), unused: str | None = None, **kwargs):
        needs = (needs,) if isinstance(needs, Needs) else tuple(needs)
        if needs and kwargs.get("help"):        # the declaration, in --help too
            kwargs["help"] += " (" + "; ".join(
                f"{'not with' if n.without else 'needs'} {n}" for n in needs) + ")"
        action = super().add_argument(*args, **kwargs)
        action.needs = needs
        action.unused = unused
        self.options.append(action)
        return action

    def add_commands(self, **kwargs):
        """The sub-parsers action; its parsers are collected in :attr:`commands`."""
        sub = self.add_subparsers(parser_class=Parser, **kwargs)
        self.commands = sub.choices
        return sub

    def error(self, message):
        choice = _INVALID_CHOICE.search(message)
        if choice:          # a sub-command or choice mistyped: name the closest one too
            names = [c.strip().strip("'") for c in choice.group(2).split(",")]
            close = difflib.get_close_matches(choice.group(1), names, n=1, cutoff=0.5)
            message += f" (closest: {close[0]})" if close else ""
        self.exit(2, f"{self.prog}: error: {message}\n")

    def closest_option(self, token: str) -> str | None:
        """The option string nearest to ``token`` (an unknown option), or None."""
        names = [s for action in self.options for s in action.option_strings]
        close = difflib.get_close_matches(token.partition("=")[0], names, n=1, cutoff=0.5)
        return close[0] if close else None


def check_repeats(args) -> None:
    """Refuse (ValueError, one line) a value option given more than once."""
    for option in getattr(args, TWICE, ())[:1]:
        raise ValueError(f"{option} given twice: give it once (the first value would be "
                         "dropped)")


def check_rules(parser: Parser, args) -> None:
    """Refuse (ValueError, one line) each option given on the command line that its
    declaration says cannot act here."""
    given = getattr(args, GIVEN, {})
    for action in parser.options:
        if action.dest not in given:
            continue
        option = action.option_strings[-1]
        if action.unused:
            raise ValueError(f"{option} has no effect on {args.command}: {action.unused}; "
                             f"leave it out")
        for need in action.needs:
            if not need.met(args):
                if need.without:
                    raise ValueError(f"{option} has no effect with {need}; leave one out")
                raise ValueError(f"{option} has no effect without {need}: give {need}, "
                                 f"or leave {option} out")


def closest(name: str, names, what: str) -> str:
    """One line refusing ``name``, an unknown ``what``, with the closest of ``names``."""
    names = list(names)
    close = difflib.get_close_matches(name, names, n=1, cutoff=0.4)
    hint = f" (closest: {close[0]})" if close else ""
    return f"unknown {what} {name!r}{hint}; one of {', '.join(names)}"
