"""hit_sim.insertion: its tolerances come from the scenario's insertion section."""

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
