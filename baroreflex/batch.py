"""Run one task per recording, in parallel, past failures, with a progress bar.

Generic: it knows nothing of estimators. A task is a picklable callable plus arguments
returning a :class:`TaskResult`. Tasks run in local processes (``jobs``) or, when a Dask
scheduler address is given, on a ``dask.distributed`` cluster. A task that raises is
recorded as a failure with a one-line message; the batch always finishes the others.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field


@dataclass
class TaskResult:
    name: str
    status: str  # "done", "skipped" or "failed"
    message: str = ""
    info: dict = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        return self.status == "failed"


@dataclass
class BatchSummary:
    results: list[TaskResult]

    @property
    def failures(self) -> list[TaskResult]:
        return [r for r in self.results if r.failed]

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.results)

    def text(self) -> str:
        lines = [
            f"{self.count('done')} done, {self.count('skipped')} skipped (already done), "
            f"{len(self.failures)} failed"
        ]
        lines += [f"  FAILED {r.name}: {r.message}" for r in self.failures]
        return "\n".join(lines)


def default_jobs() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def _guarded(fn, name, args):
    try:
        return fn(*args)
    except Exception as err:  # a failure is data: keep the batch going
        return TaskResult(name, "failed", f"{type(err).__name__}: {err}".splitlines()[0])


def run_batch(
    fn: Callable[..., TaskResult],
    tasks: Sequence[tuple[str, tuple]],
    jobs: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    desc: str = "recordings",
) -> BatchSummary:
    """Run ``fn(*args)`` for every ``(name, args)`` in ``tasks``; results in task order."""
    from tqdm import tqdm

    results: dict[int, TaskResult] = {}
    bar = tqdm(total=len(tasks), desc=desc, unit="rec", disable=not progress or not tasks)

    def record(i, res):
        results[i] = res
        bar.update(1)
        if res.failed:
            bar.write(f"FAILED {res.name}: {res.message}")

    jobs = jobs or default_jobs()
    if scheduler:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed

        with Client(scheduler) as client:
            futures = {
                client.submit(_guarded, fn, name, args, pure=False): i
                for i, (name, args) in enumerate(tasks)
            }
            for fut in dask_completed(futures):
                record(futures[fut], fut.result())
    elif jobs <= 1 or len(tasks) <= 1:
        for i, (name, args) in enumerate(tasks):
            record(i, _guarded(fn, name, args))
    else:
        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as pool:
            futures = {pool.submit(_guarded, fn, name, args): i for i, (name, args) in
                       enumerate(tasks)}
            for fut in as_completed(futures):
                record(futures[fut], fut.result())
    bar.close()
    return BatchSummary([results[i] for i in range(len(tasks))])
