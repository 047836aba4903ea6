"""The work cell as an environment: native (:class:`CellEnv`), Gymnasium (:class:`HitEnv`) and dm_env faces.

``import hit_sim.env`` registers the Gymnasium environments ``hit_sim/Assembly-v0`` (the Dict action
the built-in systems give) and ``hit_sim/AssemblyFlat-v0`` (a flat ``Box(-1, 1)`` action)::

    import gymnasium
    import hit_sim.env

    env = gymnasium.make("hit_sim/Assembly-v0", scenario="scenarios/hit.yaml")

The dm_env face (:class:`hit_sim.env.dm.HitDmEnv`) is imported on its own, since it loads
dm_control.
"""

import gymnasium

from hit_sim.env.cell import CellEnv, Step, Timer
from hit_sim.env.gym_env import DictPolicy, HitEnv, HitFlatEnv

ENV_ID = "hit_sim/Assembly-v0"
FLAT_ENV_ID = "hit_sim/AssemblyFlat-v0"  # a Box(-1, 1, (4,)) action: TCP velocity and push (HitFlatEnv)

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="hit_sim.env.gym_env:HitEnv")
if FLAT_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=FLAT_ENV_ID, entry_point="hit_sim.env.gym_env:HitFlatEnv")

__all__ = ["ENV_ID", "FLAT_ENV_ID", "CellEnv", "DictPolicy", "HitEnv", "HitFlatEnv", "Step", "Timer"]
