"""Where the runs go: local worker processes, or an existing Dask distributed cluster.

Both pools take the same top-level task function and plain arguments and hand back futures
with ``result()``; ``completed`` yields them as they finish.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import uuid
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Protocol

CONNECT_TIMEOUT_S = 3.0


class SchedulerError(RuntimeError):
    """The Dask scheduler could not be reached."""


class Pool(Protocol):
    description: str

    def submit(self, name: str, fn: Callable[..., Any], *args: Any) -> Any: ...

    def completed(self, futures: Iterable[Any]) -> Iterator[Any]: ...

    def close(self, cancel: bool = False) -> None: ...


def _quiet_worker(log_dir: str | None) -> None:
    """Send a worker's C-level stdout and stderr (IPOPT and CasADi warnings) to a log file."""
    if log_dir is None:
        return
    path = Path(log_dir) / f"worker-{os.getpid()}.log"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)


class LocalPool:
    """``workers`` spawned processes on this machine (each builds its own solvers once)."""

    def __init__(self, workers: int, log_dir: Path | None = None) -> None:
        self.description = f"{workers} local worker process{'es' if workers > 1 else ''}"
        self._executor = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=mp.get_context("spawn"),
            initializer=_quiet_worker,
            initargs=(None if log_dir is None else str(log_dir),),
        )

    def submit(self, name: str, fn: Callable[..., Any], *args: Any) -> Future:
        return self._executor.submit(fn, *args)

    def completed(self, futures: Iterable[Future]) -> Iterator[Future]:
        return as_completed(list(futures))

    def close(self, cancel: bool = False) -> None:
        self._executor.shutdown(wait=not cancel, cancel_futures=cancel)


class DaskPool:
    """A Dask distributed cluster reached at ``address`` (tcp://HOST:PORT).

    Its workers need this package installed; one thread per worker is best (the solver's
    linear algebra is serialised within a process).
    """

    def __init__(self, address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
        from distributed import Client

        try:
            self._client = Client(address, timeout=timeout_s)
        except Exception as exc:  # OSError on timeout, ValueError/TypeError on a bad address
            raise SchedulerError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        threads = sum(self._client.nthreads().values())
        self.description = f"Dask scheduler {address} ({threads} worker threads)"
        self._tag = uuid.uuid4().hex[:8]

    def submit(self, name: str, fn: Callable[..., Any], *args: Any) -> Any:
        return self._client.submit(fn, *args, key=f"{name}-{self._tag}", pure=False)

    def completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        from distributed import as_completed as dask_completed

        return iter(dask_completed(list(futures)))

    def close(self, cancel: bool = False) -> None:
        self._client.close()


def open_pool(workers: int, scheduler: str | None, log_dir: Path | None) -> Pool:
    """The Dask pool when ``scheduler`` is given, else local processes."""
    if scheduler:
        return DaskPool(scheduler)
    return LocalPool(workers, log_dir)
