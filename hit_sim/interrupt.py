"""SIGINT, SIGTERM and SIGHUP as one exception, for the command-line entry points.

Python turns SIGINT into ``KeyboardInterrupt``; SIGTERM's and SIGHUP's (a closed terminal)
default action kills the process on the spot, so no ``finally`` or ``except`` runs and
temporary folders stay behind. :func:`stop_on_signals` makes all three raise
:class:`~hit_sim.errors.Interrupted` (a ``KeyboardInterrupt``), so the same
clean-up code handles either, and :func:`quiet_signals` keeps a second signal
from cutting that clean-up short. :func:`held_signals` holds them over a step that
must not be cut in half (a worker's start).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any

from hit_sim.errors import Interrupted

__all__ = ["STOP_SIGNALS", "command", "exit_status", "held_signals", "hold_while_loading", "quiet_signals",
           "signal_name", "stop_on_signals"]

STOP_SIGNALS: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _raise(signum: int, frame: FrameType | None) -> None:
    raise Interrupted(signum)


@contextlib.contextmanager
def _handling(handler: Callable[[int, FrameType | None], None]) -> Iterator[dict[int, Any]]:
    """Within the block, ``handler`` handles SIGINT and SIGTERM; yields the handlers it replaced,
    which are restored after."""
    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield previous
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted`; handlers restored after."""
    with _handling(_raise):
        yield


@contextlib.contextmanager
def held_signals() -> Iterator[None]:
    """Within the block, the stop signals wait: they act as they would have once it ends.

    Python runs a signal's handler in the main thread whichever thread the system delivered it to
    (numpy's and numba's threads do not block signals), so blocking the signals in the main
    thread alone does not keep a handler from raising inside the block; holding the handler does.
    Outside the main thread (where no handler runs) the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        caught.append(signum)

    previous: dict[int, Any] = {}
    try:
        with _handling(hold) as previous:
            yield
    finally:  # (the handlers restored: the signal acts as it would have, even after an error)
        if caught:
            signum = caught[0]
            handler = previous[signum]
            if callable(handler):
                handler(signum, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(signum)


def quiet_signals() -> None:
    """Ignore further stop signals (call once an interruption is being cleaned up)."""
    for s in STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)


def signal_name(exc: KeyboardInterrupt) -> str:
    """The signal's name (``SIGTERM``, ``SIGHUP``) for an :class:`Interrupted`, else ``SIGINT``."""
    signum = getattr(exc, "signum", signal.SIGINT)
    return signal.Signals(signum).name


def exit_status(exc: KeyboardInterrupt) -> int:
    """The shell's status for a process stopped by the signal: 128 + its number (130, 143, 129)."""
    return 128 + int(getattr(exc, "signum", signal.SIGINT))


_LOADING: list[int] = []  # stop signals that arrived while a command's modules loaded


def _hold_early(signum: int, frame: FrameType | None) -> None:
    _LOADING.append(signum)


def hold_while_loading() -> None:
    """For a command's ``__main__`` module, before its own imports: a stop signal that arrives while
    the modules load (numpy, MuJoCo: up to a fifth of a second) is held, and :func:`command` acts on
    it as soon as it runs, in one line, instead of a traceback from inside an import."""
    for s in STOP_SIGNALS:
        signal.signal(s, _hold_early)


def command(main: Callable[[], int]) -> int:
    """Run a command line's ``main`` with the stop signals raising from its first line: a signal in
    its imports, parsing or set-up (before ``main``'s own handling of it, or after) is one line,
    ``hit_sim: interrupted by SIGX``, and its exit status, not a traceback or a silent death. The
    entry points' ``__main__`` call this; imported, a command installs no handler."""
    import sys

    try:
        with stop_on_signals():
            if _LOADING:  # it came while the command loaded
                raise Interrupted(_LOADING[0])
            return main()
    except KeyboardInterrupt as exc:
        quiet_signals()
        print(f"hit_sim: interrupted by {signal_name(exc)}", file=sys.stderr)
        return exit_status(exc)
