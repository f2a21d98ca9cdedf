"""`run_jobs`: one module-level function over many argument tuples, in spawned worker processes.

Spawned, not forked: a clean interpreter each, with no forked torch or gtsam state (a forked child of a
process whose torch threads have started can hang). Used by the training datasets and the evaluation.
"""

from __future__ import annotations

import multiprocessing
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TypeVar

T = TypeVar("T")


def run_jobs(fn: Callable[..., T], args: Sequence[tuple], *, names: Sequence[str], jobs: int = 1,
             progress: bool = True, desc: str = "sequences") -> list[T]:
    """``fn(*a)`` for every tuple of ``args``, ``jobs`` at a time in spawned processes (``fn`` must be a module-level
    function), with a progress bar named ``desc``; the results in the order of ``args``."""
    from tqdm import tqdm

    bar = tqdm(total=len(args), desc=desc, unit="seq", disable=not progress, file=sys.stderr)
    results: list[T | None] = [None] * len(args)
    try:
        if jobs <= 1 or len(args) <= 1:
            for i, a in enumerate(args):
                bar.set_postfix_str(names[i], refresh=True)
                results[i] = fn(*a)
                bar.update()
        else:
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=min(jobs, len(args)), mp_context=ctx) as pool:
                futures = {pool.submit(fn, *a): i for i, a in enumerate(args)}
                try:
                    for future in as_completed(futures):
                        i = futures[future]
                        results[i] = future.result()
                        bar.set_postfix_str(names[i], refresh=False)
                        bar.update()
                except BaseException:
                    for future in futures:
                        future.cancel()
                    raise
    finally:
        bar.close()
    return [r for r in results if r is not None]
