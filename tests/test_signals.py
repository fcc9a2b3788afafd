"""Signals: workers die with their parent, Ctrl-C stops a batch within a second."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# A batch of slow tasks: each worker writes its pid to DIR/<n>.pid, then sleeps. It starts
# from a terminal's signal state (SIGINT delivered, Python's handler), whatever the state of
# the test process that launches it.
BATCH = textwrap.dedent("""
    import os, signal, sys, time
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from pathlib import Path
    from baroinv.baroreflex.run.batch import TaskResult, interrupt_on_sigterm, run_batch

    def slow(n, folder):
        Path(folder, f"{n}.pid").write_text(str(os.getpid()))
        time.sleep(60)
        return TaskResult(str(n), "done")

    interrupt_on_sigterm()
    try:
        run_batch(slow, [(str(n), (n, sys.argv[1])) for n in range(int(sys.argv[2]))],
                  jobs=2, progress=False)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        sys.exit(130)
""")


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def _start(tmp_path, n_tasks):
    proc = subprocess.Popen([sys.executable, "-c", BATCH, str(tmp_path), str(n_tasks)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    expect = min(2, n_tasks)
    deadline = time.monotonic() + 30
    while len(list(tmp_path.glob("*.pid"))) < expect and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.2)
    workers = [int(p.read_text()) for p in tmp_path.glob("*.pid")]
    assert len(workers) == expect and all(_alive(w) for w in workers)
    assert all(w != proc.pid for w in workers)  # even a single task runs in a worker
    return proc, workers


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_workers_die_with_their_parent(tmp_path, sig):
    proc, workers = _start(tmp_path, 4)
    os.kill(proc.pid, sig)
    proc.wait(timeout=10)
    deadline = time.monotonic() + 5
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "orphan worker still running"


@pytest.mark.parametrize("n_tasks", [1, 4])
def test_ctrl_c_stops_within_a_second_and_says_interrupted(tmp_path, n_tasks):
    proc, workers = _start(tmp_path, n_tasks)
    start = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    out, err = proc.communicate(timeout=10)
    assert time.monotonic() - start < 1.0
    assert proc.returncode == 130 and "interrupted" in out, err
    assert "Traceback" not in err
    assert not any(_alive(w) for w in workers)

