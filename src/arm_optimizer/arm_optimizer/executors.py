"""Pluggable parallel evaluation for the GA and the hybrid GA-SQP (sections 3.6.3-3.6.4).

What runs in parallel is the deterministic part of a generation: the penalised cost of
population chunks and the SQP "lives" of the new chromosomes. The GA's random numbers stay
in the driver, so the same seed gives the same result whichever executor runs the tasks.

Interface (duck-typed; ``Executor`` is the base class)::

    executor.map(fn, items)                  -> [fn(item) for item in items]
    executor.map(fn, items, context=obj)     -> [fn(obj, item) for item in items]
    executor.parallelism                     -> number of tasks that run at once
    executor.close()  /  with executor: ...

``context`` (the problem) is shipped once per worker and cached there: a process pool gets it
through its initializer (the pool is started, or restarted, for a new context), a Dask
cluster through ``Client.scatter(..., broadcast=True)``. It must be picklable, and ``fn``
must be importable by the workers (a module-level function). Results keep the order of the
items.

``make_executor(spec)``: "serial", "processes[:N]", "dask://host:port" (a running scheduler;
its workers must be able to import arm_optimizer and the problem's module), "dask-local[:N]"
(a loopback LocalCluster started and owned by the executor), or "auto".
"""
from __future__ import annotations

import multiprocessing
import os
import pickle
import uuid
from concurrent.futures import ProcessPoolExecutor

_NO_CONTEXT = object()

# -- worker side ---------------------------------------------------------------------------
_WORKER_CONTEXT: dict = {}


def _init_worker(token: str, payload: bytes) -> None:
    _WORKER_CONTEXT.clear()
    _WORKER_CONTEXT[token] = pickle.loads(payload)


def _run_plain(fn, item):
    return fn(item)


def _run_in_context(token: str, fn, item):
    return fn(_WORKER_CONTEXT[token], item)


def _run_with_object(fn, obj, item):
    return fn(obj, item)


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - non-Linux
        return os.cpu_count() or 1


class Executor:
    """Base class: serial in-process evaluation."""

    parallelism = 1
    name = "serial"

    def map(self, fn, items, context=_NO_CONTEXT):
        items = list(items)
        if context is _NO_CONTEXT:
            return [fn(it) for it in items]
        return [fn(context, it) for it in items]

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def describe(self) -> str:
        return self.name


class SerialExecutor(Executor):
    """Everything in the calling process (tests, small populations, cheap costs)."""


