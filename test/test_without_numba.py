"""numba is optional: with its import blocked every sub-command runs (the numpy fallbacks
of march/kernel.py and orbits/flow.py) and gives what the compiled kernels give."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import pytest

from _runlog import write_run_log
from harvester_sim.cli.main import main

BLOCK = "import sys; sys.modules['numba'] = None\n"
FALLBACKS = {"march.kernel": "_advance_numpy", "orbits.flow": "_rk4_numpy"}
"""The numpy fallbacks (module of harvester_sim: function) that stand for the kernels."""
RUNNER = BLOCK + r"""
import contextlib, importlib, io, json
from harvester_sim.cli.main import main
from harvester_sim.march.kernel import HAVE_NUMBA
assert not HAVE_NUMBA
used = set()
def counted(module, name):
    function = getattr(module, name)
    def call(*args, **kwargs):
        used.add(name)
        return function(*args, **kwargs)
    setattr(module, name, call)
for module, name in json.loads(sys.argv[2]).items():
    counted(importlib.import_module("harvester_sim." + module), name)
for argv in json.loads(sys.argv[1]):
    out, err = io.StringIO(), io.StringIO()
    used.clear()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    print(json.dumps({"argv": argv, "code": code, "out": out.getvalue(), "err": err.getvalue(),
                      "fallbacks": sorted(used)}))
"""

COMMANDS = [
    ["modes", "--u-star", "7"], ["flutter", "--mounting", "pitch", "--chi", "0.5", "--r", "10"],
    ["flutter-table"], ["branch", "--u-star", "6.5", "7.5"],
    ["lco", "--u-star", "7"], ["lco", "--u-star", "7", "--model", "nrom", "--compare"],
    ["lco", "--u-star", "7.5", "--method", "shooting"],
    ["branch-lco", "--to", "6.6"],
    ["power-map", "--chi", "0.2", "0.5", "--r", "1", "10", "--workers", "1"],
    ["rom-table", "--u-star", "7"], ["basis-table", "--basis", "critical,second"],
    ["rom-linear"], ["coupling-table", "--u-star", "7"], ["rom-voltage"],
]
"""Every analysis sub-command (the log commands below, paper and node separately)."""


def _close(a, b, path="") -> None:
    """Equal structures, floats to 1e-7 relative (rounding of a different summation order
    through long marches and Newton iterations)."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert math.isclose(a, b, rel_tol=1e-7, abs_tol=1e-12), (path, a, b)
    else:
        assert a == b, (path, a, b)


@pytest.fixture(scope="module")
def small_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("nonumba") / "both.mcap"
    write_run_log(path, [(7.0, 20000)], record_every=10, omega_alpha=10.0)
    return path


def test_every_sub_command_runs_without_numba_and_agrees(small_log, capsys):
    commands = [c + ["--json"] for c in COMMANDS] + [["info", str(small_log), "--json"],
                                                    ["compare", str(small_log), "--json"]]
    done = subprocess.run([sys.executable, "-c", RUNNER, json.dumps(commands),
                           json.dumps(FALLBACKS)], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    results = [json.loads(line) for line in done.stdout.splitlines()]
    assert [r["argv"] for r in results] == commands
    # both fallbacks ran; a command that ran neither computed what it does with numba
    assert set().union(*(r["fallbacks"] for r in results)) == set(FALLBACKS.values())
    from harvester_sim.march.kernel import HAVE_NUMBA
    for result in results:
        assert result["code"] == 0 and "Traceback" not in result["err"], result
        blocked = json.loads(result["out"])
        if HAVE_NUMBA and result["fallbacks"]:  # the same command with the compiled kernels
            assert main(result["argv"]) == 0
            _close(blocked, json.loads(capsys.readouterr().out), " ".join(result["argv"][:1]))


@pytest.mark.slow
@pytest.mark.xdist_group("without_numba_paper")     # beside the sub-commands, not after them
def test_paper_quick_runs_without_numba(tmp_path):
    code = BLOCK + "from harvester_sim.cli.main import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run([sys.executable, "-c", code, "paper", "--quick", "--out",
                           str(tmp_path / "out"), "--json"], capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["cells_total"] > 0
    assert (tmp_path / "out" / "REPORT.md").is_file()


@pytest.mark.ros
def test_the_node_runs_and_logs_without_numba(ros_env, tmp_path):
    from std_msgs.msg import Float64

    from harvester_sim.logs import read_log
    from ros_harness import Probe
    code = BLOCK + "from harvester_sim.ros.node import main; sys.exit(main(sys.argv))"
    proc = subprocess.Popen([sys.executable, "-c", code, "--ros-args", "-p",
                             "real_time_factor:=0.0", "-p", "log_path:=run.mcap"],
                            env=ros_env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    probe = None
    try:
        deadline = time.monotonic() + 30
        line = ""
        while "marching" not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()
            assert line or proc.poll() is None, "the node exited"
        probe = Probe(ros_env)
        voltage = probe.record(Float64, "/voltage")
        probe.spin_until(lambda: len(voltage) > 10, 30.0, "/voltage")   # so > 10 are logged
        proc.send_signal(signal.SIGINT)
        assert proc.wait(20) == 0
    finally:
        if probe is not None:
            probe.close()
        if proc.poll() is None:
            proc.kill()
    log = read_log(tmp_path / "run.mcap")
    assert log.complete and len(log.decode("/voltage")) > 10
