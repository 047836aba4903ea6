"""A trial's fingerprint for the every-key test: a hash of its metrics and every trace array."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from hit_sim.intention.hmm import NearestGoal


def fingerprint(payload: tuple[Mapping[str, Any], str]) -> str:
    """Run the resolved scenario ``payload[0]`` and hash what it produced (``payload[1]`` is a label)."""
    from hit_sim.scenario import scenario_from_dict
    from hit_sim.study.results import to_jsonable
    from hit_sim.trial import run_trial

    result = run_trial(scenario_from_dict(payload[0], payload[1]))
    metrics = {k: v for k, v in to_jsonable(dict(result.metrics)).items() if k != "version"}
    h = hashlib.sha256(json.dumps(metrics, sort_keys=True).encode())
    for key in sorted(result.trace):
        arr = np.ascontiguousarray(result.trace[key])
        h.update(key.encode() + str(arr.dtype).encode() + str(arr.shape).encode() + arr.tobytes())
    return h.hexdigest()


class NearestGoalTracker(NearestGoal):
    """A stand-in low-level tracker named by import path (the registered ``nearest``'s softmax of the
    negative distance to each goal)."""
