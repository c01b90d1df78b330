"""Where Monte-Carlo chunks run: serially in this process, or on a Dask cluster (design §4).

A backend has a ``name`` and ``map(func, units)`` yielding ``func(unit)`` for every unit, in any
order; the engine files each result under its (point, chunk) key, so the order of completion never
shows in the numbers.

Dask (extra ``dask``): with no ``scheduler`` address a ``LocalCluster`` (worker processes, one
thread each) is started for the call and closed afterwards; with ``scheduler="tcp://host:8786"`` a
``Client`` attaches to a running cluster, which is never shut down by jostle.  ``distributed`` is
imported only here, inside functions.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from jostle.errors import ParameterError

__all__ = ["BACKENDS", "DaskBackend", "SerialBackend", "get_backend"]

#: Names accepted by :func:`get_backend`.
BACKENDS: tuple[str, ...] = ("serial", "dask")

U = TypeVar("U")
R = TypeVar("R")


@dataclass(frozen=True)
class SerialBackend:
    """Run the chunks one after another in this process."""

    name: str = "serial"

    def map(self, func: Callable[[U], R], units: Sequence[U]) -> Iterator[R]:
        """Yield ``func(u)`` for each unit, in order."""
        for u in units:
            yield func(u)


@dataclass(frozen=True)
class DaskBackend:
    """Run the chunks on Dask: a fresh LocalCluster by default, or an existing scheduler.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); jostle attaches and never shuts it
        down.  Default: start a ``LocalCluster`` for the call.
    n_workers : int, optional
        LocalCluster workers (default: ``os.cpu_count()``).
    processes : bool
        LocalCluster workers as processes (default) or threads in this process (faster to start;
        numpy releases the GIL only partly, so use it for tests).
    threads_per_worker : int
        Threads per LocalCluster worker (default 1: chunks are single-threaded numpy).
    malloc_trim_threshold : int or None
        ``MALLOC_TRIM_THRESHOLD_`` for the LocalCluster's worker processes (default 2**28 bytes),
        with ``MALLOC_MMAP_THRESHOLD_`` set to 32 MiB alongside.  ``distributed`` sets the trim
        threshold to 65536 to hand memory back to the OS quickly; that also freezes glibc's
        mmap threshold at 128 KiB, so every batch-sized numpy temporary is mapped, faulted in and
        unmapped again, which cuts the simulator's throughput two- to threefold (measured).
        ``None`` keeps distributed's settings.  For a cluster of your own, set the same variables
        in ``distributed.nanny.pre-spawn-environ``.
    """

    scheduler: str | None = None
    n_workers: int | None = None
    processes: bool = True
    threads_per_worker: int = 1
    malloc_trim_threshold: int | None = 2**28
    name: str = "dask"

    def __post_init__(self) -> None:
        if self.n_workers is not None and (isinstance(self.n_workers, bool)
                                           or not isinstance(self.n_workers, int)
                                           or self.n_workers < 1):
            raise ParameterError(f"n_workers={self.n_workers!r}: expected a positive integer")
        if self.threads_per_worker < 1:
            raise ParameterError(
                f"threads_per_worker={self.threads_per_worker!r}: expected a positive integer"
            )
        if self.scheduler is not None and not isinstance(self.scheduler, str):
            raise ParameterError(f"scheduler={self.scheduler!r}: expected an address string")

    def map(self, func: Callable[[U], R], units: Sequence[U]) -> Iterator[R]:
        """Submit every unit and yield results as they complete."""
        if not units:
            return
        from jostle._optional import require

        distributed = require("distributed")
        cluster = None
        if self.scheduler is None:
            dask = require("dask")
            env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}) or {})
            if self.malloc_trim_threshold is not None:
                env["MALLOC_TRIM_THRESHOLD_"] = int(self.malloc_trim_threshold)
                env["MALLOC_MMAP_THRESHOLD_"] = 2**25  # glibc's largest allowed value
            with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
                cluster = distributed.LocalCluster(
                    n_workers=self.n_workers or os.cpu_count() or 1,
                    threads_per_worker=self.threads_per_worker,
                    processes=self.processes,
                    dashboard_address=":0",  # a free port: None still takes 8787
                    silence_logs=logging.ERROR,
                )
            client = distributed.Client(cluster)
        else:
            # a few seconds to connect, not distributed's 30 s: a wrong address fails quickly
            client = distributed.Client(
                self.scheduler, timeout=os.environ.get("JOSTLE_DASK_CONNECT_TIMEOUT", "5s"))
        try:
            futures = client.map(func, list(units), pure=False)
            for fut in distributed.as_completed(futures):
                yield fut.result()
                fut.release()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def get_backend(backend: Any = "serial", *, scheduler: str | None = None,
                n_workers: int | None = None, processes: bool = True) -> Any:
    """Return a backend object for a name (``"serial"`` or ``"dask"``) or pass one through.

    Parameters
    ----------
    backend : str or backend object
        ``"serial"`` (default) or ``"dask"``; an object with ``name`` and ``map`` is returned as is.
    scheduler : str, optional
        Dask scheduler address; implies ``"dask"`` when given.
    n_workers : int, optional
        LocalCluster workers.
    processes : bool
        LocalCluster workers as processes (default).

    Raises
    ------
    ParameterError
        For an unknown name (listing the valid ones), or a scheduler with the serial backend.
    """
    if not isinstance(backend, str):
        if callable(getattr(backend, "map", None)) and hasattr(backend, "name"):
            return backend
        raise ParameterError(f"backend={backend!r}: expected one of {BACKENDS} or a backend object")
    if backend not in BACKENDS:
        raise ParameterError(f"backend={backend!r}: expected one of {', '.join(BACKENDS)}")
    if backend == "serial":
        if scheduler is not None:
            raise ParameterError(
                f"scheduler={scheduler!r} given with backend='serial'; use backend='dask'"
            )
        return SerialBackend()
    return DaskBackend(scheduler=scheduler, n_workers=n_workers, processes=processes)
