"""hit_sim.interrupt: signals as one exception, and held over a step that must not be cut in half."""

from __future__ import annotations

import os
import signal
import threading

import pytest

from hit_sim.errors import Interrupted
from hit_sim.interrupt import held_signals, stop_on_signals


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_held_signal_acts_when_the_block_ends_not_inside_it(sig: int) -> None:
    done = []
    with stop_on_signals(), pytest.raises(Interrupted) as exc:
        with held_signals():
            os.kill(os.getpid(), sig)
            for _ in range(1000):  # the handler would run at the next bytecode: it waits instead
                pass
            done.append(True)
    assert done == [True] and exc.value.signum == sig


def test_a_signal_delivered_to_another_thread_is_held_too() -> None:
    """Python runs the handler in the main thread whichever thread the system picked: a thread that
    sends the signal to the process (as numpy's threads may receive it) cannot cut the block short."""
    done = []
    with stop_on_signals(), pytest.raises(Interrupted):
        with held_signals():
            t = threading.Thread(target=lambda: signal.pthread_kill(threading.main_thread().ident, signal.SIGTERM))
            t.start()
            t.join()
            for _ in range(1000):
                pass
            done.append(True)
    assert done == [True]


def test_without_a_signal_the_block_leaves_the_handlers_as_they_were() -> None:
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with held_signals():
        pass
    assert {s: signal.getsignal(s) for s in before} == before


def test_a_held_signal_still_acts_when_the_block_raises() -> None:
    with stop_on_signals(), pytest.raises(Interrupted):
        with held_signals():
            os.kill(os.getpid(), signal.SIGTERM)
            raise OSError("the start failed")
