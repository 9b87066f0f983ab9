"""Computed numbers beside the paper's printed ones: the cell and table of the paper report.

A :class:`Cell` is one printed number of the paper (read from ``paper_values``, never
typed here) and the value this formulation computes for it. Agreement is decided by
:meth:`harvester_sim.paper_values.Printed.agrees` (to the printed digits), except for
machine-precision figures the paper prints as a bound ("recovered to within 1.8e-15"),
which agree when the computed value does not exceed the bound.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..paper_values import Printed

#: kinds of cell; only "formulation" cells enter the agreement count
FORMULATION = "formulation"
NORMALISATION = "normalisation-dependent"


@dataclass
class Cell:
    """One printed number and its computed counterpart (None until computed)."""

    table: str
    cell: str
    paper: str
    computed: float | None = None
    kind: str = FORMULATION
    bound: bool = False          # paper prints an upper bound, not a value
    note: str = ""

    @property
    def printed(self) -> Printed:
        return Printed(self.paper)

    @property
    def agrees(self) -> bool:
        if self.computed is None or not math.isfinite(self.computed):
            return False
        if self.bound:
            return abs(self.computed) <= self.printed.value
        return self.printed.agrees(self.computed)

    @property
    def difference(self) -> float | None:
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
        d = self.difference
        if d is None:
            return ""
        return format(d, ".2e")

    def as_dict(self) -> dict:
        return {"table": self.table, "cell": self.cell, "paper": self.paper,
                "computed": self.computed, "difference": self.difference,
                "agrees": self.agrees, "kind": self.kind, "note": self.note}


@dataclass
class Table:
    """The cells of one paper table (or the text numbers), in the paper's order.

    ``missing`` names what could not be computed ("not computed: <which>"); its cells
    are still listed, with ``computed`` None, so they count against the agreement.
    """

    label: str
    title: str
    cells: list[Cell] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)

    def add(self, cell: str, paper: str, computed: float | None = None, **kw) -> Cell:
        c = Cell(self.label, cell, paper, None if computed is None else float(computed), **kw)
        self.cells.append(c)
        return c
