"""The work cell as an environment: native (:class:`CellEnv`), Gymnasium (:class:`HitEnv`) and dm_env faces.

``import hit_sim.env`` registers the Gymnasium environments ``hit_sim/Assembly-v0`` (the Dict action
the built-in systems give) and ``hit_sim/AssemblyFlat-v0`` (a flat ``Box(-1, 1)`` action)::

    import gymnasium
    import hit_sim.env

    env = gymnasium.make("hit_sim/Assembly-v0", scenario="scenarios/hit.yaml")

Both are registered with ``max_episode_steps`` 7200, the default scenario's 240 s at 30 Hz (a
scenario's own ``time_limit`` truncates the episode too; pass ``max_episode_steps`` to ``make``
for a longer one). ``gymnasium.make`` passes ``subjects``, ``split`` and ``action_repeat`` (and
``residual`` for the flat face) on to the environment.

The dm_env face (:class:`hit_sim.env.dm.HitDmEnv`) is imported on its own, since it loads
dm_control.
"""

import gymnasium

from hit_sim.env.cell import CellEnv, Step, Timer
from hit_sim.env.gym_env import DictPolicy, HitEnv, HitFlatEnv

ENV_ID = "hit_sim/Assembly-v0"
FLAT_ENV_ID = "hit_sim/AssemblyFlat-v0"  # a Box(-1, 1, (4,)) action: TCP velocity and push (HitFlatEnv)

# The default scenario's ticks: 240 s at 30 Hz (hit_sim.config.Scenario.time_limit).
MAX_EPISODE_STEPS = 7200

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="hit_sim.env.gym_env:HitEnv", max_episode_steps=MAX_EPISODE_STEPS)
if FLAT_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=FLAT_ENV_ID, entry_point="hit_sim.env.gym_env:HitFlatEnv",
                       max_episode_steps=MAX_EPISODE_STEPS)

__all__ = ["ENV_ID", "FLAT_ENV_ID", "MAX_EPISODE_STEPS", "CellEnv", "DictPolicy", "HitEnv", "HitFlatEnv", "Step", "Timer"]
