"""The work cell as an environment: native (:class:`CellEnv`), Gymnasium and dm_env faces.

``import hit_sim.env`` registers the Gymnasium environment ``hit_sim/Assembly-v0``.
"""

from hit_sim.env.cell import CellEnv, Step, Timer

__all__ = ["CellEnv", "Step", "Timer"]
