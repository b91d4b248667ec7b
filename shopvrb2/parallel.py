"""One Executor interface for parallel work: a local process pool (default) now, Ray later.

Work goes out as independent items whose results depend only on the item, so the output is the same
whatever the executor or worker count. ``workers=0`` runs inline on the calling thread (for pdb).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Protocol, TypeVar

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


def make_executor(name: str, workers: int) -> Executor:
    """The executor registered as ``name`` with ``workers`` workers."""
    return EXECUTORS.get(name)(workers)
