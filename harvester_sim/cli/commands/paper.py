"""paper: every table and figure of the paper beside the printed values."""
from __future__ import annotations

from ..common import Progress, add_json, emit


def register(sub) -> None:
    p = sub.add_parser("paper", help="reproduce the paper's tables and figures into a folder")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for REPORT.md, the tables (Markdown, CSV) and the figures (PNG)")
    p.add_argument("--quick", action="store_true",
                   help="the reduced set for CI (well under a minute)")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run the power map on this Dask scheduler")
    add_json(p)
    p.set_defaults(func=run_paper)


def _out_dir(path: str):
    """The output folder, created now so a bad path fails before the long computation."""
    from pathlib import Path
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"cannot write the report to {path}: {exc.strerror or exc}") from None
    return out


def run_paper(args) -> int:
    from ...studies.executors import executor_for
    from ...studies.paper import reproduce, write_report

    out = _out_dir(args.out)

    # in this process unless a Dask scheduler is given (the march is batched already)
    with executor_for(workers=1, dask=args.dask) as executor:
        run = reproduce(args.quick, executor=executor, progress=Progress("paper"))
    report = write_report(run, out)
    summary = run.summary()

    def text():
        shown = summary["uncounted"]
        lines = [f"{summary['cells_agree']} of {summary['cells_total']} cells agree with the paper "
                 f"to its printed digits ({'quick set, ' if run.quick else ''}wall time "
                 f"{run.wall_s:.1f} s); report: {report}",
                 f"  shown, not counted: {shown['input']} inputs, {shown['definition']} "
                 f"definitions, {shown['repeat']} repeats"]
        lines += [f"  differs: {m['table']} / {m['cell']}: paper {m['paper']}, computed {m['computed']}"
                  for m in summary["mismatches"]]
        lines += [f"  not computed: {name}" for name in summary["not_computed"]]
        return "\n".join(lines)
    return emit(args, summary, text)
