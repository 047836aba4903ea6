"""The executor interface and the in-process executor."""

from __future__ import annotations

import abc
from collections.abc import Callable, Iterator, Sequence
from types import TracebackType
from typing import Any, NamedTuple

from hit_sim.errors import ConfigError

__all__ = ["EXECUTORS", "Executor", "SerialExecutor", "WorkerLost", "make_executor"]

Task = tuple[str, Any]  # (key, payload); fn(payload) must be picklable by reference


class WorkerLost(NamedTuple):
    """What an executor yields for a task whose worker died before returning (a crash, a kill).

    Attributes:
        message: what happened, one line ("the trial's process was killed by SIGSEGV").
    """

    message: str


class Executor(abc.ABC):
    """Runs a module-level function over payloads and yields results as they finish."""

    @abc.abstractmethod
    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Task]) -> Iterator[tuple[str, Any]]:
        """Yield ``(key, fn(payload))`` for every task, in completion order.

        ``fn`` should not raise (the sweep's trial function turns exceptions into
        error rows). A task whose worker dies (a crash, a kill, a lost node) yields
        ``(key, WorkerLost(message))`` and the other tasks go on.
        """

    def close(self) -> None:  # noqa: B027 - optional hook, a no-op by default
        """Release workers; idempotent."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class SerialExecutor(Executor):
    """Runs the tasks one after another in this process (``--workers 0``; debugging)."""

    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Task]) -> Iterator[tuple[str, Any]]:
        for key, payload in tasks:
            yield key, fn(payload)


EXECUTORS = ("process", "ray")


def make_executor(kind: str, workers: int | None = None, address: str | None = None) -> Executor:
    """Build an executor by name.

    Args:
        kind: ``process`` (local pool; ``workers == 0`` runs in this process) or ``ray``.
        workers: pool size (process) or the most trials in flight (ray); None =
            every CPU (process) / every task at once (ray).
        address: Ray cluster address (``auto``, ``ray://host:10001``); None
            starts a local Ray instance unless one is already initialised.
    """
    if workers is not None and workers < 0:
        raise ConfigError(f"--workers: must be >= 0 (got {workers}; expected a worker count, 0 = in-process)")
    if kind == "process":
        if address is not None:
            raise ConfigError(f"--ray-address: only with --executor ray (got {address!r}; expected no address)")
        if workers == 0:
            return SerialExecutor()
        from hit_sim.study.executors.process import ProcessExecutor

        return ProcessExecutor(workers)
    if kind == "ray":
        from hit_sim.study.executors.ray import RayExecutor

        return RayExecutor(address=address, max_in_flight=workers or None)
    raise ConfigError(f"--executor: unknown executor (got {kind!r}; expected one of {', '.join(EXECUTORS)})")
