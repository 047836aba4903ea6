"""A stand-in for ``hit_sim.trial.run_trial`` used by the sweep and CLI tests.

Deterministic in the scenario (seed, system, subject), a little slow so that a
sweep can be killed partway, and able to fail on request
(``control.push_force == 13.0`` raises; ``== 14.0`` reports divergence;
``== 15.0`` ends its process with ``os._exit(3)``; ``== 16.0`` segfaults it).
"""

from __future__ import annotations

import dataclasses
import os
import signal
import time
import zlib
from collections.abc import Callable
from typing import Any

import numpy as np

from hit_sim.config import Scenario


@dataclasses.dataclass(frozen=True)
class FakeResult:
    metrics: dict[str, Any]
    trace: dict[str, np.ndarray]


def run_trial(scenario: Scenario, progress: Callable[[float], None] | None = None) -> FakeResult:
    if scenario.control.push_force == 13.0:
        raise RuntimeError("fake trial asked to fail")
    if scenario.control.push_force == 15.0:
        os._exit(3)
    if scenario.control.push_force == 16.0:
        os.kill(os.getpid(), signal.SIGSEGV)
    key = zlib.crc32(f"{scenario.system}/{scenario.human.subject}/{scenario.seed}".encode())
    rng = np.random.default_rng(key)
    time.sleep(0.15)
    if progress is not None:
        progress(scenario.time_limit)
    guided = scenario.system != "coexistence"
    automated = scenario.system != "cooperation"
    metrics = {
        "system": scenario.system,
        "subject": scenario.human.subject,
        "seed": scenario.seed,
        "task_sequence": [int(i) for i in rng.permutation(4) + 1],
        "completed": bool(rng.random() < 0.7),
        "completion_time": float(rng.uniform(30, 120)),
        "automated_path": float(rng.uniform(2, 4)) if automated else None,
        "guided_path": float(rng.uniform(0.5, 2.5)) if guided else None,
        "human_force": float(rng.uniform(0.3, 6)) if guided else None,
        "human_energy": float(rng.uniform(3, 25)) if guided else None,
        "failures": int(rng.integers(0, 3)),
        "termination": "diverged" if scenario.control.push_force == 14.0 else "completed",
    }
    n = 5
    trace = {"t": np.arange(n) / 30.0, "tcp": rng.normal(size=(n, 3)),
             "low_labels": np.array(["part_1", "part_2", "part_3", "part_4", "prep"])}
    return FakeResult(metrics, trace)
