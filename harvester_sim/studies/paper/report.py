"""Writes a :class:`~.run.PaperRun` to a folder: every table as Markdown and CSV
(computed, paper, difference, whether the cell counts and why not), the five figures as
PNG, and ``REPORT.md`` tying them together and ending with the agreement count, the
cells that disagree and the cells shown but not counted.
"""
from __future__ import annotations

import csv
from pathlib import Path

from ...paper_values import load
from .cells import FORMULATION, NORMALISATION, Cell, Table

CAPTIONS = {
    "A": "Fig. A. Linear flutter boundary against load resistance, transducer on the plunge "
         "(left) and pitch (right) degree of freedom; the dashed line is the baseline.",
    "B": "Fig. B. Mean harvested power over the coupling / load-resistance plane at U* = 7, "
         "plunge (left) and pitch (right), on the common reference; grey cells have no "
         "converged limit cycle.",
    "C": "Fig. C. Four-state NROM against the NFOM over U*, Eq. (aexp) circles and "
         "Eq. (areproj) squares, basis at U* = 7; dashed lines mark the Hopf points.",
    "D": "Fig. D. Pitch, flap deflection and transducer voltage at U* = 7 during growth from "
         "rest (left) and on the settled limit cycle (right).",
    "E": "Fig. E. Growth rate and frequency of the flutter branch, ROM against FOM (left, "
         "centre), and limit-cycle pitch amplitude, NROM against NFOM (right).",
}

COLUMNS = ("cell", "paper", "computed", "difference", "agrees", "counted", "kind", "note")


def _file_stem(label: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in label)


def _counted_text(c: Cell) -> str:
    return "yes" if c.counted else f"no ({c.why})"


def _row(c: Cell) -> list[str]:
    return [c.name, c.paper, c.computed_text(), c.difference_text(),
            "yes" if c.agrees else "NO", _counted_text(c), c.kind, c.note]


def table_markdown(table: Table) -> str:
    """The cells of ``table`` as a Markdown table, its notes beneath."""
    lines = [f"| {' | '.join(COLUMNS)} |", "|" + "---|" * len(COLUMNS)]
    for c in table.cells:
        lines.append("| " + " | ".join(s.replace("|", "/") for s in _row(c)) + " |")
    lines += [f"\n{n}" for n in table.notes]
    return "\n".join(lines) + "\n"


def write_table(table: Table, out: Path) -> tuple[Path, Path]:
    """Write ``table`` as Markdown and CSV into ``out``; (md path, csv path)."""
    stem = out / _file_stem(table.label)
    md, cs = stem.with_suffix(".md"), stem.with_suffix(".csv")
    md.write_text(f"# {table.label}: {table.title}\n\n{table_markdown(table)}", encoding="utf-8")
    with cs.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(("table",) + COLUMNS + ("why",))
        for c in table.cells:
            w.writerow([c.table, c.name, c.paper,
                        "" if c.computed is None else repr(c.computed),
                        "" if c.difference is None else repr(c.difference),
                        c.agrees, c.counted, c.kind, c.note, c.why or ""])
    return md, cs


def _line(c: Cell, why: bool = False) -> str:
    """One cell as a list item; with ``why``, why it is not counted (and its note when it
    differs from the paper)."""
    extra = c.note
    if why:
        extra = f"{c.why}; {c.note}" if c.note and not c.agrees else c.why
    return (f"- {c.table} / {c.name}: paper {c.paper}, computed {c.computed_text()}"
            + (f" ({extra})" if extra else ""))


