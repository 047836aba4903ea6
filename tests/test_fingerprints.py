"""Short seeded trials of each system, fingerprinted to the bit: metrics and the SHA-1 of every trace array.

A change that restructures must leave these as they are. A change that alters results on purpose
regenerates them, in its own commit, with ``python tests/test_fingerprints.py --update``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from hit_sim.scenario import load_scenario
from hit_sim.trial import run_trial

REPO = Path(__file__).resolve().parents[1]
STORE = Path(__file__).with_name("fingerprints.json")
CASES = (("hit", 0, "s1"), ("hit", 3, "s4"), ("coexistence", 1, "s2"), ("cooperation", 2, "s5"))
TIME_LIMIT = 20.0  # [s] long enough for reaches, a push and guidance


def fingerprint(system: str, seed: int, subject: str) -> dict:
    sc = load_scenario(REPO / "scenarios" / f"{system}.yaml",
                       {"seed": seed, "human.subject": subject, "time_limit": TIME_LIMIT})
    result = run_trial(sc)
    metrics = {k: v for k, v in result.metrics.items() if k != "version"}
    trace = {k: f"{v.dtype} {v.shape} {hashlib.sha1(np.ascontiguousarray(v).tobytes()).hexdigest()}"
             for k, v in sorted(result.trace.items())}
    return {"metrics": metrics, "trace": trace}


def _key(case: tuple[str, int, str]) -> str:
    return "/".join(map(str, case))


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=_key)
def test_trial_matches_its_fingerprint(case: tuple[str, int, str]) -> None:
    stored = json.loads(STORE.read_text())[_key(case)]
    now = json.loads(json.dumps(fingerprint(*case)))  # the JSON round trip the store went through
    changed = [k for k in stored["trace"] if stored["trace"][k] != now["trace"].get(k)]
    assert now["metrics"] == stored["metrics"]
    assert not changed, f"trace arrays changed: {changed}"
    assert now["trace"].keys() == stored["trace"].keys()


if __name__ == "__main__":
    if sys.argv[1:] != ["--update"]:
        sys.exit("usage: python tests/test_fingerprints.py --update")
    STORE.write_text(json.dumps({_key(c): fingerprint(*c) for c in CASES}, indent=1, sort_keys=True) + "\n")
    print(f"wrote {STORE}")