class ProcessExecutor(Executor):
    """``concurrent.futures.ProcessPoolExecutor`` with ``workers`` processes.

    The context (problem) is pickled once and installed in every worker by the pool's
    initializer; a different context restarts the pool. Workers are started with
    ``start_method`` ("forkserver" by default on Linux, "spawn" elsewhere): never plain fork,
    which is unsafe in a process that runs threads (a ROS node). Worker processes import the
    problem's module, so it must be importable from the environment (PYTHONPATH).

    ``preload``: modules the fork server imports once when it starts (the first
    forkserver pool of the process), so that every worker forked from it has them loaded
    instead of importing them itself. Default ``PRELOAD``: the optimizer's worker side
    (CasADi, the transcription, the GA). Measured on planar_min_time (2 workers, a new pool
    per solve): 0.4 s from pool start to both workers running a task instead of 1.2 s.
    A module that fails to import is skipped by the fork server (the worker imports it
    when it needs it, as without preload).
    """

    name = "processes"
    PRELOAD = ("numpy", "scipy.integrate", "casadi", "arm_optimizer.direct_hybrid",
               "arm_optimizer.solver")

    def __init__(self, workers: int | None = None, start_method: str | None = None,
                 preload=PRELOAD):
        self.workers = int(workers) if workers else max(1, cpu_count())
        if self.workers < 1:
            raise ValueError("ProcessExecutor: workers must be >= 1")
        if start_method is None:
            methods = multiprocessing.get_all_start_methods()
            start_method = "forkserver" if "forkserver" in methods else "spawn"
        self.start_method = start_method
        self.preload = tuple(preload or ())
        self._pool = None
        self._context_obj = None
        self._token = None

    @property
    def parallelism(self) -> int:
        return self.workers

    def _pool_for(self, context):
        if context is _NO_CONTEXT:
            if self._pool is None:
                self._start(None, None)
            return None
        if self._pool is None or self._context_obj is not context:
            payload = pickle.dumps(context, protocol=pickle.HIGHEST_PROTOCOL)
            self._start(context, payload)
        return self._token

    def _start(self, context, payload):
        self._shutdown()
        ctx = multiprocessing.get_context(self.start_method)
        if self.start_method == "forkserver" and self.preload:
            ctx.set_forkserver_preload(list(self.preload))   # no effect once it runs
        if payload is None:
            self._pool = ProcessPoolExecutor(self.workers, mp_context=ctx)
            self._token = None
        else:
            self._token = uuid.uuid4().hex
            self._pool = ProcessPoolExecutor(self.workers, mp_context=ctx,
                                             initializer=_init_worker,
                                             initargs=(self._token, payload))
        self._context_obj = context

    def map(self, fn, items, context=_NO_CONTEXT):
        items = list(items)
        if not items:
            return []
        token = self._pool_for(context)
        if context is _NO_CONTEXT:
            futures = [self._pool.submit(_run_plain, fn, it) for it in items]
        else:
            futures = [self._pool.submit(_run_in_context, token, fn, it) for it in items]
        return [f.result() for f in futures]

    def _shutdown(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            self._context_obj = None
            self._token = None

    def close(self) -> None:
        self._shutdown()

    def describe(self) -> str:
        return f"processes:{self.workers} ({self.start_method})"


class DaskExecutor(Executor):
    """Tasks on a Dask cluster through ``dask.distributed.Client(address)``.

    ``DaskExecutor(address)`` connects to a running scheduler ("tcp://host:port"); the
    workers need arm_optimizer (and the problem's module) importable. ``DaskExecutor.local(n)``
    starts a loopback ``LocalCluster`` of ``n`` single-threaded worker processes, owned and
    closed by the executor. The context is scattered to every worker once
    (``broadcast=True``) and passed to the tasks as a future.
    """

    name = "dask"

    def __init__(self, address: str | None = None, client=None, cluster=None,
                 timeout: float = 30.0):
        from dask.distributed import Client
        self._cluster = cluster
        if client is not None:
            self.client, self._own_client = client, False
        else:
            target = cluster if cluster is not None else address
            if target is None:
                raise ValueError("DaskExecutor needs a scheduler address, a client or a cluster")
            self.client, self._own_client = Client(target, timeout=timeout), True
        self._context_obj = None
        self._context_future = None

    @classmethod
    def local(cls, n_workers: int = 2, threads_per_worker: int = 1, **kwargs) -> "DaskExecutor":
        """A loopback LocalCluster of ``n_workers`` processes (no dashboard)."""
        from dask.distributed import LocalCluster
        kw = dict(n_workers=int(n_workers), threads_per_worker=int(threads_per_worker),
                  processes=True, host="127.0.0.1", dashboard_address=None)
        kw.update(kwargs)
        cluster = LocalCluster(**kw)
        try:
            return cls(cluster=cluster)
        except Exception:
            cluster.close()
            raise

    @property
    def parallelism(self) -> int:
        try:
            return max(1, sum(int(n) for n in self.client.nthreads().values()))
        except Exception:  # pragma: no cover - scheduler gone
            return 1

    def _future_for(self, context):
        if self._context_obj is not context or self._context_future is None:
            self._context_future = self.client.scatter(context, broadcast=True, hash=False)
            self._context_obj = context
        return self._context_future

    def map(self, fn, items, context=_NO_CONTEXT):
        items = list(items)
        if not items:
            return []
        if context is _NO_CONTEXT:
            futures = [self.client.submit(_run_plain, fn, it, pure=False) for it in items]
        else:
            cf = self._future_for(context)
            futures = [self.client.submit(_run_with_object, fn, cf, it, pure=False)
                       for it in items]
        return self.client.gather(futures)

    def close(self) -> None:
        self._context_future = None
        self._context_obj = None
        if self._own_client and self.client is not None:
            self.client.close()
        self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def describe(self) -> str:
        return f"dask ({self.parallelism} threads)"


def make_executor(spec: str | Executor | None = "serial", population: int | None = None,
                  auto_min_population: int = 64) -> Executor:
    """An executor from a spec string: "serial", "processes[:N]", "dask://host:port"
    (also "tcp://host:port"), "dask-local[:N]" or "auto" (processes on all cores for a
    population of at least ``auto_min_population`` when there is more than one core, else
    serial). An Executor instance is returned as is."""
    if isinstance(spec, Executor):
        return spec
    s = (spec or "serial").strip()
    if s == "auto":
        if population is not None and population >= auto_min_population and cpu_count() > 1:
            return ProcessExecutor(cpu_count())
        return SerialExecutor()
    if s == "serial":
        return SerialExecutor()
    if s == "processes" or s.startswith("processes:"):
        n = s.partition(":")[2]
        return ProcessExecutor(int(n) if n else None)
    if s == "dask-local" or s.startswith("dask-local:"):
        n = s.partition(":")[2]
        return DaskExecutor.local(int(n) if n else 2)
    if s.startswith("dask://"):
        return DaskExecutor("tcp://" + s[len("dask://"):])
    if s.startswith("tcp://"):
        return DaskExecutor(s)
    raise ValueError(f"unknown executor spec {spec!r}: use serial, processes[:N], "
                     "dask://host:port or dask-local[:N]")
