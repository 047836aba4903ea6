"""The benchmark's bookkeeping on tiny runs (its figures themselves are machine-dependent)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hit_sim.study import bench


def test_trial_figures_account_for_the_wall_time() -> None:
    out = bench.bench_trials(repeats=1, time_limit=2.0, systems=("hit",), bare_steps=340)["hit"]
    share = out["time_share"]
    # The loop's parts (setup aside) cover the trial's wall time, and nothing is counted twice.
    assert 0.95 <= sum(share.values()) <= 1.0 + 1e-9
    assert out["costliest"] == max(share, key=share.get)
    rest = {k: v for k, v in share.items() if k != "physics"}
    assert out["costliest_besides_physics"] == max(rest, key=rest.get)
    rtf = out["realtime_factor"]["median"]
    own = out["wall_over_trial_physics"]["median"]
    assert rtf > 0.0 and math.isfinite(rtf)
    # Wall over the trial's own physics time is 1 / its physics share.
    assert abs(own - 1.0 / share["physics"]) < 1e-9 * own


def test_targets_and_report_name_what_is_missed() -> None:
    trial = {"realtime_factor": {"median": 20.0, "min": 19.0, "max": 21.0, "n": 1},
             "wall_over_bare_physics": {"median": 3.0, "min": 3.0, "max": 3.0, "n": 1},
             "wall_over_trial_physics": {"median": 2.5, "min": 2.5, "max": 2.5, "n": 1},
             "time_share": {"physics": 0.4, "control": 0.3, "tracking": 0.3},
             "costliest": "physics", "costliest_besides_physics": "control"}
    report = {"machine": {"hit_sim": "x", "cpus": 2, "mujoco": "m", "python": "p"},
              "physics": {"steps_per_s": {"median": 5e4, "min": 4e4, "max": 6e4, "n": 1},
                          "realtime_factor": 100.0, "steps_per_s_arm_still": {"median": 6e4}},
              "trials": {"hit": trial},
              "env": {"random_policy_steps_per_s": {"median": 180.0}, "hit_policy_steps_per_s": {"median": 540.0},
                      "run_trial_ticks_per_s": {"median": 550.0}},
              "trackers": {"low_update_ms": 0.02, "high_update_ms": 0.06},
              "render": {"error": "no GL"},
              "sweep": {"cores": 2, "trials_per_min_1w": 100.0, "trials_per_min_2w": 190.0, "speedup": 1.9,
                        "trial_slowdown_all_cores": 1.05}}
    report["targets"] = bench._targets(report)
    t = report["targets"]
    assert t["hit_realtime_30x"] == {"value": 20.0, "met": False}
    assert t["hit_wall_le_2x_physics"] == {"value": 3.0, "met": False}
    assert t["sweep_speedup_1_to_2"]["met"] is True
    # 150 trials x 81.3 s at 20x on 1.9 workers: 321 s, over the 5 minutes.
    assert abs(t["ablation_under_5_min_estimate"]["value_s"] - 150 * 81.3 / 20.0 / 1.9) < 1e-6
    assert t["ablation_under_5_min_estimate"]["met"] is False
    text = bench.format_report(report)
    assert "target hit_realtime_30x: MISSED (20.00)" in text
    assert "of the rest of the loop (besides MuJoCo's step): control" in text
    assert "render: unavailable (no GL)" in text
    assert "environment: 180 steps/s under a random policy, 540 under the HIT system" in text


@pytest.mark.slow
def test_fidelity_figures_report_each_fix_and_saturation() -> None:
    fi = bench.bench_fidelity(time_limit=3.0, systems=("coexistence",))
    cost = fi["cost_share_of_hit_trial"]
    assert set(cost) == {"contact_forces", "ft_low_pass", "ramp", "dynamic_person", "parts_by_contact"}
    assert all(np.isfinite(v) for v in cost.values())
    assert fi["total_cost"] == sum(cost.values())
    assert isinstance(fi["saturated_steps"]["coexistence"], int) and fi["saturated_steps"]["coexistence"] >= 0


def test_env_figures_cover_both_faces_in_one_process_and_two_async_workers() -> None:
    """Both faces' steps/s under a random policy and the HIT system (the flat face as a zero
    residual), and under 2 async workers, come from one run with the flat-over-Dict ratio."""
    from hit_sim.study.bench import bench_env

    r = bench_env(repeats=1, time_limit=1.0, vector_steps=20)
    for key in ("random_policy_steps_per_s", "hit_policy_steps_per_s", "flat_random_policy_steps_per_s",
                "flat_hit_residual_steps_per_s", "run_trial_ticks_per_s"):
        assert r[key]["median"] > 0.0, key
    assert r["dict_random_async2_steps_per_s"] > 0.0 and r["flat_random_async2_steps_per_s"] > 0.0
    assert r["flat_over_dict_hit"] == r["flat_hit_residual_steps_per_s"]["median"] / r["hit_policy_steps_per_s"]["median"]
