"""Executors that run sweep trials: in-process, a local process pool, or a Ray cluster.

All share :class:`~hit_sim.study.executors.base.Executor`: ``run(fn, tasks)`` yields
``(key, fn(payload))`` pairs as trials finish, in whatever order they finish;
the sweep sorts results back into trial order, so rows do not depend on the
executor or the worker count. A task whose worker dies yields
:class:`~hit_sim.study.executors.base.WorkerLost` in place of its result.
"""

from __future__ import annotations

from hit_sim.errors import ConfigError
from hit_sim.study.executors.base import EXECUTORS, Executor, SerialExecutor, WorkerLost
from hit_sim.study.executors.process import ProcessExecutor

__all__ = ["EXECUTORS", "Executor", "ProcessExecutor", "SerialExecutor", "WorkerLost", "check_executor",
           "make_executor"]


def make_executor(kind: str, workers: int | None = None, address: str | None = None) -> Executor:
    """Build an executor by name.

    Args:
        kind: ``process`` (local pool; ``workers == 0`` runs in this process) or ``ray``.
        workers: pool size (process) or the most trials in flight (ray); None =
            every CPU (process) / every task at once (ray).
        address: Ray cluster address (``auto``, ``ray://host:10001``); None
            starts a local Ray instance unless one is already initialised.
    """
    check_executor(kind, workers, address)
    if kind == "process":
        if workers == 0:
            return SerialExecutor()
        return ProcessExecutor(workers)
    if kind == "ray":
        from hit_sim.study.executors.ray import RayExecutor

        return RayExecutor(address=address, max_in_flight=workers or None)
    raise AssertionError(kind)  # check_executor refused it


def check_executor(kind: str, workers: int | None = None, address: str | None = None) -> None:
    """Refuse what :func:`make_executor` cannot build, before anything is written.

    Raises:
        ConfigError: one line naming the option.
    """
    if kind not in EXECUTORS:
        raise ConfigError(f"--executor: unknown executor (got {kind!r}; expected one of {', '.join(EXECUTORS)})")
    if workers is not None and workers < 0:
        raise ConfigError(f"--workers: must be >= 0 (got {workers}; expected a worker count, 0 = in-process)")
    if kind == "process" and address is not None:
        raise ConfigError(f"--ray-address: only with --executor ray (got {address!r}; expected no address)")
    if kind == "ray" and address is not None:
        from hit_sim.study.executors.ray import check_reachable

        check_reachable(address)  # Ray would retry an address that does not answer for minutes
