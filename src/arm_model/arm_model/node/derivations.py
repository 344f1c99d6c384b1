"""Derivations away from the server's threads: one worker process, a time limit, no ROS.

Deriving a model is symbolic work that takes seconds (bio_arm) to minutes (arm26), and a
pathological graph could take longer. The model server runs every derivation here, in a
child process, so that its other services keep answering while one runs (the waiting
service callback holds no lock the others need), and so that a derivation that exceeds its
time limit can be stopped: the worker process is killed and replaced, and the request is
answered with an error that says so.

The worker returns the derived :class:`~arm_model.model.ArmModel` (it pickles as its spec
and generated artefacts, see ``ArmModel.__getstate__``); the disk cache of derived models
(``ARM_MODEL_CACHE``) is shared with the worker, so a model derived once is read back in
well under a second by either process.
"""
from __future__ import annotations

import multiprocessing
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool

from ..errors import ModelError


def _load_builtin(name):
    from ..model import load_builtin

    return load_builtin(name)


def _load_graph_text(text, name, fmt, source):
    from ..model import load_graph_text

    return load_graph_text(text, name=name, fmt=fmt, source=source)


class DerivationWorker:
    """Runs derivations one at a time in a child process, each within ``timeout`` s."""

    def __init__(self, timeout=900.0):
        self.timeout = float(timeout)
        self._pool = None
        self._lock = threading.Lock()      # one derivation at a time (the pool has one worker)

    def _executor(self):
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=1, mp_context=multiprocessing.get_context("forkserver"))
        return self._pool

    def builtin(self, name):
        return self._run(_load_builtin, name, what=f"built-in model {name}")

    def graph_text(self, text, name, fmt, source):
        return self._run(_load_graph_text, text, name, fmt, source, what=f"model {name}")

    def _run(self, fn, *args, what):
        with self._lock:
            future = self._executor().submit(fn, *args)
            try:
                return future.result(timeout=self.timeout)
            except FutureTimeout:
                self._kill()
                raise ModelError(f"deriving {what} took longer than the server's "
                                 f"derive_timeout ({self.timeout:g} s): stopped") from None
            except BrokenProcessPool:
                self._pool = None
                raise ModelError(f"deriving {what}: the derivation process died (out of "
                                 "memory?)") from None

    def _kill(self):
        pool, self._pool = self._pool, None
        if pool is None:
            return
        for p in list(getattr(pool, "_processes", {}).values()):
            p.kill()
        pool.shutdown(wait=False, cancel_futures=True)

    def close(self):
        self._kill()
