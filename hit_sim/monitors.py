"""Safety monitors: pure functions of ``(model, data, index)``.

They read MuJoCo's state and change nothing, so the trial loop, the
environments and a user's own code can call them at any time.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hit_sim._kernels import min_sphere_gap
from hit_sim.world import CellIndex


def human_robot_contact(model: mujoco.MjModel, data: mujoco.MjData, index: CellIndex) -> bool:
    """Whether any active contact joins a human geom and a robot geom."""
    n = data.ncon
    if n == 0:
        return False
    g = data.contact.geom[:n]
    h, r = index.is_human, index.is_robot
    return bool(np.any((h[g[:, 0]] & r[g[:, 1]]) | (h[g[:, 1]] & r[g[:, 0]])))


def separation(model: mujoco.MjModel, data: mujoco.MjData, index: CellIndex, cap: float = 1.0) -> float:
    """Smallest distance [m] between the human's geoms and the robot's, or ``cap`` [m] if none is closer.

    A caller that tracks a running minimum passes it as ``cap``: only a new minimum matters, and
    pairs whose bounding spheres are farther apart than the best distance so far are skipped.
    """
    best = cap
    if min_sphere_gap(data.geom_xpos, index.human_geoms, index.robot_geoms, index.human_rbound,
                      index.robot_rbound) >= best:
        return best  # (the usual case: one compiled pass, no pair can set a new minimum)
    hx = data.geom_xpos[index.human_geoms]
    rx = data.geom_xpos[index.robot_geoms]
    lower = np.linalg.norm(hx[:, None, :] - rx[None, :, :], axis=2)
    lower -= index.human_rbound[:, None]
    lower -= index.robot_rbound[None, :]
    fromto = np.zeros(6)
    n_robot = len(index.robot_geoms)
    for flat in np.argsort(lower, axis=None):
        i, j = divmod(int(flat), n_robot)
        if lower[i, j] >= best:
            break
        dist = mujoco.mj_geomDistance(model, data, int(index.human_geoms[i]), int(index.robot_geoms[j]),
                                      best, fromto)
        best = min(best, dist)
    return best


__all__ = ["human_robot_contact", "separation"]
