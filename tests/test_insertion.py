"""hit_sim.cell.insertion: its tolerances come from the scenario's insertion section."""

from __future__ import annotations

import numpy as np

from hit_sim.scenario import scenario_from_dict
from hit_sim.world import build_world


def test_insertion_keys_reach_the_model() -> None:
    sc = scenario_from_dict({"insertion": {"jam_offset": 0.001, "yaw_tolerance_deg": 2.0,
                                           "insertion_force": 5.0}})
    ins = build_world(sc).insertion
    assert ins.params.jam_offset == 0.001 and ins.params.insertion_force == 5.0
    assert ins._yaw_tolerance == np.deg2rad(2.0)


def test_a_part_asleep_under_a_guide_wakes_when_the_guide_is_re_aimed() -> None:
    """MuJoCo's island sleeping: a part that came to rest under one guide weld falls asleep, and a weld
    switched on or re-aimed does not wake it by itself; the insertion model wakes the part's tree
    whenever it aims a guide (a plug that stalled in the mouth during its centring stayed there
    asleep when the seating guide took over, and the push counted as wedged)."""
    import mujoco

    from hit_sim.cell.insertion import GuidePhase
    from hit_sim.config import Scenario
    from hit_sim.world import build_world

    w = build_world(Scenario(system="hit", seed=0, time_limit=5.0))
    m, d, ins = w.model, w.data, w.insertion
    male = ins.male_body[0]
    for _ in range(1500):  # the parts in the preparation area come to rest and sleep
        mujoco.mj_step(m, d)
    assert not d.body_awake[male]
    start = ins.male_pos(d, 0).copy()
    target = start - ins.female_pos(d, 0) + [0.0, 0.0, 0.02]  # 2 cm up from where it lies
    ins._guide_to(d, 0, target, 0.0, GuidePhase.KNOCK)
    for _ in range(100):
        mujoco.mj_step(m, d)
    assert ins.male_pos(d, 0)[2] - start[2] > 0.015  # awake: the weld lifted it
