"""Short seeded trials of each system, fingerprinted: metrics and the SHA-1 of every trace array.

``tests/fingerprints.json`` records the package versions and the machine it was made on
(:mod:`hit_sim.versions`). There the trials must match it to the bit: a change that restructures
leaves every metric and every trace array as it is. Anywhere else (other versions within the
declared ranges, another processor) floating-point results differ in their last digits and grow
apart over a trial, so the metrics are compared within the tolerance below and the traces not at
all; a real change of behaviour still moves a metric past it. A change that alters results on
purpose regenerates the store, in its own commit, with ``python tests/test_fingerprints.py --update``
on the versions ``requirements.lock`` names.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hit_sim.scenario import load_scenario
from hit_sim.trial import run_trial
from hit_sim.versions import machine, result_versions

STORE = Path(__file__).with_name("fingerprints.json")
CASES = (("hit", 0, "s1"), ("hit", 3, "s4"), ("coexistence", 1, "s2"), ("cooperation", 2, "s5"))
TIME_LIMIT = 20.0  # [s] long enough for reaches, a push and guidance
# Off the recorded setup a float metric may move by REL_TOL of its value plus ABS_TOL (in its own unit:
# m, N, s, J, a share); counts, flags, labels and sequences must be equal. Chosen: MuJoCo 4.0.1, 4.1.0
# and 4.2.0 (with the lower bounds of the other ranges too) moved no metric of ten 45 s trials by more
# than 2.2e-5 of its value (docs/speed.md, "Versions"), while a change of the model, such as solmix
# giving way to geom priority, moved them by 0.1-45 %.
REL_TOL = 1e-3
ABS_TOL = 1e-6


def made_with() -> dict[str, Any]:
    """The setup a fingerprint depends on: the result-changing packages' versions and the machine."""
    return {"versions": result_versions(), "machine": machine()}


def fingerprint(system: str, seed: int, subject: str) -> dict[str, Any]:
    sc = load_scenario(system, {"seed": seed, "human.subject": subject, "time_limit": TIME_LIMIT})
    result = run_trial(sc)
    metrics = {k: v for k, v in result.metrics.items() if k != "version"}
    trace = {k: f"{v.dtype} {v.shape} {hashlib.sha1(np.ascontiguousarray(v).tobytes()).hexdigest()}"
             for k, v in sorted(result.trace.items())}
    return json.loads(json.dumps({"metrics": metrics, "trace": trace}))  # the JSON round trip of the store


def metric_differences(stored: dict[str, Any], now: dict[str, Any], rel: float, abs_: float) -> list[str]:
    """``key: stored -> now`` for each metric outside the tolerance (floats) or not equal (the rest)."""
    out = []
    for key in sorted(stored.keys() | now.keys()):
        a, b = stored.get(key), now.get(key)
        if isinstance(a, float) and isinstance(b, float) and math.isfinite(a) and math.isfinite(b):
            ok = abs(a - b) <= abs_ + rel * abs(a)
        else:
            ok = a == b
        if not ok:
            out.append(f"{key}: {a!r} -> {b!r}")
    return out


def setup_differences(recorded: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """What differs between the setup the store was made with and this one."""
    out = [f"{k} {v} (recorded {recorded['versions'].get(k)})"
           for k, v in now["versions"].items() if recorded["versions"].get(k) != v]
    if recorded["machine"] != now["machine"]:
        out.append(f"machine {now['machine']!r} (recorded {recorded['machine']!r})")
    return out


def _key(case: tuple[str, int, str]) -> str:
    return "/".join(map(str, case))


def test_metric_differences_tolerates_floats_only() -> None:
    stored = {"t": 10.0, "n": 3, "done": True, "seq": [1, 2], "none": None}
    assert metric_differences(stored, dict(stored, t=10.0 * (1 + 0.9 * REL_TOL)), REL_TOL, 0.0) == []
    assert metric_differences(stored, dict(stored, t=10.0 * (1 + 1.1 * REL_TOL)), REL_TOL, 0.0) == [
        f"t: 10.0 -> {10.0 * (1 + 1.1 * REL_TOL)!r}"]
    assert metric_differences(stored, dict(stored, n=4), 1.0, 1.0) == ["n: 3 -> 4"]
    assert metric_differences(stored, dict(stored, done=False), 1.0, 1.0) == ["done: True -> False"]
    assert metric_differences(stored, dict(stored, none=0.0), 1.0, 1.0) == ["none: None -> 0.0"]
    assert metric_differences(stored, {k: v for k, v in stored.items() if k != "seq"}, 1.0, 1.0) == [
        "seq: [1, 2] -> None"]


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=_key)
def test_trial_matches_its_fingerprint(case: tuple[str, int, str]) -> None:
    store = json.loads(STORE.read_text())
    stored = store["trials"][_key(case)]
    now = fingerprint(*case)
    setup = setup_differences(store["made_with"], made_with())
    if not setup:  # the recorded versions on the recorded machine: every bit
        moved = metric_differences(stored["metrics"], now["metrics"], 0.0, 0.0)
        changed = sorted(k for k in stored["trace"].keys() | now["trace"].keys()
                         if stored["trace"].get(k) != now["trace"].get(k))
        assert not moved and not changed, (
            f"on the versions and machine the fingerprints were made with, the results changed: metrics "
            f"{moved or 'none'}; trace arrays {changed or 'none'}")
    else:
        moved = metric_differences(stored["metrics"], now["metrics"], REL_TOL, ABS_TOL)
        assert not moved, (
            f"metrics moved past the tolerance (rel {REL_TOL}, abs {ABS_TOL}): {moved}; this setup differs "
            f"from the recorded one in: {', '.join(setup)}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--update"]:
        sys.exit("usage: python tests/test_fingerprints.py --update")
    store = {"made_with": made_with(), "trials": {_key(c): fingerprint(*c) for c in CASES}}
    STORE.write_text(json.dumps(store, indent=1, sort_keys=True) + "\n")
    print(f"wrote {STORE}")
