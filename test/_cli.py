"""The command line as the tests run it: in this process, or as a command."""
from __future__ import annotations

import subprocess
import sys


def in_process(capsys, *argv):
    """(exit status, stdout, stderr) of ``harvester-sim ARGV`` run by its ``main`` here."""
    from harvester_sim.cli.main import main
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def as_command(*args):
    """``python -m harvester_sim.cli.main ARGS`` (a CompletedProcess, text)."""
    return subprocess.run([sys.executable, "-m", "harvester_sim.cli.main", *map(str, args)],
                          capture_output=True, text=True, timeout=300)
