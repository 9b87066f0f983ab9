"""One printed number beside its computed counterpart, and whether it counts.

A :class:`Cell` is one number the paper prints (read from ``paper_values``, never typed
here) and the value this formulation computes for it. Agreement is decided by
:meth:`harvester_sim.paper_values.Printed.agrees` (to the printed digits), except for
rounding-level figures the paper prints as a bound ("recovered to within 1.8e-15"),
which agree when the computed value does not exceed the bound.

A cell *counts* in the agreement when it is one distinct computed quantity against one
printed number. Three kinds are shown for reading but not counted, each with its reason:

* ``input``: the printed number is something the computation is given, not a result
  (a parameter, a grid node it was asked to evaluate, the size of its grid);
* ``definition``: a closed form that restates a definition, or a value that holds by
  construction for any correct implementation (an identity, a rounding-level bound);
* ``repeat``: the same computed quantity as an earlier counted cell (the paper quotes
  a table entry again in its text, or prints one quantity in two places).

Derived quantities the paper prints in their own right (a shift in per cent, a ratio,
the location of an extreme) are distinct quantities and count.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ...paper_values import Printed

#: kinds of cell; the two are counted separately
FORMULATION = "formulation"
NORMALISATION = "normalisation-dependent"

#: reasons a cell is not counted
INPUT = "input"
DEFINITION = "definition"
REPEAT = "repeat"


@dataclass(eq=False)
class Cell:
    """One printed number and its computed counterpart (None when not computed).

    ``uncounted`` is None for a counted cell, else "input" or "definition" with
    ``reason`` saying why; a repeat names the cell it repeats in ``repeat_of``.
    """

    table: str
    name: str
    paper: str
    computed: float | None = None
    kind: str = FORMULATION
    bound: bool = False          # paper prints an upper bound, not a value
    note: str = ""
    uncounted: str | None = None
    reason: str = ""
    repeat_of: Cell | None = None

    def __post_init__(self):
        if self.repeat_of is not None:
            self.uncounted = REPEAT
        if self.uncounted not in (None, INPUT, DEFINITION, REPEAT):
            raise ValueError(f"a cell is uncounted as input, definition or repeat, not {self.uncounted!r}")
        if self.uncounted in (INPUT, DEFINITION) and not self.reason:
            raise ValueError(f"{self.table} / {self.name}: an uncounted cell needs its reason")
        if self.uncounted == REPEAT and self.repeat_of is None:
            raise ValueError(f"{self.table} / {self.name}: a repeat names the cell it repeats")

    @property
    def counted(self) -> bool:
        """True when the cell counts in the agreement summary."""
        return self.uncounted is None

    @property
    def original(self) -> Cell:
        """The counted cell this one repeats (itself when it is not a repeat)."""
        cell = self
        while cell.repeat_of is not None:
            cell = cell.repeat_of
        return cell

    @property
    def why(self) -> str | None:
        """None for a counted cell; else "input: ...", "definition: ..." or "repeat of
        <table> / <cell>[: ...]"."""
        if self.uncounted is None:
            return None
        if self.uncounted == REPEAT:
            head = f"repeat of {self.original.table} / {self.original.name}"
        else:
            head = self.uncounted
        return f"{head}: {self.reason}" if self.reason else head

    @property
    def printed(self) -> Printed:
        """The paper's value as printed."""
        return Printed(self.paper)

    @property
    def agrees(self) -> bool:
        """True when the computed value agrees with the printed one to its digits (within it,
        for a bound)."""
        if self.computed is None or not math.isfinite(self.computed):
            return False
        if self.bound:
            return abs(self.computed) <= self.printed.value
        return self.printed.agrees(self.computed)

    @property
    def difference(self) -> float | None:
        """Computed less printed, or None without a computed value."""
        if self.computed is None or not math.isfinite(self.computed):
            return None
        return self.computed - self.printed.value

    def computed_text(self) -> str:
        """The computed value to two more digits than the paper prints."""
        if self.computed is None:
            return "not computed"
        if not math.isfinite(self.computed):
            return str(self.computed)
        p = self.printed
        if p.scientific or self.bound:
            return format(self.computed, f".{(p.significant or 2) + 1}e")
        return format(self.computed, f"+.{p.decimals + 2}f" if self.paper.startswith("+")
                      else f".{p.decimals + 2}f")

    def difference_text(self) -> str:
        """The difference for a table, empty without one."""
        d = self.difference
        return "" if d is None else format(d, ".2e")

    def as_dict(self) -> dict:
        """The cell as ``paper --json`` lists it."""
        out = {"table": self.table, "name": self.name, "printed": self.paper,
               "computed": self.computed, "difference": self.difference,
               "agrees": self.agrees, "counted": self.counted, "kind": self.kind,
               "note": self.note}
        if not self.counted:
            out["why"] = self.why
        return out


@dataclass
class Table:
    """The cells of one paper table (or of the text numbers), in the paper's order."""

    label: str
    title: str
    cells: list[Cell] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, name: str, paper: str, computed: float | None = None, **kw) -> Cell:
        """Add the cell ``name`` with the paper's value and the computed one."""
        c = Cell(self.label, name, paper, None if computed is None else float(computed), **kw)
        self.cells.append(c)
        return c

    def find(self, name: str) -> Cell | None:
        """The cell called ``name``, or None when this run did not make it."""
        return next((c for c in self.cells if c.name == name), None)
