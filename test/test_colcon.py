"""The colcon route of issue 5: `colcon build` lays the package out for `ros2 run`.

The package source is copied to a temporary folder and built there (build/, install/
and log/ never appear in the repository); the layout is checked with
ament_index_python and the installed ``sim`` executable is started from it.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ros_harness import NodeProcess

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("setup.py", "setup.cfg", "package.xml", "resource", "config", "harvester_sim")
colcon = Path(sys.prefix) / "bin" / "colcon"
pytestmark = pytest.mark.skipif(not colcon.exists(), reason="colcon is not installed")


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    """colcon build of a copy of the package; the install/harvester_sim prefix."""
    base = tmp_path_factory.mktemp("colcon")
    src = base / "src" / "harvester_sim"
    src.mkdir(parents=True)
    for name in SOURCES:
        (shutil.copytree if (ROOT / name).is_dir() else shutil.copy2)(
            ROOT / name, src / name,
            **({"ignore": shutil.ignore_patterns("__pycache__")} if (ROOT / name).is_dir() else {}))
    out = subprocess.run([str(colcon), "--log-base", str(base / "log"), "build",
                          "--base-paths", str(base / "src"), "--build-base", str(base / "build"),
                          "--install-base", str(base / "install")],
                         cwd=base, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return base / "install" / "harvester_sim"


def test_layout_in_the_ament_index(install, monkeypatch):
    from ament_index_python import packages
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(install))
    assert Path(packages.get_package_prefix("harvester_sim")) == install
    share = Path(packages.get_package_share_directory("harvester_sim"))
    assert (share / "package.xml").is_file()
    assert (share / "config" / "harvester_sim.yaml").is_file()
    sim = install / "lib" / "harvester_sim" / "sim"
    assert sim.is_file() and sim.stat().st_mode & 0o111           # what `ros2 run` executes


def test_the_installed_executable_runs(install, ros_env, tmp_path):
    env = dict(ros_env)
    site = next((install / "lib").glob("python3*/site-packages"))
    env["PYTHONPATH"] = str(site)          # as the colcon setup hooks would set it
    env["AMENT_PREFIX_PATH"] = f"{install}:{env['AMENT_PREFIX_PATH']}"
    code = "import harvester_sim; print(harvester_sim.__file__)"
    where = subprocess.run([sys.executable, "-c", code],
                           env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert Path(where.stdout.strip()).is_relative_to(install), where.stdout + where.stderr
    config = install / "share" / "harvester_sim" / "config" / "harvester_sim.yaml"
    sim = install / "lib" / "harvester_sim" / "sim"
    node = NodeProcess(env, {"log_path": ""}, tmp_path, executable=sim,
                       extra=["--params-file", str(config)])
    try:
        node.wait_started()
    finally:
        assert node.stop() == 0, node.output
