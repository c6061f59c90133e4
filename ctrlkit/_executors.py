"""Executors for :func:`ctrlkit.compare` and :func:`ctrlkit.sweep` beyond the local process pool.

Any :class:`concurrent.futures.Executor` runs a Monte Carlo's tasks (``compare(..., executor=...)``); this
module only adds the Dask one, behind the optional ``[dask]`` extra (``import ctrlkit`` never imports dask).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from concurrent.futures import Executor
from typing import Any

__all__ = ["dask_executor"]

#: Dask's nannies start workers with MALLOC_TRIM_THRESHOLD_=65536, which also freezes glibc's mmap threshold
#: at 128 KiB: every temporary array of a chunk (16,384 doubles) is then mmap'ed and unmapped, and the engine
#: runs 3-4 times slower (measured: 2.2 s against 0.6 s for 50,000 RTOC trials). Serving allocations below
#: 16 MiB from the heap restores the speed; workers started by hand want the same variable.
WORKER_ENV = {"MALLOC_MMAP_THRESHOLD_": str(16 * 2**20)}
#: The one line shown when dask is missing.
INSTALL_HINT = "running on Dask needs dask.distributed: python -m pip install 'ctrlkit[dask]'"


@contextlib.contextmanager
def dask_executor(address: str = "local", **cluster_options: Any) -> Iterator[Executor]:
    """A :class:`concurrent.futures.Executor` on a Dask cluster, closed on leaving the ``with`` block.

    Parameters
    ----------
    address : str, default "local"
        ``"local"`` starts a ``distributed.LocalCluster`` with one single-threaded worker process per core;
        anything else is a running scheduler's address (``"tcp://host:8786"``) that a ``Client`` connects
        to. Workers must be able to import ctrlkit; start them with ``MALLOC_MMAP_THRESHOLD_=16777216``
        in their environment (see :data:`WORKER_ENV`), or the engine runs 3-4 times slower on them.
    **cluster_options
        Passed to ``LocalCluster`` (only with ``"local"``), e.g. ``n_workers=2``.

    Yields
    ------
    concurrent.futures.Executor
        ``Client.get_executor()``: give it to :func:`ctrlkit.compare` or :func:`ctrlkit.sweep`.

    Raises
    ------
    ImportError
        dask.distributed is not installed (one line: ``python -m pip install 'ctrlkit[dask]'``).

    Examples
    --------
    >>> import ctrlkit as ck
    >>> with ck.dask_executor("local", n_workers=1) as ex:  # doctest: +SKIP
    ...     res = ck.compare(["pv"], ck.Scenario(trials=10_000), executor=ex)
    """
    if not isinstance(address, str) or not address:
        raise ValueError(
            f"address must be 'local' or a scheduler address like 'tcp://host:8786', got {address!r}"
        )
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    cluster = None
    if address == "local":
        import dask.config

        options = {"n_workers": os.cpu_count() or 1, "threads_per_worker": 1, "processes": True}
        options.update(cluster_options)
        options.setdefault("dashboard_address", ":0")  # any free port: never clash with a running one
        # set before the worker processes start (glibc reads it once); the nannies' ``env`` comes too late
        spawn_env = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_ENV}
        with dask.config.set({"distributed.nanny.pre-spawn-environ": spawn_env}):
            cluster = LocalCluster(**options)
        client = Client(cluster)
    else:
        if cluster_options:
            raise TypeError(
                f"dask_executor got {', '.join(sorted(cluster_options))}: cluster options only apply to "
                "address='local'"
            )
        client = Client(address)
    try:
        yield client.get_executor()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
