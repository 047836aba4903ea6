"""The executor interface and the in-process executor."""

from __future__ import annotations

import abc
from collections.abc import Callable, Iterator, Sequence
from types import TracebackType
from typing import Any, NamedTuple

__all__ = ["EXECUTORS", "Executor", "SerialExecutor", "WorkerLost"]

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
