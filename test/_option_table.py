"""The bad-input table generated from the argument parsers of ``harvester-sim`` themselves.

Every option of every sub-command gets its rows from what it declares (its range in
``common.ARGUMENT_RANGES``, its choices, its check in ``common.TEXT_CHECKS``, what it needs,
``needs=`` / ``unused=``): a valid value (accepted), values out of range, not finite or a
signed zero, a value of the wrong type, the option given twice, the option without what
it needs (or with what excludes it). An option of a kind the table does not know, or a
text option without its examples here, is a row that fails: a new option cannot arrive
without its bad-input rows.

A row is (id, argv, expect): ``argv`` with ``{name}`` placeholders for the test's files,
``expect`` None (accepted) or a word of the one-line refusal.
"""
from __future__ import annotations

import math

from harvester_sim.cli.common import ARGUMENT_RANGES, CONTINUATION_RANGES, OPTION_NAMES, kind_of
from harvester_sim.cli.main import build_parser

TEXT_EXAMPLES = {
    # dest: (a valid value, an invalid one, a word of its refusal)
    "mounting": ("pitch", "plnge", "closest: plunge"),
    "basis": ("critical", "critcal", "critcal"),
    "state": ("alpha", "alpa", "closest: alpha"),
    "flap_feedback": ("xi=0.1", "xi=0.1,xi=0.2", "twice"),
    "host": ("127.0.0.1", " ", "--host"),
    "dask": ("tcp://127.0.0.1:8786", " ", "--dask"),
    "node": ("harvester_sim", "1bad", "not a valid node name"),
    "namespace": ("/wing1", "/1a", "not a valid namespace"),
    "topics": ("/voltage", "/a b", "not a valid topic name"),
    "remap": ("/voltage:=/v", "/voltage=/v", "old:=new"),
}
UNWRITABLE = "/proc/harvester-sim-probe/x"
"""A path no one can create, root included (os.access says yes to root)."""


def _output_example(command: str, dest: str) -> str:
    if command == "paper":
        return "{dir}/report"
    suffix = {"animate": ".gif"}.get(command, ".png" if dest == "plot" or command == "snapshot"
                                     else ".csv")
    return "{dir}/table-out" + suffix


def _number_example(action, command: str) -> list[str]:
    """A value inside the range: the default where it has one, else the low end."""
    low, high, kind = ARGUMENT_RANGES.get(action.dest, (*CONTINUATION_RANGES["u_star"], "real"))
    default = action.default
    if isinstance(default, (list, tuple)):
        return [repr(float(v)) if kind != "int" else str(v) for v in default]
    value = default if default is not None else \
        low if kind != "open" else low + min(1.0, (high - low) / 10)
    return [str(int(value)) if kind == "int" else repr(float(value))]


def example(action, command: str) -> list[str]:
    """The tokens of a valid value of ``action`` (none for a flag)."""
    kind = kind_of(action)
    if kind == "flag":
        return []
    if kind == "choice":
        return [next(c for c in action.choices)]
    if kind == "number":
        return _number_example(action, command)
    if kind == "text":
        return [TEXT_EXAMPLES[action.dest][0]]
    if kind == "output":
        return [_output_example(command, action.dest)]
    return ["{wing}" if action.dest == "wing" else "{good}"]


def _by_option(parser) -> dict:
    return {s: a for a in parser.options for s in a.option_strings}


def _satisfy(parser, command, action, skip=None) -> list[str]:
    """Tokens that give ``action`` everything it needs (but ``skip``)."""
    tokens = []
    options = _by_option(parser)
    for need in action.needs:
        if need is skip or need.without:
            continue
        other = options[need.option]
        tokens += [need.option, *(need.values[:1] or example(other, command))]
    return tokens


def base(parser, command: str) -> list[str]:
    """The command with its required arguments."""
    tokens = [command]
    for action in parser.options:
        if not action.required:
            continue
        value = example(action, command)
        tokens += value if not action.option_strings else [action.option_strings[-1], *value]
    return tokens


