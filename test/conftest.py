"""Shared fixtures. DDS stays on loopback, each test gets its own domain and log folder."""
from __future__ import annotations

import itertools
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_domains = itertools.count()


def _domain_base() -> int:
    # one block of 40 domain ids per pytest process (0..231 are valid for Fast DDS)
    return 1 + (os.getpid() % 4) * 40


@pytest.fixture
def ros_env(tmp_path):
    """Environment for a subprocess that uses DDS: own domain id, loopback only, temp logs."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(_domain_base() + next(_domains) % 40)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_LOG_DIR"] = str(tmp_path / "roslog")
    prefix = str(Path(sys.prefix))
    env["AMENT_PREFIX_PATH"] = prefix + (":" + env["AMENT_PREFIX_PATH"] if env.get("AMENT_PREFIX_PATH") else "")
    env["PYTHONUNBUFFERED"] = "1"
    return env
