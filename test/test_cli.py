"""The command line's JSON contract and its error behaviour, run as a command."""
import json

import numpy as np
import pytest

from _cli import as_command
from harvester_sim.model import Harvester, jacobian

run = as_command


def test_modes_json():
    out = run("modes", "--u-star", "7", "--mounting", "plunge", "--chi", "0.2", "--r", "1", "--json")
    assert out.returncode == 0, out.stderr
    eig = json.loads(out.stdout)["eigenvalues"]
    assert len(eig) == 15 and {"re", "im", "type"} <= set(eig[0])
    assert [e["re"] for e in eig] == sorted((e["re"] for e in eig), reverse=True)
    assert eig[0]["type"] == "critical"
    assert len(json.loads(run("modes", "--mounting", "none", "--json").stdout)["eigenvalues"]) == 14


def test_flutter_json():
    out = json.loads(run("flutter", "--mounting", "pitch", "--chi", "0.5", "--r", "10", "--json").stdout)
    assert out["u_star_flutter"] == pytest.approx(7.998741, abs=1e-6)
    # (U*_F, omega_F) is a point of neutral stability: i omega_F is an eigenvalue of
    # A(U*_F), i.e. A - i omega_F I is singular (by SVD, not by the eigensolver the
    # command uses). Measured 7.8e-16; omega off by 1e-6 gives 3.7e-9.
    a = jacobian(out["u_star_flutter"], harvester=Harvester("pitch", 0.5, 10.0))
    sigma = np.linalg.svd(a - 1j * out["omega_flutter"] * np.eye(15), compute_uv=False)
    assert sigma[-1] < 1e-12 < sigma[-2]


def test_branch_json():
    out = json.loads(run("branch", "--u-star", "6.0", "7.0", "--json").stdout)
    assert [r["u_star"] for r in out["rows"]] == [6.0, 7.0]
    assert out["rows"][1]["growth_rate"] == pytest.approx(0.0200911, abs=1e-7)


def test_flutter_table_json_and_text():
    out = json.loads(run("flutter-table", "--json").stdout)
    assert len(out["rows"]) == 40 and out["baseline"] == pytest.approx(6.324592, abs=1e-6)
    assert {"mounting", "chi", "r", "u_star_flutter"} <= set(out["rows"][0])
    text = run("flutter-table").stdout
    assert "paper" in text and "6.3246" in text


@pytest.mark.parametrize("args", [
    ["modes", "--u-star", "0"], ["modes", "--u-star", "-2"], ["modes", "--u-star", "nan"],
    ["modes", "--r", "0"], ["modes", "--chi", "-1"], ["flutter", "--mounting", "wing"],
    ["modes", "--u-star", "abc"], ["nosuchcommand"],
])
def test_bad_input_one_line_exit_2(args):
    out = run(*args, "--json")
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in out.stderr
