""":class:`PaperRun`: the cells and figure data of one reproduction, and their count.

The parts of :func:`~harvester_sim.studies.paper.reproduce` add cells to the run's
tables and data to its figures; :meth:`PaperRun.finish` attaches the analysis of every
known discrepancy; :meth:`PaperRun.summary` counts the cells that count (see
:mod:`.cells`) and lists every cell.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ...paper_values import load
from .cells import DEFINITION, INPUT, NORMALISATION, REPEAT, Cell, Table
from .discrepancies import KNOWN_DISCREPANCIES, NOT_COMPARED

TEXT = "text"
TEXT_TITLE = "Numbers of the text (Sections 3-5)"


def text_key(cell: Cell) -> str:
    """The ``paper_values`` key of a text cell ("baseline_flutter (sec 5.2)" -> "baseline_flutter")."""
    return cell.name.split(" (sec")[0]


def _mismatch(c: Cell) -> dict:
    return {"table": c.table, "cell": c.name, "paper": c.paper, "computed": c.computed,
            "note": c.note}


def _count(cells: list[Cell]) -> dict:
    counted = [c for c in cells if c.counted]
    return {"cells_total": len(counted), "cells_agree": sum(c.agrees for c in counted),
            "mismatches": [_mismatch(c) for c in counted if not c.agrees]}


@dataclass
class PaperRun:
    """Everything :func:`reproduce` computed: tables (label -> Table), figure data
    (name -> dict, the input of :mod:`harvester_sim.plots`), the known discrepancies
    left out of a quick set, and timings."""

    quick: bool
    tables: dict[str, Table] = field(default_factory=dict)
    figures: dict[str, dict] = field(default_factory=dict)
    left_out: list[Cell] = field(default_factory=list)
    part_s: dict[str, float] = field(default_factory=dict)
    wall_s: float = 0.0

    def table(self, label: str, title: str = TEXT_TITLE) -> Table:
        """The table ``label``, created on first use."""
        if label not in self.tables:
            self.tables[label] = Table(label, title)
        return self.tables[label]

    def text(self, key: str, computed: float | None, *, table: str = TEXT, **kw) -> Cell:
        """A number of the paper's prose (``paper_values`` "text" entry ``key``), in the
        "text" table unless ``table`` names another."""
        entry = load()["text"][key]
        note = kw.pop("note", "") or entry.get("note", "")
        return self.table(table).add(f"{key} ({entry['where']})", entry["value"], computed,
                                     note=note, **kw)

    def find(self, table: str, name: str) -> Cell | None:
        """The cell ``name`` of ``table``, or None when this run did not make it."""
        return self.tables[table].find(name) if table in self.tables else None

    @property
    def cells(self) -> list[Cell]:
        """Every cell of every table."""
        return [c for t in self.tables.values() for c in t.cells]

    def finish(self) -> None:
        """Attach :data:`KNOWN_DISCREPANCIES` to the cells that differ: the reason joins
        the cell's note, except that the quick set leaves such counted cells out."""
        for table in self.tables.values():
            kept = []
            for c in table.cells:
                reason = KNOWN_DISCREPANCIES.get((c.table, text_key(c)))
                if reason is None or c.agrees:
                    kept.append(c)
                elif self.quick and c.counted:
                    self.left_out.append(c)
                else:
                    c.note = f"{c.note}; {reason}" if c.note else reason
                    kept.append(c)
            table.cells = kept

    def not_compared(self) -> dict[str, str]:
        """Numbers of the paper's prose that no cell of this run computes, with the reason."""
        done = {text_key(c) for c in self.cells + self.left_out}
        return {k: NOT_COMPARED.get(k, "not in the quick set" if self.quick else "not computed")
                for k in load()["text"] if k not in done}

    def summary(self) -> dict:
        """The ``--json`` payload of ``harvester-sim paper``.

        ``cells_total``/``cells_agree``/``mismatches`` count the counted formulation cells,
        ``normalisation_dependent`` the counted tab:coupling ones; ``cells`` lists every
        cell, counted or not (with ``why``), and ``uncounted`` how many of each reason.
        """
        cells = self.cells
        form = [c for c in cells if c.kind != NORMALISATION]
        norm = [c for c in cells if c.kind == NORMALISATION]
        return {
            **_count(form),
            "wall_s": self.wall_s,
            "quick": self.quick,
            "normalisation_dependent": _count(norm),
            "not_computed": [f"{c.table} / {c.name}" for c in cells if c.computed is None],
            "cells_shown": len(cells),
            "uncounted": {why: sum(c.uncounted == why for c in cells)
                          for why in (INPUT, DEFINITION, REPEAT)},
            "cells": [c.as_dict() for c in cells],
        }
