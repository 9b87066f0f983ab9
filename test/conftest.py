"""Shared fixtures. DDS stays on loopback, each test gets its own domain and log folder."""
from __future__ import annotations

import fcntl
import itertools
import os
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_domains = itertools.count()
DOMAIN_BLOCK = 25
DOMAIN_BLOCKS = 7
"""Domain ids 1..175 in blocks of 25, one block per pytest process on this machine (ids
176..232, also valid for Fast DDS, stay free for processes started by hand)."""
_lock = None


def _domain_base() -> int:
    """First domain id of the block this pytest process holds (an flock held for the
    process's life, so concurrent test runs never share a domain)."""
    global _lock
    if _lock is None:
        folder = Path(tempfile.gettempdir()) / "harvester_sim_domains"
        folder.mkdir(exist_ok=True)
        for block in range(DOMAIN_BLOCKS):
            handle = open(folder / f"block{block}.lock", "w")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            _lock = (handle, 1 + block * DOMAIN_BLOCK)
            break
        else:
            raise RuntimeError(f"all {DOMAIN_BLOCKS} blocks of DDS domain ids are held by "
                               "other test runs")
    return _lock[1]


@pytest.fixture
def ros_env(tmp_path):
    """Environment for a subprocess that uses DDS: own domain id, loopback only, temp logs."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(_domain_base() + next(_domains) % DOMAIN_BLOCK)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_LOG_DIR"] = str(tmp_path / "roslog")
    prefix = str(Path(sys.prefix))
    env["AMENT_PREFIX_PATH"] = prefix + (":" + env["AMENT_PREFIX_PATH"] if env.get("AMENT_PREFIX_PATH") else "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture(scope="session")
def optima():
    """The offline optimum load at U* = 7 and 7.5 (plunge, chi = 1), computed once."""
    from harvester_sim.studies.optimum_load import optimum_load
    return {u: optimum_load(u, "plunge", 1.0, points=3) for u in (7.0, 7.5)}
