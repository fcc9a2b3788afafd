"""Run one task per recording, in parallel, past failures, with a progress bar.

Generic: it knows nothing of estimators. A task is a picklable callable plus arguments
returning a :class:`TaskResult`. Tasks run in local processes (``jobs``) or, when a Dask
scheduler address is given, on a ``dask.distributed`` cluster, or with ``jobs=0`` one after
the other in the calling process (the Python API's default: a plain script without an
``if __name__ == "__main__"`` guard starts no worker that would re-run it). A task that raises
is recorded as a failure with a one-line message; the batch always finishes the others.

Signals. Local tasks run in worker processes, even a single one (``jobs=0`` aside): the main
process only waits, so it owns Ctrl-C (a solver in the main process would swallow it and
report a failure). Workers ignore SIGINT, die with their parent (Linux ``PR_SET_PDEATHSIG`` plus a
watchdog thread on the parent's pid, so SIGTERM or SIGKILL of the main process leaves no
orphan writing results), and are killed at once when the batch is interrupted, so Ctrl-C
stops within a second and is reported as an interruption (``KeyboardInterrupt`` reaches the
caller). :func:`interrupt_on_sigterm` makes SIGTERM behave like Ctrl-C in the main process.
"""

from __future__ import annotations

import contextlib
import ctypes
import operator
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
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


class BatchError(RuntimeError):
    """A batch that cannot run at all (as opposed to one failed task)."""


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


#: Seconds between the worker watchdog's checks that its parent is alive.
WATCHDOG_PERIOD_S = 0.25
_PR_SET_PDEATHSIG = 1


#: Environment variables that size the thread pools of the numerical libraries.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _share_cores(threads: int) -> None:
    """Give this worker ``threads`` compute threads, so that parallel workers do not
    oversubscribe the cores (measured: 100 amortized-PIISNE solves took 35 s with 2 workers of
    2 torch threads each, 11 s with one worker). The libraries read the variables when they
    are imported, which in a worker is after this initializer: a pool whose parent has
    imported torch starts its workers by spawn (:func:`_pool_context`), because resizing an
    OpenMP pool inherited through fork can hang."""
    for name in THREAD_VARIABLES:
        os.environ[name] = str(threads)


def _pool_context():
    """fork, unless the parent has imported torch: then spawn (fresh interpreters)."""
    import multiprocessing

    if "torch" in sys.modules and "spawn" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    return None


def _worker_init(parent_pid: int, threads: int = 1) -> None:
    """Initializer of every worker process: leave Ctrl-C to the parent, die with it, and take
    a fair share of the cores."""
    _share_cores(threads)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)

    def watchdog():
        while True:
            time.sleep(WATCHDOG_PERIOD_S)
            if os.getppid() != parent_pid:
                os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=watchdog, name="parent-watchdog", daemon=True).start()


def _kill_workers(pool: ProcessPoolExecutor) -> None:
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for proc in processes:
        with contextlib.suppress(OSError, AttributeError, ValueError):
            proc.kill()
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(OSError, AttributeError, ValueError, AssertionError):
            proc.join(timeout=1.0)


def interrupt_on_sigterm() -> None:
    """In the main thread: SIGTERM raises KeyboardInterrupt, so it cleans up like Ctrl-C."""

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, handler)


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
    """Run ``fn(*args)`` for every ``(name, args)`` in ``tasks``; results in task order.

    ``jobs``: worker processes (None: one per core); 0 runs the tasks in this process, in
    order, with no worker at all: a task that raises is still a failed :class:`TaskResult`,
    while ``KeyboardInterrupt`` (and any other non-``Exception``) reaches the caller at once.
    A ``scheduler`` address takes precedence over ``jobs``.
    """
    if jobs is not None:
        try:
            if isinstance(jobs, bool) or operator.index(jobs) < 0:
                raise TypeError
        except TypeError:
            raise BatchError(f"jobs must be a whole number >= 0 (0: in this process), not "
                             f"{jobs!r}") from None
    from tqdm import tqdm

    results: dict[int, TaskResult] = {}
    bar = tqdm(total=len(tasks), desc=desc, unit="rec", disable=not progress or not tasks)

    n_failed = [0]

    def record(i, res):
        # each failure is reported once, in the summary at the end; the bar only counts them
        results[i] = res
        if res.failed:
            n_failed[0] += 1
            bar.set_postfix(failed=n_failed[0], refresh=False)
        bar.update(1)

    in_process = jobs == 0
    jobs = jobs or default_jobs()
    if scheduler:
        try:
            from dask.distributed import Client
            from dask.distributed import as_completed as dask_completed
        except ImportError:
            raise BatchError("a Dask scheduler needs dask.distributed: pip install "
                             "'baroinv[cluster]'") from None

        with Client(scheduler) as client:
            futures = {
                client.submit(_guarded, fn, name, args, pure=False): i
                for i, (name, args) in enumerate(tasks)
            }
            for fut in dask_completed(futures):
                record(futures[fut], fut.result())
    elif in_process:
        try:
            for i, (name, args) in enumerate(tasks):
                record(i, _guarded(fn, name, args))
        finally:
            bar.close()
    elif tasks:
        workers = max(1, min(jobs, len(tasks)))
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                                   initargs=(os.getpid(), max(1, default_jobs() // workers)),
                                   mp_context=_pool_context())
        try:
            futures = {pool.submit(_guarded, fn, name, args): i for i, (name, args) in
                       enumerate(tasks)}
            for fut in as_completed(futures):
                try:
                    res = fut.result()
                except BrokenProcessPool:
                    res = TaskResult(tasks[futures[fut]][0], "failed", "its worker process "
                                     "died (killed from outside, or out of memory)")
                record(futures[fut], res)
        except BaseException:  # Ctrl-C, SIGTERM (interrupt_on_sigterm), a dead worker
            _kill_workers(pool)
            bar.close()
            raise
        pool.shutdown()
    bar.close()
    return BatchSummary([results[i] for i in range(len(tasks))])
