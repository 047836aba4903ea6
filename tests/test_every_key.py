"""Every scalar scenario key changes a short trial's metrics or trace (or its doc says why it cannot).

Each key is set to another value within its range on a short seeded trial, in a
context where it acts (the system and trial length it needs), and the trial's
fingerprint (metrics and every trace array, ``tests/data/key_probe.py``) must
differ from the same context's baseline. Keys whose doc says "(output only" or
"(rarely matters" are exempt, and the test checks which say so; so is the
``reward`` and ``cost`` sections, which only the environments read (their docstrings say so).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import pytest

from hit_sim import config
from hit_sim.scenario import _hints, apply_overrides, load_scenario, scenario_to_dict

REPO = Path(__file__).resolve().parents[1]

# Values far enough from the default to act within the context's trial.
VALUES: dict[str, Any] = {
    "system": "coexistence", "seed": 1, "human.subject": "s3", "human.order_model": "habit",
    "tracking.low.transition": str(REPO / "tests" / "data" / "task_prior.json"),
    "tracking.low.kind": "tests.data.key_probe:NearestGoalTracker", "tracking.low.goal_half_size": 0.1,
    "human.max_adjustments": 0, "human.max_guided_adjustments": 0, "perception.rate_hz": 15.0,
    "control.detect_prob": 0.99, "control.detect_hold": 10.0, "control.finish_prob": 0.05, "control.coop_prob": 0.02,
    "control.coop_hold": 0.05, "control.apf_gain": 2.0, "control.admittance_mass": 20.0,
    "control.admittance_damping": 300.0, "control.contact_force": 20.0, "control.admittance_deadband": 10.0,
    "control.release_force": 10.0, "control.release_time": 3.0, "control.smoothing_window": 30,
    "control.guided_speed_scale": 0.05, "tracking.high.min_speed": 1.0,
    "insertion.insertion_force": 40.0, "insertion.capture_tolerance": 0.0002, "insertion.yaw_tolerance_deg": 0.05,
    "insertion.seat_height_tolerance": 0.0, "insertion.jam_offset": 0.0005, "insertion.knock_distance": 0.02,
    "ssm.max_tcp_speed": 0.02, "ssm.crawl_speed": 0.5, "ssm.resume_speed": 0.5, "ssm.human_speed": "iso13855",
    "safety.force_limit_time": 0.0, "scene.wrist_stiffness": 1.0e5,
}
# (system, time limit [s]) where a key acts; the rest: hit, 20 s.
CONTEXTS: dict[str, tuple[str, float]] = {
    **{k: ("cooperation", 30.0) for k in (
        "control.guided_speed_scale", "control.admittance_mass", "control.admittance_damping",
        "control.contact_force", "control.admittance_deadband", "control.release_force")},
    # (the slower press over a part delays the first release past 30 s on this physics)
    "control.release_time": ("cooperation", 60.0),
    # The robot's tool force limit: a press's impact passes 150 N for a few milliseconds.
    "safety.force_limit_time": ("cooperation", 30.0),
    **{k: ("hit", 60.0) for k in (
        "control.detect_prob", "control.detect_hold", "control.coop_hold", "control.apf_gain",
        "control.smoothing_window", "human.max_guided_adjustments", "tracking.high.min_speed")},
    "human.max_adjustments": ("coexistence", 90.0), "control.finish_prob": ("hit", 60.0),
    "control.coop_prob": ("hit", 90.0),
    **{k: ("coexistence", 90.0) for k in (
        "insertion.insertion_force", "insertion.capture_tolerance", "insertion.yaw_tolerance_deg",
        "insertion.seat_height_tolerance", "insertion.jam_offset", "insertion.knock_distance")},
    # The speed law's own keys act only where it is in charge (S_p's terms change every system's trace).
    **{k: ("coexistence_ssm", 20.0) for k in ("ssm.max_tcp_speed", "ssm.crawl_speed")},
    # (the first stops that the hysteresis releases come after 20 s since the 500 Hz check's shorter T_r)
    "ssm.resume_speed": ("hit_ssm", 30.0),
}
EXEMPT = ("(output only", "(rarely matters")
ENV_ONLY = ("reward.", "cost.")  # the sections only the environments read


def _exempt(key: str, f: dataclasses.Field[Any]) -> bool:
    """Output-only or rare keys say so in their doc; the reward and cost sections only feed the environments."""
    return any(e in f.metadata["doc"] for e in EXEMPT) or key.startswith(ENV_ONLY)


def _scalar_keys(cls: type = config.Scenario, prefix: str = "") -> list[tuple[str, Any, dataclasses.Field[Any]]]:
    out = []
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        tp, key = hints[f.name], prefix + f.name
        if dataclasses.is_dataclass(tp):
            out += _scalar_keys(tp, key + ".")
        elif tp in (float, int, bool, str) or tp == (float | None):
            out.append((key, tp, f))
    return out


def _other_value(key: str, tp: Any, f: dataclasses.Field[Any], limit: float) -> Any:
    if key in VALUES:
        return VALUES[key]
    if key == "time_limit":
        return 0.7 * limit
    if tp is bool:
        return not f.default
    lo, hi, d = f.metadata.get("lo"), f.metadata.get("hi"), f.default
    v = 1.5 * d
    if hi is not None and v > hi:
        v = 0.5 * (d + lo)
    return int(round(v)) if tp is int else float(v)


def test_the_key_list_is_complete() -> None:
    keys = {k for k, _, _ in _scalar_keys()}
    assert len(keys) > 50 and {"perception.rate_hz", "tracking.low.goal_half_size", "control.push_force"} <= keys
    assert set(VALUES) <= keys and set(CONTEXTS) <= keys
    assert "do not depend on them" in " ".join((config.RewardConfig.__doc__ or "").split())
    assert "only the environments read them" in " ".join((config.CostConfig.__doc__ or "").split())
    exempt = {k for k, _, f in _scalar_keys() if _exempt(k, f) and not k.startswith(ENV_ONLY)}
    assert exempt == {"name", "output.figures", "output.video", "output.fps", "output.width", "output.height",
                      "perception.occlusion", "control.contact_switch", "safety.tool_force_limit",
                      "scene.wrist_damping"}


@pytest.mark.slow
def test_every_scalar_key_changes_a_short_trial(monkeypatch: pytest.MonkeyPatch) -> None:
    from hit_sim.study.executors import ProcessExecutor, WorkerLost
    from tests.data.key_probe import fingerprint

    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    base = load_scenario(REPO / "scenarios" / "hit.yaml", ["output.figures=false", "seed=0"])
    tasks: list[tuple[str, Any]] = []
    contexts: set[tuple[str, float]] = set()
    expected: dict[str, str] = {}
    for key, tp, f in _scalar_keys():
        if _exempt(key, f):
            continue
        system, limit = CONTEXTS.get(key, ("hit", 20.0))
        context = apply_overrides(base, {"system": system, "time_limit": limit})
        contexts.add((system, limit))
        value = _other_value(key, tp, f, limit)
        assert value != f.default and value != dataclasses.asdict(context).get(key, object()), key
        tasks.append((key, (scenario_to_dict(apply_overrides(context, {key: value})), f"{key}={value}")))
        expected[key] = f"{system}/{limit}"
    for system, limit in sorted(contexts):
        tasks.append((f"{system}/{limit}", (scenario_to_dict(apply_overrides(
            base, {"system": system, "time_limit": limit})), "baseline")))
    with ProcessExecutor(2) as pool:
        results = dict(pool.run(fingerprint, tasks))
    lost = {k: v for k, v in results.items() if isinstance(v, WorkerLost)}
    assert not lost
    unchanged = sorted(k for k, ctx in expected.items() if results[k] == results[ctx])
    assert unchanged == []
