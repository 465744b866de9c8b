"""Where many independent runs execute: in this process, or on a Dask cluster.

Experiments, probe datasets and campaigns hand `Engine.map` a function and its argument for
every task; the engine yields (index, result) as tasks finish, in whatever order they finish,
and the caller puts results back in order or writes them as they come. With one worker and
no scheduler everything runs here, one task after another, and Dask is not needed. Otherwise
the engine is Dask's distributed scheduler: a `LocalCluster` of `workers` processes (one
thread each: the walk is pure Python and holds the GIL), or an existing cluster at
`scheduler` (`tcp://HOST:PORT`, started with `dask scheduler` and `dask worker`). Workers
only compute; the client writes every file. Where Dask is not installed (it is the optional
extra `bt_probe[dask]`), `workers` local processes still run (a `ProcessPoolExecutor`); only
`scheduler` needs Dask.

Functions and arguments must be importable and plain data (our own task payloads: dicts,
numbers, strings): a Dask worker imports bt_probe to run them.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from bt_probe.errors import BtProbeError, RunError

#: pip extra that brings the distributed engine.
EXTRA = "bt_probe[dask]"


@dataclass(frozen=True)
class EngineSpec:
    """How to run tasks: `workers` local processes, or the cluster at `scheduler`."""

    workers: int = 1
    scheduler: str | None = None

    @property
    def distributed(self) -> bool:
        return self.scheduler is not None or self.workers > 1

    def check(self) -> EngineSpec:
        """This spec, if this machine can run it: a scheduler needs Dask (one line if not)."""
        if self.scheduler is not None and not _has_distributed():
            _import_distributed()  # raises the one-line RunError
        return self

    def describe(self) -> str:
        if self.scheduler:
            return f"dask scheduler {self.scheduler}"
        if self.workers > 1:
            return f"dask LocalCluster of {self.workers} worker processes"
        return "this process"


class TaskError(RunError):
    """A task raised on a worker; the message names the task and the error's first line."""


class Engine:
    """Runs tasks per an `EngineSpec`; a context manager that owns its cluster, if any."""

    def __init__(self, spec: EngineSpec) -> None:
        self.spec = spec
        self._client: Any = None
        self._cluster: Any = None
        self._pool: Any = None
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> Engine:
        if self.spec.distributed and self.spec.scheduler is None and not _has_distributed():
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            # spawn, not fork: the parent may hold threads (a progress bar's) and PyBullet
            ctx = multiprocessing.get_context("spawn")
            self._pool = ProcessPoolExecutor(self.spec.workers, mp_context=ctx)
            self._stack.callback(self._pool.shutdown, cancel_futures=True)
        elif self.spec.distributed:
            distributed = _import_distributed()
            if self.spec.scheduler:
                try:
                    self._client = distributed.Client(self.spec.scheduler, timeout="10s")
                except OSError as e:
                    raise RunError(
                        f"--scheduler {self.spec.scheduler}: cannot reach it ({e})"
                    ) from None
            else:
                import dask

                # Workers' statistical profiler samples the walk's stack every 10 ms: a cost
                # for nobody here (no dashboard), so it is off in the cluster we start.
                # The scheduler's HTTP endpoint (health, metrics; no dashboard here) moves to a
                # free port when 8787 is taken, as by another campaign: nothing to warn about.
                with (
                    dask.config.set({"distributed.worker.profile.enabled": False}),
                    warnings.catch_warnings(),
                ):
                    warnings.filterwarnings("ignore", "Port .* is already in use")
                    self._cluster = distributed.LocalCluster(
                        n_workers=self.spec.workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=50,
                    )
                self._client = distributed.Client(self._cluster)
            self._stack.callback(self._close)
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def _close(self) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def describe(self) -> str:
        """What runs the tasks, as it is (a pool stands in for Dask where Dask is missing)."""
        if self._pool is not None:
            return f"a pool of {self.spec.workers} local processes (Dask not installed)"
        return self.spec.describe()

    @property
    def workers(self) -> int:
        """How many workers run tasks now (1 here)."""
        if self._pool is not None:
            return self.spec.workers
        if self._client is None:
            return 1
        return max(1, len(self._client.scheduler_info().get("workers", {})))

    def map(
        self, fn: Callable[[Any], Any], items: Iterable[Any]
    ) -> Iterator[tuple[int, Any | TaskError]]:
        """(index, result) for each item as its task finishes; a task that raised gives a
        TaskError in place of its result (the others go on)."""
        todo = list(items)
        if self._pool is not None:
            from concurrent.futures import as_completed

            pending = {self._pool.submit(fn, item): i for i, item in enumerate(todo)}
            for future in as_completed(pending):
                try:
                    yield pending[future], future.result()
                except Exception as e:
                    yield pending[future], TaskError(_first_line(e))
            return
        if self._client is None:
            for i, item in enumerate(todo):
                try:
                    yield i, fn(item)
                except BtProbeError as e:
                    yield i, TaskError(str(e))
            return
        distributed = _import_distributed()
        futures = {self._client.submit(fn, item, pure=False): i for i, item in enumerate(todo)}
        try:
            for future in distributed.as_completed(futures):
                i = futures[future]
                try:
                    yield i, future.result()
                except Exception as e:
                    yield i, TaskError(_first_line(e))
                finally:
                    future.release()
        finally:
            self._client.cancel(list(futures))


def _first_line(e: BaseException) -> str:
    """A worker's exception as one line: a user error's own text, else its type and text."""
    text = str(e).strip()
    first = text.splitlines()[0] if text else ""
    if isinstance(e, BtProbeError):
        return first
    return f"{type(e).__name__}: {first}".rstrip(": ")


def _has_distributed() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _import_distributed() -> Any:
    import logging
    import os

    # Dask configures its loggers when it is imported: quiet, unless the user asked (-vv)
    quiet = logging.getLogger().getEffectiveLevel() > logging.DEBUG
    if quiet:
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    try:
        import distributed
    except ImportError:
        raise RunError(
            f"--scheduler needs Dask: pip install '{EXTRA}' "
            "(make experiments and make campaign install it)"
        ) from None
    if quiet:
        logging.getLogger("distributed").setLevel(logging.ERROR)
    return distributed
