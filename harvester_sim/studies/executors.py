"""Executors for sweeps: in-process, local processes, or an existing Dask cluster.

Every sweep takes a ``concurrent.futures``-style executor (``submit`` returning futures
that ``concurrent.futures.as_completed`` understands). A Dask cluster provides one through
``Client.get_executor()``, so a study that outgrows one machine runs unchanged on a
distributed engine. Dask is imported only when an address is given.
"""
from __future__ import annotations

import os
import re
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager

_ADDRESS = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://\S+$")


def check_address(address: str) -> str:
    """``address`` checked: a Dask scheduler address tcp://host:port."""
    if not isinstance(address, str) or not _ADDRESS.match(address):
        raise ValueError(f"Dask scheduler address must look like tcp://host:port, got {address!r}")
    return address


def check_workers(workers) -> int:
    """``workers`` checked: an integer >= 1."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    return workers


def local_workers(workers: int | None = None) -> int:
    """The local worker processes of :func:`executor_for`: ``workers``, or one per CPU."""
    return check_workers((os.cpu_count() or 1) if workers is None else workers)


@contextmanager
def executor_for(workers: int | None = None, dask: str | None = None, timeout: float = 10.0):
    """Yield the executor of a sweep, closed on exit.

    ``dask`` (a scheduler address such as tcp://host:8786) -> the cluster's executor;
    else ``workers`` local processes (default: one per CPU); ``workers=1`` -> None, which
    the studies take as "run in this process".
    """
    if dask is not None:
        check_address(dask)
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("--dask needs the optional dependency dask[distributed]") from None
        try:
            client = Client(dask, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"cannot connect to the Dask scheduler at {dask}: {exc}") from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    workers = local_workers(workers)
    if workers == 1:
        yield None
        return
    from ..march.kernel import warm_up
    warm_up()  # forked workers inherit the compiled kernel
    with ProcessPoolExecutor(max_workers=workers) as executor:
        yield executor
