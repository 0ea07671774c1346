"""Independent tasks (Monte Carlo trials, robustness cells) on local processes, or, inside a
Dask worker (a `bipedctl batch` run), as tasks of the cluster itself: one big simulation then
spreads over every worker instead of the one that runs it."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed


def _dask_worker():
    try:
        from distributed import get_worker
    except ImportError:
        return None
    try:
        return get_worker()
    except ValueError:  # not inside a task
        return None


def completed(fn: Callable, args: Sequence[tuple], workers: int) -> Iterator[tuple[int, object, BaseException | None]]:
    """fn(*a) for every a in args, yielded as (index, result, error) in completion order."""
    if _dask_worker() is not None:
        from distributed import as_completed as dask_completed
        from distributed import worker_client

        with worker_client() as client:  # secedes: this task's thread does not block its worker
            futures = {client.submit(fn, *a, pure=False): i for i, a in enumerate(args)}
            for fut in dask_completed(futures):
                yield futures[fut], *_outcome(fut)
        return
    if workers <= 1 or len(args) <= 1:
        for i, a in enumerate(args):
            try:
                yield i, fn(*a), None
            except Exception as exc:
                yield i, None, exc
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(fn, *a): i for i, a in enumerate(args)}
        for fut in as_completed(futures):
            yield futures[fut], *_outcome(fut)


def _outcome(fut) -> tuple[object, BaseException | None]:
    try:
        return fut.result(), None
    except Exception as exc:
        return None, exc


def parallel_map(fn: Callable, args: Sequence[tuple], workers: int) -> list:
    """[fn(*a) for a in args] in order; the first error is raised."""
    out: list = [None] * len(args)
    for i, result, error in completed(fn, args, workers):
        if error is not None:
            raise error
        out[i] = result
    return out