def write_report(run, out) -> Path:
    """Write tables, figures and REPORT.md into ``out`` (created); returns REPORT.md."""
    from ...plots import save_figures

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for table in run.tables.values():
        write_table(table, out)
    figures = save_figures(run.figures, out)
    summary = run.summary()
    uncounted = summary["uncounted"]

    parts = [f"# The paper, reproduced ({'quick set' if run.quick else 'full run'})\n",
             "Every number below is computed by `harvester-sim paper` beside the value the paper "
             "prints (read from `harvester_sim/data/paper_values.json`) and the difference "
             "(computed minus printed). A cell *agrees* when the computed value, rounded to the "
             "paper's printed digits, equals the printed value (a bound printed by the paper, "
             "such as \"within 1.8e-15\", agrees when the computed value does not exceed it).\n",
             "A cell *counts* when it is one distinct computed quantity against one printed "
             "number. Inputs (a parameter, a grid node the computation was asked to evaluate, "
             "the size of a grid), definitions (a closed form that restates a definition, an "
             "identity any correct implementation meets) and repeats (a quantity already "
             "counted, quoted again) are shown for reading, with the reason, but not counted.\n",
             "tab:coupling depends on an eigenvector normalisation that the paper does not state "
             "(doc/model.md): its cells are reported but marked *normalisation-dependent* "
             "and counted separately, not as mismatches of the formulation.\n",
             f"Wall time of this run: {run.wall_s:.1f} s"
             + (" (quick set; the full run is `harvester-sim paper --out DIR`)." if run.quick else ".")
             + " By part: " + ", ".join(f"{k} {v:.1f} s" for k, v in run.part_s.items()) + ".\n"]
    for table in run.tables.values():
        stem = _file_stem(table.label)
        counts = []
        for kind in (FORMULATION, NORMALISATION):
            counted = [c for c in table.cells if c.counted and c.kind == kind]
            if counted:
                counts.append(f"{sum(c.agrees for c in counted)} of {len(counted)} counted "
                              + ("cells" if kind == FORMULATION else f"{kind} cells") + " agree")
        shown = sum(not c.counted for c in table.cells)
        parts.append(f"## {table.label}: {table.title}\n\n" + "; ".join(counts)
                     + (f" ({shown} more shown, not counted)" if shown else "")
                     + f". Files: [{stem}.md]({stem}.md), [{stem}.csv]({stem}.csv).\n\n"
                     f"{table_markdown(table)}")
    if figures:
        parts.append("## Figures\n")
        for name, path in figures.items():
            parts.append(f"![{CAPTIONS[name]}]({path.name})\n\n{CAPTIONS[name]}\n")
    missing_figures = sorted(set(CAPTIONS) - set(figures))
    if missing_figures:
        parts.append("Figures not drawn: " + ", ".join(f"Fig. {n}" for n in missing_figures) + "\n")

    if run.left_out:
        parts.append("Left out of the quick set (known discrepancies, explained in the full run): "
                     + "; ".join(f"{c.table} / {c.name}" for c in run.left_out) + "\n")
    skipped = run.not_compared()
    if skipped:
        parts.append("## Numbers of the text not compared\n")
        parts += [f"- {k} (paper {load()['text'][k]['value']}): {why}" for k, why in skipped.items()]
        parts.append("")

    norm = summary["normalisation_dependent"]
    parts.append("## Agreement\n")
    parts.append(f"**{summary['cells_agree']} of {summary['cells_total']} cells agree with the "
                 f"paper to its printed digits** (counted cells; {uncounted['input']} inputs, "
                 f"{uncounted['definition']} definitions and {uncounted['repeat']} repeats are "
                 "shown but not counted, listed below).\n")
    if norm["cells_total"]:
        parts.append(f"Normalisation-dependent (tab:coupling, counted separately): "
                     f"{norm['cells_agree']} of {norm['cells_total']} agree.\n")
    form = [c for c in run.cells if c.kind != NORMALISATION]
    bad = [c for c in form if c.counted and not c.agrees]
    if bad:
        parts.append("Counted cells that do not agree:\n")
        parts += [_line(c) for c in bad]
        parts.append("")
    else:
        parts.append("Every counted cell agrees.\n")
    differ = [c for c in run.cells if c.counted and not c.agrees and c.kind == NORMALISATION]
    if differ:
        parts.append("Normalisation-dependent cells that differ (not counted above):\n")
        parts += [_line(c) for c in differ]
        parts.append("")
    shown = [c for c in run.cells if not c.counted]
    if shown:
        parts.append("Shown but not counted" + (" (those that differ from the paper are marked NO)"
                                               if any(not c.agrees for c in shown) else "") + ":\n")
        parts += [_line(c, why=True) + ("" if c.agrees else " NO") for c in shown]
        parts.append("")
    report = out / "REPORT.md"
    report.write_text("\n".join(parts), encoding="utf-8")
    return report
