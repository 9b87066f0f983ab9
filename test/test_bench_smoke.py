"""Every benchmark runs (``bench/run.py --smoke``, as ``make bench-smoke``): each exits 0
and prints its figures, so that no benchmark breaks unnoticed. Nothing here asserts a
speed: the budgets are the benchmarks' own figures."""
from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import ROOT


@pytest.mark.slow
def test_every_benchmark_runs_and_prints_its_figures(ros_env):
    run = subprocess.run([sys.executable, str(ROOT / "bench" / "run.py"), "--smoke"],
                         env=ros_env, capture_output=True, text=True, timeout=600, cwd=ROOT)
    out = run.stdout
    assert run.returncode == 0, out[-3000:] + run.stderr[-3000:]
    scripts = sorted(p.name for p in (ROOT / "bench").glob("*.py")
                     if p.name != "run.py" and not p.name.startswith("_"))
    for name in scripts:
        section = out.split(f"== {name}\n", 1)[1].split(f"== {name}: exit", 1)[0]
        assert re.search(r"\d", section), f"{name} printed no figure:\n{section}"
        assert f"== {name}: exit 0" in out
    node = out.split("== node.py\n", 1)[1]
    for figure in ("% of a core (budget 5 %)", "node / probe", "node / ceiling",
                   "node / floor", "node / bare", "missed deadlines (budget 0)", "MB resident in all"):
        assert figure in node, figure
