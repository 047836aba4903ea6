"""A local process pool (``spawn``/``forkserver``: no forked MuJoCo or GL state)."""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from types import TracebackType
from typing import Any

from hit_sim.errors import HitSimError
from hit_sim.executors.base import Executor, Task

__all__ = ["ProcessExecutor"]


def _init_worker(sweep_pid: int) -> None:
    """Worker initialiser: exit when the sweep process dies (e.g. SIGKILL) instead of idling.

    The sweep process is watched by pid, not as the parent: under ``forkserver``
    the parent is the fork server, which outlives the sweep while its workers
    hold its pipe open.
    """

    def watch() -> None:
        while _alive(sweep_pid):
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="hit_sim-sweep-watch", daemon=True).start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else (pid reused): treat as gone
        return False
    return True


class ProcessExecutor(Executor):
    """Runs tasks on ``workers`` local processes.

    Args:
        workers: pool size; None = ``os.cpu_count()``.
        start_method: ``forkserver`` (default on Linux: the server preloads
            hit_sim once) or ``spawn``.
    """

    def __init__(self, workers: int | None = None, start_method: str | None = None) -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"ProcessExecutor needs workers >= 1 (got {workers})")
        self.workers = workers or os.cpu_count() or 1
        if start_method is None:
            start_method = "forkserver" if sys.platform.startswith("linux") else "spawn"
        if start_method not in ("forkserver", "spawn"):
            raise ValueError(f"start_method must be 'forkserver' or 'spawn' (got {start_method!r})")
        ctx = multiprocessing.get_context(start_method)
        if start_method == "forkserver":
            ctx.set_forkserver_preload(["numpy", "hit_sim.scenario", "hit_sim.trial", "hit_sim._preload"])
        self._pool: ProcessPoolExecutor | None = ProcessPoolExecutor(
            max_workers=self.workers, mp_context=ctx, initializer=_init_worker, initargs=(os.getpid(),)
        )

    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Task]) -> Iterator[tuple[str, Any]]:
        if self._pool is None:
            raise RuntimeError("ProcessExecutor is closed")
        # Keep at most 2 tasks per worker queued so that a kill loses little and
        # results stream back in roughly trial order.
        queue = list(tasks)[::-1]
        in_flight: dict[Future[Any], str] = {}
        limit = 2 * self.workers
        while queue or in_flight:
            while queue and len(in_flight) < limit:
                key, payload = queue.pop()
                in_flight[self._pool.submit(fn, payload)] = key
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=lambda f: in_flight[f]):
                key = in_flight.pop(future)
                try:
                    result = future.result()
                except BrokenProcessPool as exc:
                    raise HitSimError(
                        f"a worker process died while running trial {key} ({exc}); "
                        "finished trials are kept, continue with --resume"
                    ) from None
                yield key, result

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is not None and self._pool is not None:
            # Interrupted (Ctrl-C, an error in the caller): do not wait for trials in flight.
            for process in list(getattr(self._pool, "_processes", {}).values()):
                process.terminate()
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
        self.close()
