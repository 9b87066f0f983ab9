"""The colcon route end to end, with only what package.xml declares.

A fresh virtual environment stands for a ROS 2 Jazzy machine after ``rosdep install``:
each ``exec_depend`` key of package.xml is installed as the PyPI distribution it maps to
here (the Jazzy wheels, pinned to the versions this environment runs), plus colcon, and
nothing else: no requirements.txt, no test tools. The package source is copied into a
temporary workspace and built with ``colcon build``; the installed ``sim`` is started the
way ``ros2 run`` starts it (after sourcing ``install/setup.sh``) with its default log, and
the installed ``harvester-sim info`` reads that log back.
"""
from __future__ import annotations

import importlib.metadata
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("setup.py", "setup.cfg", "package.xml", "resource", "config", "harvester_sim")
ROS_WHEEL = {"rclpy": "ros-jazzy-rclpy[fastrtps]"}
"""rosdep keys of ROS packages whose wheel name is not ros-<key with dashes>."""
PYTHON_KEYS = {"python3-numpy": "numpy", "python3-scipy": "scipy",
               "python3-matplotlib": "matplotlib", "python3-yaml": "pyyaml",
               "python3-numba": "numba", "mcap-ros2-support": "mcap-ros2-support"}
"""The other rosdep keys (rosdep/python.yaml) and the PyPI distribution each installs."""
BUILD_TOOLS = ("colcon-core", "colcon-ros", "colcon-python-setup-py", "setuptools")


def declared(kind: str = "exec_depend") -> list[str]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return [e.text.strip() for e in root.iter() if e.tag in (kind, "depend")]


def pinned(distribution: str) -> str:
    """``name==version`` with the version this environment runs (the Jazzy set)."""
    name = distribution.split("[")[0]
    return f"{distribution}=={importlib.metadata.version(name)}"


def requirement(key: str) -> str:
    """The pip requirement a rosdep key stands for on this machine."""
    if key in PYTHON_KEYS:
        return pinned(PYTHON_KEYS[key])
    if key.startswith("python3-") or "-" in key:
        raise AssertionError(f"package.xml declares {key!r}: add its PyPI distribution to "
                             "PYTHON_KEYS (what rosdep installs for it)")
    return pinned(ROS_WHEEL.get(key, "ros-" + key.replace("_", "-")))


def test_every_declared_key_has_a_rosdep_rule():
    """What package.xml declares is what rosdep can resolve: the ROS packages and the
    python.yaml keys above; mcap, without a key, comes with mcap-ros2-support."""
    keys = declared()
    assert "mcap-ros2-support" in keys and "builtin_interfaces" in keys
    for key in keys:
        requirement(key)
    requires = importlib.metadata.requires("mcap-ros2-support") or []
    assert any(r.split()[0].startswith("mcap") and "ros2" not in r for r in requires)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """(venv, workspace) after installing the declared dependencies and colcon build."""
    base = tmp_path_factory.mktemp("colcon")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    reqs = sorted({requirement(key) for key in declared()} | {pinned(t) for t in BUILD_TOOLS})
    # --no-compile: the imports compile what they use, not every module of numpy, scipy,
    # matplotlib and numba up front
    pip = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet",
                          "--disable-pip-version-check", "--no-compile", *reqs],
                         capture_output=True, text=True, timeout=1800)
    assert pip.returncode == 0, pip.stdout + pip.stderr
    ws = base / "ws"
    src = ws / "src" / "harvester_sim"
    src.mkdir(parents=True)
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(ROOT / name, src / name)
    build = subprocess.run([str(venv / "bin" / "colcon"), "build"], cwd=ws, env=_env(venv),
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout + build.stderr
    return venv, ws


def _env(venv: Path, ros_env: dict | None = None) -> dict:
    """A shell as after ``source /opt/ros/jazzy/setup.bash``: the ROS prefix is the venv."""
    env = {k: v for k, v in (ros_env or os.environ).items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "AMENT_PREFIX_PATH")}
    env["PATH"] = f"{venv / 'bin'}:{env.get('PATH', '/usr/bin:/bin')}"
    env["AMENT_PREFIX_PATH"] = str(venv)
    return env


def _sourced(ws: Path, command: str) -> list[str]:
    return ["bash", "-c", f". {ws / 'install' / 'setup.sh'} && {command}"]


def test_layout_in_the_ament_index(workspace):
    venv, ws = workspace
    code = ("from ament_index_python.packages import get_package_prefix, "
            "get_package_share_directory as share; import harvester_sim; "
            "print(get_package_prefix('harvester_sim')); print(share('harvester_sim')); "
            "print(harvester_sim.__file__)")
    out = subprocess.run(_sourced(ws, f"python3 -c \"{code}\""), env=_env(venv),
                         cwd=ws.parent, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    prefix, share, module = (Path(line) for line in out.stdout.split())
    install = ws / "install" / "harvester_sim"
    assert prefix == install and module.is_relative_to(install)
    assert (share / "package.xml").is_file() and (share / "config" / "harvester_sim.yaml").is_file()
    for name in ("sim", "mppt", "flap_damper"):                   # what `ros2 run` executes
        program = install / "lib" / "harvester_sim" / name
        assert program.is_file() and program.stat().st_mode & 0o111, name


def test_the_installed_sim_runs_and_logs_with_only_the_declared_dependencies(
        workspace, ros_env, tmp_path):
    venv, ws = workspace
    install = ws / "install" / "harvester_sim"
    config = install / "share" / "harvester_sim" / "config" / "harvester_sim.yaml"
    sim = install / "lib" / "harvester_sim" / "sim"
    env = _env(venv, ros_env)
    proc = subprocess.Popen(_sourced(ws, f"exec {sim} --ros-args --params-file {config} "
                                         "-p real_time_factor:=0.0"),
                            env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        # the first status line ("tau N, U* ...", 10 s in) shows the march under way,
        # however slowly this machine runs it
        deadline = time.monotonic() + 90
        while not any(re.search(r"tau \d+, U\*", line) for line in lines):
            line = proc.stdout.readline()
            assert line and time.monotonic() < deadline, "".join(lines)
            lines.append(line)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0, "".join(lines) + proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    bags = list((tmp_path / "runs").iterdir())                # the default log: a bag folder
    assert len(bags) == 1 and (bags[0] / "metadata.yaml").is_file(), bags
    info = subprocess.run(_sourced(ws, f"{install / 'lib' / 'harvester_sim' / 'harvester-sim'} "
                                       f"info {bags[0]} --json"),
                          env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert info.returncode == 0, info.stderr
    import json
    summary = json.loads(info.stdout)
    assert summary["complete"] and summary["topics"]["/voltage"]["count"] > 10