def _bad_numbers(action) -> list[tuple[str, str]]:
    """(value, word) for a number option: out of range both ways, not finite, wrong type,
    a signed zero."""
    low, high, kind = ARGUMENT_RANGES.get(action.dest, (*CONTINUATION_RANGES["u_star"], "real"))
    name = "--" + OPTION_NAMES.get(action.dest, action.dest).replace("_", "-")
    if kind == "int":
        return [(str(int(high) + 1), name), (str(int(low) - 1), name), ("1.5", "invalid int")]
    above = high * 10 + 1 if math.isfinite(high * 10) else high
    below = low if kind == "open" else (low - 1 if low > -1 else low * 10 - 1)
    rows = [(repr(above), name), (repr(below), name), ("nan", name), ("inf", name),
            ("abc", "invalid float")]
    rows.append(("-0.0", "signed zero" if low <= 0 and kind != "open" else name))
    return rows


def rows() -> list[tuple[str, list[str], str | None]]:
    parser = build_parser()
    out = []
    for command, sub in sorted(parser.commands.items()):
        start = base(sub, command)
        for action in sub.options:
            kind = kind_of(action)
            if kind == "help" or not action.option_strings:
                continue
            option = action.option_strings[-1]
            rid = f"{command} {option}"
            if kind is None or (kind == "text" and action.dest not in TEXT_EXAMPLES):
                out.append((f"{rid}: undeclared", [], "declare a range, choices or check"))
                continue
            if action.required:           # given in ``start``: its valid row is the base
                prefix = [t for t in start]
                i = prefix.index(option)
                del prefix[i:i + 1 + len(example(action, command))]
            else:
                prefix = start
            needed = _satisfy(sub, command, action)
            valid = example(action, command)
            if action.unused:
                out.append((f"{rid} unused", [*prefix, option, *valid], "has no effect"))
                continue
            out.append((f"{rid} valid", [*prefix, *needed, option, *valid], None))
            for need in action.needs:
                if need.without:
                    other = _by_option(sub)[need.option]
                    bad = [*prefix, *needed, need.option,
                           *(need.values[:1] or example(other, command)), option, *valid]
                else:       # left out, or (where its default meets the need) another value
                    other = _by_option(sub)[need.option]
                    off = [c for c in other.choices or () if c not in need.values][:1] \
                        if need.values else []
                    bad = [*prefix, *_satisfy(sub, command, action, skip=need),
                           *([need.option, *off] if off else []), option, *valid]
                out.append((f"{rid} {'with' if need.without else 'without'} {need.option}",
                            bad, str(need)))
            if kind == "flag":
                out.append((f"{rid} with a value", [*prefix, *needed, f"{option}=1"],
                            "ignored explicit argument"))
                continue
            out.append((f"{rid} twice", [*prefix, *needed, option, *valid, option, *valid],
                        "twice"))
            if kind == "choice":
                out.append((f"{rid} unknown", [*prefix, *needed, option, "bogus"],
                            "invalid choice"))
            elif kind == "number":
                for value, word in _bad_numbers(action):
                    out.append((f"{rid} {value}", [*prefix, *needed, option, value,
                                                   *valid[1:]], word))
            elif kind == "text":
                _, bad, word = TEXT_EXAMPLES[action.dest]
                out.append((f"{rid} {bad!r}", [*prefix, *needed, option, bad], word))
            elif kind == "input":
                out.append((f"{rid} not its kind of file", [*prefix, *needed, option, "{text}"],
                            option if action.dest == "wing" else "not an MCAP file"))
            elif kind == "output":
                missing = [] if command == "paper" else [("{dir}/no/such/x.png",
                                                          "does not exist")]
                for path, word in [(UNWRITABLE, "cannot write"), *missing]:
                    out.append((f"{rid} {path}", [*prefix, *needed, option, path], word))
    return out
