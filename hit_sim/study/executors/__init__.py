"""Executors that run sweep trials: in-process, a local process pool, or a Ray cluster.

All share :class:`~hit_sim.study.executors.base.Executor`: ``run(fn, tasks)`` yields
``(key, fn(payload))`` pairs as trials finish, in whatever order they finish;
the sweep sorts results back into trial order, so rows do not depend on the
executor or the worker count. A task whose worker dies yields
:class:`~hit_sim.study.executors.base.WorkerLost` in place of its result.
"""

from __future__ import annotations

from hit_sim.study.executors.base import Executor, SerialExecutor, WorkerLost, make_executor
from hit_sim.study.executors.process import ProcessExecutor

__all__ = ["Executor", "ProcessExecutor", "SerialExecutor", "WorkerLost", "make_executor"]
