"""The work cell as an environment: native (:class:`CellEnv`), Gymnasium (:class:`HitEnv`) and dm_env faces.

``import hit_sim.env`` registers the Gymnasium environment ``hit_sim/Assembly-v0``::

    import gymnasium
    import hit_sim.env

    env = gymnasium.make("hit_sim/Assembly-v0", scenario="scenarios/hit.yaml")

The dm_env face (:class:`hit_sim.env.dm.HitDmEnv`) is imported on its own, since it loads
dm_control.
"""

import gymnasium

from hit_sim.env.cell import CellEnv, Step, Timer
from hit_sim.env.gym_env import DictPolicy, HitEnv

ENV_ID = "hit_sim/Assembly-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="hit_sim.env.gym_env:HitEnv")

__all__ = ["ENV_ID", "CellEnv", "DictPolicy", "HitEnv", "Step", "Timer"]
