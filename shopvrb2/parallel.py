"""One Executor interface for parallel work: a local process pool (default) or a Ray cluster.

Work goes out as independent items whose results depend only on the item, so the output is the same
whatever the executor or worker count. ``workers=0`` runs inline on the calling thread (for pdb).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Protocol, TypeVar

from shopvrb2.errors import InvalidInputError
from shopvrb2.registry import Registry

T = TypeVar("T")
R = TypeVar("R")


class Executor(Protocol):
    """Runs ``fn`` over items and yields results as they finish (in any order)."""

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]: ...

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc) -> None: ...


EXECUTORS: Registry[Executor] = Registry("executor")


def _init_worker() -> None:
    # One software-rasteriser thread per process: two processes on two cores beat one with two threads.
    os.environ.setdefault("LP_NUM_THREADS", "1")
    import shopvrb2  # noqa: F401  (headless GL and quiet robosuite before anything else loads)


@EXECUTORS.register("local")
class LocalExecutor:
    """A pool of ``workers`` spawned processes; ``workers=0`` runs everything inline."""

    def __init__(self, workers: int = 1) -> None:
        if workers < 0:
            raise ValueError(f"workers must be >= 0, got {workers}")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> LocalExecutor:
        if self.workers > 0:
            context = multiprocessing.get_context("spawn")  # no GL state or threads inherited through fork
            self._pool = ProcessPoolExecutor(self.workers, mp_context=context, initializer=_init_worker)
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]:
        if self._pool is None:
            for item in items:
                yield fn(item)
            return
        pending = {self._pool.submit(fn, item) for item in items}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()


@EXECUTORS.register("ray")
class RayExecutor:
    """``workers`` Ray actors, one item at a time each, on a running cluster (``address``) or a local one
    started for the job. An actor keeps its process, so per-process caches (worlds, agents) are reused."""

    def __init__(self, workers: int = 1, address: str | None = None) -> None:
        self.workers, self.address = max(1, workers), address
        self._actors: list = []
        self._started = False

    def __enter__(self) -> RayExecutor:
        try:
            import ray
        except ImportError:
            raise InvalidInputError("--executor ray needs Ray: pip install 'shopvrb2[ray]'") from None
        if not ray.is_initialized():
            kwargs = {"address": self.address} if self.address else {"num_cpus": self.workers}
            ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, **kwargs)
            self._started = True
        worker = ray.remote(num_cpus=1)(_RayWorker)
        self._actors = [worker.remote() for _ in range(self.workers)]
        return self

    def __exit__(self, *exc) -> None:
        import ray

        for actor in self._actors:
            ray.kill(actor)
        self._actors = []
        if self._started:
            ray.shutdown()
            self._started = False

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]:
        import ray

        queue = list(items)[::-1]
        running = {}
        for actor in self._actors:
            if queue:
                running[actor.run.remote(fn, queue.pop())] = actor
        while running:
            (ref,), _ = ray.wait(list(running), num_returns=1)
            actor = running.pop(ref)
            if queue:
                running[actor.run.remote(fn, queue.pop())] = actor
            yield ray.get(ref)


class _RayWorker:
    def __init__(self) -> None:
        _init_worker()

    def run(self, fn, item):
        return fn(item)


def make_executor(name: str, workers: int, address: str | None = None) -> Executor:
    """The executor registered as ``name`` with ``workers`` workers (``address``: a Ray cluster's)."""
    if name == "ray":
        return RayExecutor(workers, address)
    if address:
        raise InvalidInputError(f"--address is for --executor ray, not {name!r}")
    return EXECUTORS.get(name)(workers)
