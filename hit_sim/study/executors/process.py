"""A local process pool: each trial in its own process, forked from a preloaded server.

Every trial runs in a fresh process (``forkserver``: forked from a server that
has imported hit_sim and loaded its compiled kernels once, so a fork costs
milliseconds; ``spawn`` elsewhere). A trial that kills its process
(``os._exit``, a segfault in a plug-in, the out-of-memory killer) therefore
loses only itself: the executor reports it as :class:`~hit_sim.study.executors.base.WorkerLost`
for that trial, and the other trials go on. No MuJoCo or GL state is ever forked
from the sweep process itself.
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

from hit_sim.errors import ConfigError, HitSimError
from hit_sim.interrupt import held_signals
from hit_sim.study.executors.base import Executor, Task, WorkerLost

__all__ = ["ProcessExecutor"]

PRELOAD = ["numpy", "hit_sim.scenario", "hit_sim.trial", "hit_sim.study.executors._preload"]


def _watch_sweep(sweep_pid: int) -> None:
    """Exit when the sweep process dies (e.g. SIGKILL) instead of running on.

    The sweep process is watched by pid, not as the parent: under ``forkserver``
    the parent is the fork server.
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


def check_preload() -> None:
    """Import what every trial process imports (``PRELOAD``) in this process first: a failure (MUJOCO_GL
    set to no backend, an unwritable numba cache) is then one line here, not the fork server's traceback.

    Raises:
        ConfigError: one line naming the module and what it raised.
    """
    for name in PRELOAD:
        try:
            # A stop signal waits for the import (one cut inside a compiled module's initialisation
            # comes out as its ImportError) and then acts, as an interruption.
            with held_signals():
                importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 - whatever the import raised, the trials cannot run
            detail = " ".join(str(exc).split())[:200] or type(exc).__name__
            raise ConfigError(f"the trial processes cannot import {name} ({type(exc).__name__}: {detail}; "
                              "expected a working install and environment, MUJOCO_GL among it)") from None


def _child(fn: Callable[[Any], Any], payload: Any, conn: Connection, sweep_pid: int) -> None:
    """One trial's process: run ``fn(payload)`` and send the result back."""
    # Ctrl-C and a closed terminal reach the whole process group: the sweep stops us (a trial that
    # died of them would be an error row that --resume keeps).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    _watch_sweep(sweep_pid)
    try:
        result: Any = fn(payload)
    except BaseException as exc:  # fn should not raise; if it does, say so rather than die
        result = WorkerLost(f"the trial's process raised {type(exc).__name__}: {' '.join(str(exc).split())[:300]}")
    try:
        conn.send(result)
        conn.close()
    except OSError:  # the sweep stopped listening (interrupted): nothing to report to
        os._exit(1)


def _death(exitcode: int | None) -> str:
    if exitcode is None:
        return "the trial's process stopped answering"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the trial's process was killed by {name}"
    return f"the trial's process exited with status {exitcode} before returning a result"


class ProcessExecutor(Executor):
    """Runs tasks on up to ``workers`` local processes at once, one fresh process per task.

    Args:
        workers: processes at once; None = ``os.cpu_count()``.
        start_method: ``forkserver`` (default on Linux: the server preloads
            hit_sim once) or ``spawn``.
    """

    def __init__(self, workers: int | None = None, start_method: str | None = None) -> None:
        if workers is not None and workers < 1:
            raise ConfigError(f"ProcessExecutor needs workers >= 1 (got {workers})")
        self.workers = workers or os.cpu_count() or 1
        if start_method is None:
            start_method = "forkserver" if sys.platform.startswith("linux") else "spawn"
        if start_method not in ("forkserver", "spawn"):
            raise ConfigError(f"start_method must be 'forkserver' or 'spawn' (got {start_method!r})")
        self._ctx = multiprocessing.get_context(start_method)
        check_preload()
        if start_method == "forkserver":
            self._ctx.set_forkserver_preload(PRELOAD)
        self._running: dict[Connection, tuple[str, Any]] = {}
        self._closed = False

    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Task]) -> Iterator[tuple[str, Any]]:
        if self._closed:
            raise RuntimeError("ProcessExecutor is closed")
        queue = list(tasks)[::-1]
        running = self._running
        while queue or running:
            while queue and len(running) < self.workers:
                key, payload = queue.pop()
                receiver, sender = self._ctx.Pipe(duplex=False)
                process = self._ctx.Process(target=_child, args=(fn, payload, sender, os.getpid()),
                                            name=f"hit_sim-trial-{key}", daemon=True)
                # A signal in the middle of a start would leave the fork server's half-made child
                # complaining on stderr: hold SIGINT/SIGTERM until the start is done.
                with held_signals():
                    try:
                        process.start()
                    except (EOFError, OSError) as exc:  # the fork server died (its preload failed)
                        receiver.close()
                        sender.close()
                        raise HitSimError(
                            f"cannot start a trial process ({type(exc).__name__}: {' '.join(str(exc).split())[:200]}; "
                            f"the fork server that preloads hit_sim ended: --workers 0 runs the trials in this "
                            "process and shows why)") from None
                    running[receiver] = (key, process)
                sender.close()  # the child holds the only write end: its death reads as EOF here
            for receiver in sorted(wait(list(running)), key=lambda c: running[c][0]):  # type: ignore[arg-type, index]
                key, process = running[receiver]  # type: ignore[index]
                try:
                    result = receiver.recv()  # type: ignore[union-attr]
                except (EOFError, OSError):
                    process.join(timeout=5)
                    result = WorkerLost(_death(process.exitcode))
                else:
                    process.join(timeout=5)
                # The process's resources are released here, under held signals: dropped later, its
                # finalizer would run wherever the collector drops it, and a signal that landed in a
                # finalizer would be printed and lost instead of stopping the sweep.
                with held_signals():
                    del running[receiver]  # type: ignore[arg-type]
                    receiver.close()  # type: ignore[union-attr]
                    if process.exitcode is not None:
                        process.close()
                    del process
                yield key, result

    def close(self) -> None:
        """Stop any trial still running (an interrupted sweep) and wait for it; idempotent."""
        self._closed = True
        for receiver, (_, process) in list(self._running.items()):
            if process.is_alive():
                process.terminate()
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
                process.join(timeout=5)
            receiver.close()
        self._running.clear()
