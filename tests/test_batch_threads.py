"""Batch workers share the cores; a parent that imported torch starts them by spawn."""

import os

import torch  # noqa: F401  (imported on purpose: the parent has torch loaded)
from baroinv.baroreflex.run.batch import TaskResult, _pool_context, run_batch


def report_threads(name):
    import torch

    torch.ones(1000) @ torch.ones(1000)  # use the intra-op pool once
    return TaskResult(name, "done", "", {"omp": os.environ.get("OMP_NUM_THREADS"),
                                         "torch": torch.get_num_threads()})


def test_workers_take_a_share_of_the_cores_without_hanging():
    assert _pool_context() is not None and _pool_context().get_start_method() == "spawn"
    torch.ones(1000) @ torch.ones(1000)  # the parent has run torch work before the pool
    summary = run_batch(report_threads, [(str(i), (str(i),)) for i in range(4)], jobs=2,
                        progress=False)
    share = max(1, len(os.sched_getaffinity(0)) // 2)
    assert [r.status for r in summary.results] == ["done"] * 4
    assert {r.info["omp"] for r in summary.results} == {str(share)}
    assert {r.info["torch"] for r in summary.results} == {share}


def method_names(name):
    from baroinv.baroreflex.estimators import registry as methods

    return TaskResult(name, "done", "", {"names": methods.names()})


def test_spawned_workers_see_methods_registered_in_the_parent():
    from baroinv.baroreflex.estimators import registry as methods

    m = methods.Method("static_copy", "baroinv.baroreflex.estimators.static:estimate",
                       "baroinv.baroreflex.estimators.static:StaticConfig", "static_copy", "a copy")
    methods.register(m)
    try:
        summary = run_batch(method_names, [("a", ("a",))], jobs=1, progress=False)
        assert "static_copy" in summary.results[0].info["names"]
    finally:
        methods.unregister("static_copy")
    summary = run_batch(method_names, [("b", ("b",))], jobs=1, progress=False)
    assert "static_copy" not in summary.results[0].info["names"]
