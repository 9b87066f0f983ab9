"""Shared fixtures. DDS stays on loopback, each test gets its own domain and log folder.

Parallel runs (pytest-xdist, ``make test``): every test module is one xdist group, so a
module's fixtures are built once, on one worker, and modules run side by side. A module
that measures time (pacing, latency, loops through DDS) declares
``pytestmark = pytest.mark.serial``: all such modules form the group ``serial``, run one
after another on a single worker. A test or module may name its own group
(``pytest.mark.xdist_group``): the soak, three minutes mostly waiting, runs in a group of
its own beside the serial one.

The groups are handed to the workers longest first (``--no-loadscope-reorder`` keeps this
order): the soak, the serial group (second on the soak's worker), the groups with tests
marked ``slow``, those with tests between processes (``ros``), the rest. At the end of a parallel run each worker's
busy time and the slowest groups are printed, so that the critical path stays visible.
"""
from __future__ import annotations

import fcntl
import itertools
import os
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOMAIN_SPAN = int(os.environ.get("HARVESTER_SIM_TEST_DOMAINS", "10"))
"""How many domain ids a test run uses, from its ROS_DOMAIN_ID up (split among workers)."""
MAX_DOMAIN_ID = 232
"""The largest domain id Fast DDS maps to ports."""
SERIAL = "serial"
SOAK = "soak"


def pytest_collection_modifyitems(config, items):
    """The xdist group of each test: its own if it names one, ``serial`` if marked so, else
    its module (set before pytest-xdist's own hook, which reads the group, runs last); then
    the items ordered by :func:`_rank` of their group, longest first, so that the short
    groups fill the workers at the end."""
    for item in items:
        if not item.get_closest_marker("xdist_group"):
            group = SERIAL if item.get_closest_marker(SERIAL) else item.module.__name__
            item.add_marker(pytest.mark.xdist_group(group))
        item.user_properties.append(("xdist_group", _group(item)))
    ranks: dict = {}
    for item in items:
        group = _group(item)
        ranks[group] = min(ranks.get(group, 4), _rank(item, group))
    order = sorted(ranks, key=ranks.get)
    # pytest-xdist hands each worker two groups at the start, in turns: the serial group
    # goes second to the soak's worker, to follow the soak there, while the other workers
    # keep both cores busy
    if SERIAL in order:
        order.remove(SERIAL)
        order.insert(int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")), SERIAL)
    position = {group: k for k, group in enumerate(order)}
    items.sort(key=lambda item: position[_group(item)])


def _group(item) -> str:
    return str(item.get_closest_marker("xdist_group").args[0])


def _rank(item, group: str) -> int:
    """0 the soak, 1 the serial group, 2 a slow test, 3 a test between processes, 4 the
    rest: a group's rank is the smallest of its tests'."""
    if group == SOAK:
        return 0
    if group == SERIAL:
        return 1
    if item.get_closest_marker("slow"):
        return 2
    return 3 if item.get_closest_marker("ros") else 4


_busy: dict = defaultdict(float)       # worker -> seconds of setup, call and teardown
_groups: dict = defaultdict(float)     # xdist group -> seconds


def pytest_runtest_logreport(report):
    """Add up, in the controller of a parallel run, where the time of each report went."""
    worker = getattr(report, "node", None)
    if worker is None:
        return
    _busy[worker.gateway.id] += report.duration
    _groups[dict(report.user_properties).get("xdist_group", "?")] += report.duration


def pytest_terminal_summary(terminalreporter):
    """Each worker's busy seconds and the slowest groups (the critical path of the run)."""
    if not _busy:
        return
    write = terminalreporter.write_line
    terminalreporter.section("seconds per worker and per xdist group")
    write("busy: " + ", ".join(f"{w} {s:.0f} s" for w, s in sorted(_busy.items())))
    for group, seconds in sorted(_groups.items(), key=lambda kv: -kv[1])[:15]:
        write(f"{seconds:8.1f} s  {group}")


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
