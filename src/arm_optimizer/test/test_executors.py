"""Pluggable parallel evaluation: same seed, same result on every executor.

The Dask tests start and stop their own loopback LocalCluster (two single-threaded worker
processes, no dashboard)."""
import os

import numpy as np
import pytest

from arm_optimizer.executors import (DaskExecutor, ProcessExecutor, SerialExecutor,
                                     make_executor)
from arm_optimizer.ga import GAOptions
from arm_optimizer.hybrid import HybridOptions, optimize
from arm_optimizer.problems.schaffer import SchafferF6

# The scheduler's HTTP server (health routes; no dashboard) binds to the scheduler's host,
# 127.0.0.1, on port 8787 or, when another cluster of the machine holds it, a free one.
pytestmark = pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")


def square(x):
    return x * x


def where_am_i(problem, item):
    return os.getpid(), id(problem), problem.n_vars, item


def chunk_cost(problem, Y):
    return problem.penalised_cost(Y)


@pytest.fixture(scope="module")
def process_executor():
    ex = ProcessExecutor(2)
    yield ex
    ex.close()


@pytest.fixture(scope="module")
def dask_executor():
    pytest.importorskip("dask.distributed")
    from dask.distributed import LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None)
    ex = DaskExecutor(cluster=cluster)
    yield ex
    ex.close()
    cluster.close()


def _runs(executor):
    out = []
    for n, P, hybrid in [(2, 20, True), (3, 24, False), (4, 16, True)]:
        o = GAOptions(population=P, seed=7, max_generations=8, chunks_per_worker=3)
        r = optimize(SchafferF6(n), o, HybridOptions(enabled=hybrid), executor=executor)
        out.append(r)
    return out


def _same(a, b):
    assert np.array_equal(a.x, b.x)
    assert a.cost == b.cost
    assert (a.evaluations, a.gradient_evaluations, a.sqp_steps, a.generations, a.reason) == \
        (b.evaluations, b.gradient_evaluations, b.sqp_steps, b.generations, b.reason)
    for ha, hb in zip(a.history, b.history):
        assert ha["best_cost"] == hb["best_cost"] and ha["dominance"] == hb["dominance"]
        assert np.array_equal(ha["best_y"], hb["best_y"])


@pytest.fixture(scope="module")
def serial_runs():
    return _runs(SerialExecutor())


def test_process_executor_gives_the_serial_result(serial_runs, process_executor):
    for a, b in zip(serial_runs, _runs(process_executor)):
        _same(a, b)


def test_dask_local_cluster_gives_the_serial_result(serial_runs, dask_executor):
    assert dask_executor.parallelism == 2
    for a, b in zip(serial_runs, _runs(dask_executor)):
        _same(a, b)


@pytest.mark.parametrize("name", ["serial", "processes", "dask"])
def test_map_keeps_order_and_ships_the_context_once_per_worker(name, process_executor,
                                                               dask_executor):
    ex = {"serial": SerialExecutor(), "processes": process_executor,
          "dask": dask_executor}[name]
    assert ex.map(square, range(20)) == [i * i for i in range(20)]
    p = SchafferF6(3)
    out = ex.map(where_am_i, list(range(30)), context=p)
    assert [o[3] for o in out] == list(range(30)) and all(o[2] == 3 for o in out)
    copies = {}
    for pid, obj, _, _ in out:
        copies.setdefault(pid, set()).add(obj)
    assert all(len(ids) == 1 for ids in copies.values())      # one copy per worker
    if name != "serial":
        assert os.getpid() not in copies
    Y = np.random.default_rng(0).uniform(-100, 100, (50, 3))
    parts = ex.map(chunk_cost, [Y[i:i + 7] for i in range(0, 50, 7)], context=p)
    assert np.array_equal(np.concatenate(parts), p.penalised_cost(Y))


def test_make_executor_specs():
    with make_executor("serial") as ex:
        assert isinstance(ex, SerialExecutor) and ex.parallelism == 1
    ex = make_executor("processes:3")
    assert isinstance(ex, ProcessExecutor) and ex.parallelism == 3
    ex.close()
    assert isinstance(make_executor("auto", population=10), SerialExecutor)
    same = SerialExecutor()
    assert make_executor(same) is same
    with pytest.raises(ValueError):
        make_executor("threads")


def test_dask_local_spec_starts_and_stops_its_cluster():
    pytest.importorskip("dask.distributed")
    ex = make_executor("dask-local:1")
    try:
        assert isinstance(ex, DaskExecutor) and ex.parallelism == 1
        assert ex.map(square, [3, 4]) == [9, 16]
    finally:
        ex.close()
    assert ex.client is None


def _planar_solve(executor):
    from arm_optimizer.definitions import load_definition
    from arm_optimizer.solver import solve

    d = load_definition("planar_min_time", nodes=6, seed=2,
                        settings={"population": 8, "max_generations": 2,
                                  "final_iterations": 20})
    return solve(d, executor=executor)


@pytest.mark.parametrize("name", ["processes", "dask"])
def test_optimal_control_lives_on_workers_give_the_serial_result(name, process_executor,
                                                                 dask_executor):
    """The batched SQP lives of an optimal control problem, split over two workers."""
    ex = {"processes": process_executor, "dask": dask_executor}[name]
    a, b = _planar_solve(SerialExecutor()), _planar_solve(ex)
    assert np.array_equal(a.y, b.y) and a.cost == b.cost
    assert (a.objective_evaluations, a.gradient_evaluations, a.sqp_steps) == \
        (b.objective_evaluations, b.gradient_evaluations, b.sqp_steps)
    assert [h["best_cost"] for h in a.history] == [h["best_cost"] for h in b.history]
