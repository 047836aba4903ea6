"""hit_sim.metrics: the metrics.json record, computed exactly on small synthetic cases."""

from __future__ import annotations

import numpy as np
import pytest

from hit_sim.metrics import MetricsAccumulator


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
