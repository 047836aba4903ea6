"""hit_sim.study.metrics: the metrics.json record, computed exactly on small synthetic cases."""

from __future__ import annotations

import numpy as np
import pytest

from hit_sim.study.metrics import (
    MetricsAccumulator,
    majority_share,
    tracking_delay,
    tracking_metrics,
)


def _trace(n: int = 4) -> dict[str, np.ndarray]:
    return {"t": np.arange(n) / 30.0, "gt_low": np.zeros(n, int), "p_low": np.tile([0.9, 0.1], (n, 1)),
            "gt_high": np.zeros(n, int), "p_high": np.tile([0.8, 0.2], (n, 1))}


def _record(termination: str, *, assembled: tuple[float, ...], duration: float, time_limit: float = 240.0):
    acc = MetricsAccumulator(has_coexistence=True, has_cooperation=False, dt_physics=0.002)
    for n, t in enumerate(assembled, start=1):
        acc.add_assemblies(n, t)
    return acc.finish(system="coexistence", subject="s1", seed=0, task_sequence=(1, 2, 3, 4),
                      time_limit=time_limit, termination=termination, duration=duration, ticks=4,
                      n_assembled=len(assembled), push_attempts=0, failed_pushes=0, adjustments=0,
                      ik_failures=0, trace=_trace())


@pytest.mark.parametrize(("termination", "assembled", "duration", "expected", "completed"), [
    # All four pairs assembled: the last assembly (the trial ends a tick later).
    ("completed", (10.0, 20.0, 30.0, 41.5), 41.5 + 1 / 30, 41.5, True),
    # The human gave up with two pairs left: the task ended when the trial did, failures included
    # (the paper's Table I: 104.2 s with 1.2 failed pairs), not at the time limit.
    ("gave_up", (12.0, 30.0), 87.3, 87.3, False),
    # Neither happened: the time limit.
    ("time_limit", (12.0,), 240.0, 240.0, False),
    ("diverged", (), 3.0, 240.0, False),
])
def test_completion_time_is_when_the_task_ended(termination: str, assembled: tuple[float, ...], duration: float,
                                                expected: float, completed: bool) -> None:
    m = _record(termination, assembled=assembled, duration=duration)
    assert m["completion_time"] == expected
    assert m["completed"] is completed
    assert m["failures"] == 4 - len(assembled)
    assert m["sim_time"] == duration


def _onehot(labels: list[int], k: int) -> np.ndarray:
    p = np.full((len(labels), k), 0.1 / (k - 1))
    p[np.arange(len(labels)), labels] = 0.9
    return p


def test_tracking_delay_exact() -> None:
    t = np.arange(12) * 0.5
    gt = np.array([0, 0, 0, 1, 1, 1, 1, 2, 2, 0, 0, 0])
    # Ticks 3-6 hold 1: the tracker turns at tick 5 (delay 1.0 s). Ticks 7-8 hold 2: never matched
    # (missed). Ticks 9-11 hold 0: the tracker already says 0 at tick 9 (delay 0).
    tracked = [0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0]
    delay, missed = tracking_delay(t, gt, _onehot(tracked, 3))
    assert delay == 0.5  # median of (1.0, 0.0)
    assert missed == 1
    # The first tick is not a change; a trial whose ground truth never changes has no delay.
    assert tracking_delay(t, np.zeros(12, int), _onehot([1] * 12, 3)) == (None, 0)
    # A match after the ground truth moved on does not count for the earlier change.
    delay, missed = tracking_delay(t[:6], np.array([0, 1, 1, 0, 0, 0]), _onehot([0, 0, 0, 0, 1, 1], 2))
    assert (delay, missed) == (0.0, 1)
    # Three matched changes: the median is the middle one.
    gt = np.array([0, 1, 1, 1, 0, 0, 0, 1, 1, 1])
    tracked = [0, 0, 0, 1, 0, 0, 0, 0, 1, 1]
    assert tracking_delay(np.arange(10) / 30.0, gt, _onehot(tracked, 2)) == pytest.approx((1 / 30.0, 0))


def test_majority_share_and_the_record() -> None:
    assert majority_share(np.array([0, 0, 1, 0, 2])) == 0.6
    assert majority_share(np.array([3])) == 1.0
    trace = {"t": np.arange(5) / 30.0, "gt_low": np.array([4, 4, 0, 0, 0]), "p_low": _onehot([4, 4, 4, 0, 0], 6),
             "gt_high": np.array([0, 0, 0, 1, 1]), "p_high": _onehot([0, 0, 0, 0, 0], 2)}
    m = tracking_metrics(trace)
    assert m["tracking_accuracy_low"] == 0.8 and m["majority_share_low"] == 0.6
    assert m["tracking_accuracy_high"] == 0.6 and m["majority_share_high"] == 0.6
    assert m["tracking_delay_low"] == pytest.approx(1 / 30.0) and m["tracking_missed_low"] == 0
    assert m["tracking_delay_high"] is None and m["tracking_missed_high"] == 1


def test_unknown_labels_are_left_out() -> None:
    # A driven run (a person at the mouse) has no ground truth: -1 on every tick.
    n = 6
    trace = {"t": np.arange(n) / 30.0, "gt_low": np.full(n, -1), "p_low": _onehot([0] * n, 6),
             "gt_high": np.array([-1, -1, 0, 0, 1, 1]), "p_high": _onehot([0, 0, 0, 1, 1, 1], 2)}
    m = tracking_metrics(trace)
    assert m["tracking_accuracy_low"] is None and m["majority_share_low"] is None
    assert m["tracking_delay_low"] is None and m["tracking_missed_low"] == 0
    # High: 4 known ticks; the change from unknown to 0 is no change of intention, 0 -> 1 is (delay 0).
    assert m["tracking_accuracy_high"] == 0.75 and m["majority_share_high"] == 0.5
    assert (m["tracking_delay_high"], m["tracking_missed_high"]) == (0.0, 0)
