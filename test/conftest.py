"""Shared fixtures. DDS stays on loopback, each test gets its own domain and log folder.

Parallel runs (pytest-xdist, ``make test``): every test module is one xdist group, so a
module's fixtures are built once, on one worker, and modules run side by side. A module
that measures time (pacing, latency, loops through DDS, the soak) declares
``pytestmark = pytest.mark.serial``: all such modules form the group ``serial``, run one
after another on a single worker.
"""
from __future__ import annotations

import fcntl
import itertools
import os
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOMAIN_SPAN = int(os.environ.get("HARVESTER_SIM_TEST_DOMAINS", "10"))
"""How many domain ids a test run uses, from its ROS_DOMAIN_ID up (split among workers)."""
MAX_DOMAIN_ID = 232
"""The largest domain id Fast DDS maps to ports."""
SERIAL = "serial"


def pytest_collection_modifyitems(config, items):
    """The xdist group of each test: ``serial`` if marked so, else its module (set before
    pytest-xdist's own hook, which reads the group, runs last). Longest first, so that the
    short ones fill the workers at the end: the serial group, then the modules with tests
    between processes (marked ``ros``), then the rest."""
    between = {item.module.__name__ for item in items if item.get_closest_marker("ros")}
    for item in items:
        if item.get_closest_marker(SERIAL):
            item.add_marker(pytest.mark.xdist_group(SERIAL))
        elif not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
    items.sort(key=lambda item: (item.get_closest_marker(SERIAL) is None,
                                 item.module.__name__ not in between))


def worker_domains(base: int, span: int, worker: int, workers: int) -> list[int]:
    """The run's ids base .. base + span - 1, interleaved among ``workers``: those of
    ``worker`` (0-based)."""
    if not 0 < base <= MAX_DOMAIN_ID - span + 1:
        raise ValueError(f"ROS_DOMAIN_ID {base}: a test run needs {span} ids from it up, "
                         f"within 1..{MAX_DOMAIN_ID}")
    return list(range(base + worker, base + span, workers))


_domains = None
_locks = []


def _own_domains() -> itertools.cycle:
    """The domain ids of this pytest process, each held by an flock for the process's
    life (so a concurrent run whose ids overlap skips them instead of sharing them)."""
    global _domains
    if _domains is None:
        name = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
        workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
        base = int(os.environ.get("ROS_DOMAIN_ID") or 1)
        wanted = worker_domains(base, DOMAIN_SPAN, int(name.removeprefix("gw")), workers)
        folder = Path(tempfile.gettempdir()) / "harvester_sim_domains"
        folder.mkdir(exist_ok=True)
        held = []
        for domain in wanted:
            handle = open(folder / f"domain{domain}.lock", "w")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            _locks.append(handle)
            held.append(domain)
        if not held:
            raise RuntimeError(f"DDS domain ids {wanted} are all held by other test runs: "
                               "give this run another ROS_DOMAIN_ID")
        _domains = itertools.cycle(held)
    return _domains


@pytest.fixture
def ros_env(tmp_path):
    """Environment for a subprocess that uses DDS: own domain id, loopback only, temp logs."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next(_own_domains()))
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
