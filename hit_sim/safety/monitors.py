"""Safety monitors: pure functions of ``(model, data, index)``.

They read MuJoCo's state and change nothing, so the trial loop, the
environments and a user's own code can call them at any time.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hit_sim.safety._kernels import sphere_gaps_into
from hit_sim.world import CellIndex


def human_robot_contact(model: mujoco.MjModel, data: mujoco.MjData, index: CellIndex) -> bool:
    """Whether any active contact joins a human geom and a robot geom."""
    n = data.ncon
    if n == 0:
        return False
    g = data.contact.geom[:n]
    h, r = index.is_human, index.is_robot
    return bool(np.any((h[g[:, 0]] & r[g[:, 1]]) | (h[g[:, 1]] & r[g[:, 0]])))


def closest_pair(model: mujoco.MjModel, data: mujoco.MjData, a: np.ndarray, b: np.ndarray, radius_a: np.ndarray,
                 radius_b: np.ndarray, cap: float = 1.0) -> tuple[float, int, int, np.ndarray | None]:
    """The closest pair of geoms ``a`` (h,) and ``b`` (r,) below ``cap`` [m]: (distance [m], index
    into ``a``, index into ``b``, MuJoCo's ``fromto`` (6,): the points on a's geom and b's), or
    (``cap``, -1, -1, None) if none is closer (``radius_*`` their bounding-sphere radii: pairs in
    the order of their sphere gap, stopping at the first that cannot be closer)."""
    best, pair, best_fromto = cap, (-1, -1), None
    lower = np.empty(len(a) * len(b))
    if sphere_gaps_into(data.geom_xpos, a, b, radius_a, radius_b, lower) >= best:
        return best, -1, -1, None  # (the usual case: one compiled pass, no pair can set a new minimum)
    fromto = np.zeros(6)
    n_b = len(b)
    gaps = lower.tolist()
    for flat in np.argsort(lower).tolist():
        if gaps[flat] >= best:
            break
        i, j = divmod(flat, n_b)
        dist = mujoco.mj_geomDistance(model, data, int(a[i]), int(b[j]), best, fromto)
        if dist < best:
            best, pair, best_fromto = dist, (i, j), fromto.copy()
    return best, pair[0], pair[1], best_fromto


def min_distance(model: mujoco.MjModel, data: mujoco.MjData, a: np.ndarray, b: np.ndarray,
                 radius_a: np.ndarray, radius_b: np.ndarray, cap: float = 1.0) -> float:
    """Smallest distance [m] between geoms ``a`` (h,) and geoms ``b`` (r,), or ``cap`` [m] if none is
    closer (:func:`closest_pair`'s distance)."""
    return closest_pair(model, data, a, b, radius_a, radius_b, cap)[0]


def separation(model: mujoco.MjModel, data: mujoco.MjData, index: CellIndex, cap: float = 1.0) -> float:
    """Smallest distance [m] between the human's geoms and the robot's, or ``cap`` [m] if none is closer.

    A caller that tracks a running minimum passes it as ``cap``: only a new minimum matters, and
    pairs whose bounding spheres are farther apart than the best distance so far are skipped.
    """
    return min_distance(model, data, index.human_geoms, index.robot_geoms, index.human_rbound,
                        index.robot_rbound, cap)


def robot_contact_possible(model: mujoco.MjModel, data: mujoco.MjData, index: CellIndex, horizon: float) -> bool:
    """Whether a robot geom is within ``horizon`` [m] of a human geom or a male part's geom."""
    return (min_distance(model, data, index.human_geoms, index.robot_geoms, index.human_rbound,
                         index.robot_rbound, horizon) < horizon
            or min_distance(model, data, index.part_geoms, index.robot_geoms, index.part_rbound,
                            index.robot_rbound, horizon) < horizon)


def human_contact_forces(data: mujoco.MjData, index: CellIndex) -> np.ndarray:
    """Robot-human contact forces [N] (h,) of the last physics step, one per body region
    (``hit_sim.constants.HUMAN_GEOMS`` order; ISO/TS 15066 limits in ``HUMAN_CONTACT_LIMITS``).

    Each is the magnitude of the net force of every contact between the robot and one of the
    person's geoms, as MuJoCo's contact sensors measured it inside ``mj_step``.
    """
    return np.linalg.norm(data.sensordata[index.human_force_adr], axis=1)


def contact_forces(data: mujoco.MjData, index: CellIndex) -> tuple[float, float, float]:
    """(robot-part, robot-hand, robot-forearm) contact forces [N] of the last physics step.

    Each is the magnitude of the net force of every contact between the robot and one body (the
    largest over the four parts), as MuJoCo's contact sensors measured it inside ``mj_step``. The
    right hand and forearm only; :func:`human_contact_forces` has every region of the person.
    """
    sd = data.sensordata
    part = float(np.max(np.linalg.norm(sd[index.part_force_adr], axis=1)))
    hand, forearm = np.linalg.norm(sd[index.human_force_adr[:2]], axis=1).tolist()
    return part, hand, forearm


def part_contact_force(data: mujoco.MjData, index: CellIndex) -> float:
    """The largest robot-part contact force [N] of the last physics step (over the four parts)."""
    return float(np.max(np.linalg.norm(data.sensordata[index.part_force_adr], axis=1)))


__all__ = ["closest_pair", "contact_forces", "human_contact_forces", "human_robot_contact", "part_contact_force", "min_distance", "robot_contact_possible", "separation"]
