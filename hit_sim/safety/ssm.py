"""Speed and separation monitoring (SSM), ISO/TS 15066:2016 §5.5.4.

The protective separation distance (ISO/TS 15066 Eq. 1, constant speeds over the interval)

    S_p = S_h + S_r + S_s + C + Z_d + Z_r
    S_h = v_h (T_r + T_s)     the person's approach while the robot reacts and stops
    S_r = v_r T_r             the robot's approach while it reacts
    S_s                       the robot's stopping distance at its speed
    C                         intrusion distance (ISO 13855)
    Z_d                       the person's position uncertainty (the tracked keypoints' covariance)
    Z_r                       the robot's position uncertainty

is computed by :func:`protective_separation` from a set of tracked keypoints
(:class:`Keypoints`: positions (k, 3), velocities (k, 3), covariances (k, 3, 3)) and the
separation between a set of human geoms and the robot's (:func:`closest_points`), so a
body with more keypoints and geoms plugs in unchanged. :func:`allowed_speed` inverts
S_p for the robot's speed (S_p is quadratic in it: T_s and S_s come from the measured
stop, :data:`RAMP_STOP`), and :class:`SpeedSeparationMonitor` turns it into the
coexistence module's speed limit with a protective stop and hysteresis.
:func:`measure_stop` runs the simulated arm's own controlled stop (docs/ssm.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.config import SSMConfig
from hit_sim.errors import ConfigError
from hit_sim.human import anthropometry as A
from hit_sim.robot.controller import ArmIndices, apply_joint_velocities, ramp_rates
from hit_sim.safety._kernels import seen_approach
from hit_sim.safety.monitors import closest_pair

# ISO/TS 15066:2016 §5.5.4.2.3 (after ISO 13855:2010 §6.2.3, K = 1600 mm/s): the speed of a person
# whose speed is not monitored, in the direction that reduces the separation most. (ISO 13855
# takes K = 2000 mm/s for hand/arm approach within 500 mm; 1.6 m/s is what ISO/TS 15066 names.)
ISO_HUMAN_SPEED = 1.6  # [m/s]
# ISO 13855:2010 §6.2.3, C = 8 (d - 14 mm) for a detection capability 14 mm < d <= 40 mm.
ISO13855_C_SLOPE = 8.0  # [-]
ISO13855_C_D0 = 0.014  # [m]
# The separation query looks this far; farther is reported as it (chosen: S_p at the UR5e's 1 m/s is
# under 0.4 m with 1.6 m/s for the person, and at 1 m of separation the speed law allows 1 m/s).
SEPARATION_HORIZON = 1.0  # [m]
# A keypoint whose filter's position std exceeds this is lost (chosen: three to four times the views'
# 1.2-1.5 cm detection noise; a keypoint hidden for about a second, self-occluded or out of view, passes it).
STALE_STD = 0.05  # [m]
# A robot point moves "toward the person" faster than this (chosen: above the servo's creep at rest).
TOWARD_SPEED = 0.005  # [m/s]
_ORIGIN = np.zeros(3)  # stands in for an unknown robot point (its speed toward it is not used)
# The speed law's limit is rounded down to this step, so the controller caches a bounded set of
# joint-speed limits (chosen: 1 % of the UR5e's 1 m/s).
SPEED_STEP = 0.01  # [m/s]


@dataclass(frozen=True)
class StoppingModel:
    """Stopping time and distance of the arm at TCP speed ``v`` [m/s], fitted to a measurement.

    ``T_s(v) = time_offset + v / decel``, ``S_s(v) = distance_offset_s v + v**2 / (2 decel)``:
    a constant deceleration ``decel`` [m/s^2] after a delay (``time_offset`` [s],
    ``distance_offset_s`` [s]: the distance covered at the initial speed before the ramp bites).
    """

    decel: float  # [m/s^2]
    time_offset: float  # [s]
    distance_offset_s: float  # [s]
    source: str = ""

    def time(self, v: float) -> float:
        """T_s [s] from TCP speed ``v`` [m/s]."""
        return self.time_offset + v / self.decel

    def distance(self, v: float) -> float:
        """S_s [m] from TCP speed ``v`` [m/s]."""
        return self.distance_offset_s * v + v * v / (2.0 * self.decel)


# The simulated arm's controlled stop: the set points ramp to zero at URScript's movej / movel default
# accelerations (1.4 rad/s^2 per joint, 1.2 m/s^2 at the TCP; hit_sim.robot.controller.ramp_rates), a
# program's stop, for reference: the monitor does not use it, and the cell's own ramp allows the joints
# 8 rad/s^2 (constants.CARTESIAN_JOINT_ACCEL), so its slowdowns are quicker. Fitted to measure_stop(STOP_SPEEDS) on the home pose
# (docs/ssm.md table; tests/test_ssm.py re-measures it).
RAMP_STOP = StoppingModel(decel=0.745, time_offset=0.009, distance_offset_s=0.042,
                          source="measure_stop, ramp to zero at URScript accelerations (docs/ssm.md)")
STOP_SPEEDS = (0.075, 0.25, 0.5, 0.75, 1.0)  # [m/s] TCP speeds of the measurement (chosen: from the 30 %
# coexistence speed to the UR5e's 1 m/s)
# The simulated arm's protective stop, the stop the monitor issues when the separation falls below
# S_p: the set points zeroed at once, the servos braking within their torque limits. Fitted to
# stopping_table(kind="step") (docs/ssm.md; tests/test_ssm.py re-measures it): 14 ms / 0.15 mm from
# 0.075 m/s, 46 ms / 12.7 mm from 1 m/s; the fit's distance offset (-4 ms, within the noise) is
# taken as 0, which errs long. S_p rests on this stop.
PROTECTIVE_STOP = StoppingModel(decel=28.0, time_offset=0.0116, distance_offset_s=0.0,
                                source="measure_stop, set points zeroed at once (docs/ssm.md)")


class Keypoints(NamedTuple):
    """Tracked keypoints of the person, world frame (k of them)."""

    positions: np.ndarray  # (k, 3) [m]
    velocities: np.ndarray  # (k, 3) [m/s]
    covariances: np.ndarray  # (k, 3, 3) [m^2]
    valid: np.ndarray  # (k,) bool: the keypoint has been tracked
    std: np.ndarray | None = None  # (k,) [m] keypoint_std, where already computed


def keypoints_from_wrist(position: np.ndarray, velocity: np.ndarray, covariance: np.ndarray,
                         valid: bool) -> Keypoints:
    """The tracked right wrist (the perception's Kalman estimate) as a one-keypoint set."""
    return Keypoints(np.asarray(position, float).reshape(1, 3), np.asarray(velocity, float).reshape(1, 3),
                     np.asarray(covariance, float).reshape(1, 3, 3), np.array([bool(valid)]))


def keypoints_from_estimate(estimate: object) -> Keypoints:
    """The perception's tracked keypoints (:class:`hit_sim.perception.perception.KeypointEstimate`),
    their stds computed once."""
    kp = Keypoints(estimate.positions, estimate.velocities, estimate.position_covs,  # type: ignore[attr-defined]
                   np.asarray(estimate.valid, bool))  # type: ignore[attr-defined]
    return kp._replace(std=keypoint_std(kp))


class TrackedBody:
    """The person as perception knows it: capsules between tracked keypoints (``TRACKED_SEGMENTS``),
    non-colliding geoms on mocap bodies of their own, posed by :meth:`pose` from the tracked keypoints.

    The monitor measures the robot against these, not against the simulated person: the robot
    knows only what its cameras track (the keypoints, with their errors and lags), and the body's
    shape around them (the anthropometric radii, ``scene.TRACKED_SHAPES``). A segment whose
    keypoints are not yet tracked lies out of the cell.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        kp = self._kp = {name: k for k, name in enumerate(C.HUMAN_KEYPOINTS)}
        self.geoms = np.array([model.geom(name).id for name, _, _ in C.TRACKED_SEGMENTS])
        self.mocap = np.array([model.body_mocapid[model.body(name).id] for name, _, _ in C.TRACKED_SEGMENTS])
        self.ends = [(kp[a], kp[b]) for _, a, b in C.TRACKED_SEGMENTS]
        self.kinds = [name.removeprefix("tracked_") for name, _, _ in C.TRACKED_SEGMENTS]
        self.half_length = model.geom_size[self.geoms, 1].copy()
        self.rbound = model.geom_rbound[self.geoms].copy()
        elbow = {"right_hand": kp["right_elbow"], "left_hand": kp["left_elbow"]}
        # Per capsule: its two keypoints (a, b), the keypoint its axis starts from (base: a, or a
        # hand's elbow), whether it hangs straight down (the trunk) or lies between a and b.
        self._a = np.array([e[0] for e in self.ends])
        self._b = np.array([e[1] for e in self.ends])
        self._base = np.array([elbow.get(kind, a) for kind, (a, _) in zip(self.kinds, self.ends, strict=True)])
        self._hangs = np.array([kind == "trunk" for kind in self.kinds])
        self._between = np.array([kind != "trunk" and not kind.endswith("hand") for kind in self.kinds])
        self._down = np.tile([0.0, 0.0, -1.0], (len(self.kinds), 1))
        # A lost keypoint placed from its neighbours (resolve): the neck between the shoulders, then
        # (parent, child, offset [m]) in this order.
        self._neck_rule = (kp["neck"], kp["right_shoulder"], kp["left_shoulder"])
        self._rules = tuple((parent, child, tuple(float(c) for c in offset)) for parent, child, offset in (
            (kp["neck"], kp["nose"], (0.0, -A.SKULL_RADIUS, A.NECK_LENGTH + A.HEAD_LENGTH / 2)),
            (kp["right_shoulder"], kp["left_shoulder"], (A.SHOULDER_WIDTH, 0.0, 0.0)),
            (kp["left_shoulder"], kp["right_shoulder"], (-A.SHOULDER_WIDTH, 0.0, 0.0)),
            (kp["right_shoulder"], kp["right_elbow"], (0.0, 0.0, -A.UPPER_ARM_LENGTH)),
            (kp["left_shoulder"], kp["left_elbow"], (0.0, 0.0, -A.UPPER_ARM_LENGTH)),
            (kp["right_elbow"], kp["right_wrist"], (0.0, 0.0, -A.FOREARM_LENGTH)),
            (kp["left_elbow"], kp["left_wrist"], (0.0, 0.0, -A.FOREARM_LENGTH))))
        self._capsules = list(zip(self._a.tolist(), self._b.tolist(), self._base.tolist(), self._hangs.tolist(),
                                  self._between.tolist(), self.half_length.tolist(), strict=True))

    def resolve(self, keypoints: Keypoints) -> tuple[np.ndarray, np.ndarray]:
        """Positions (k, 3) [m] and a known-mask (k,) of the keypoints the body is built from: the
        ones in view as tracked; a lost one (:func:`seen_keypoints`) placed from its neighbours by
        the person's build (the nose above the neck, a shoulder a shoulder width from the other
        across the person, who faces world -y; an elbow or wrist hanging below its parent joint)."""
        p = np.where(np.isfinite(keypoints.positions), keypoints.positions, 0.0).copy()
        ok = seen_keypoints(keypoints).copy()
        neck, right, left = self._neck_rule
        if not ok[neck] and ok[right] and ok[left]:
            p[neck] = 0.5 * (p[right] + p[left])
            ok[neck] = True
        for parent, child, offset in self._rules:
            if ok[parent] and not ok[child]:
                p[child] = p[parent] + np.array(offset)
                ok[child] = True
        return p, ok

    def _resolve_floats(self, keypoints: Keypoints) -> tuple[list[list[float]], list[bool]]:
        """:meth:`resolve` in Python floats (lists), for :meth:`pose`."""
        p = [[x if math.isfinite(x) else 0.0 for x in row] for row in keypoints.positions.tolist()]
        ok = seen_keypoints(keypoints).tolist()
        neck, right, left = self._neck_rule
        if not ok[neck] and ok[right] and ok[left]:
            p[neck] = [0.5 * (a + b) for a, b in zip(p[right], p[left], strict=True)]
            ok[neck] = True
        for parent, child, (ox, oy, oz) in self._rules:
            if ok[parent] and not ok[child]:
                px, py, pz = p[parent]
                p[child] = [px + ox, py + oy, pz + oz]
                ok[child] = True
        return p, ok

    def pose(self, data: mujoco.MjData, keypoints: Keypoints) -> None:
        """Place every capsule from ``keypoints`` (:meth:`resolve`; its mocap body and, for the
        queries that follow at once, its geom's world pose).

        A capsule between keypoints a and b lies centred between them along b - a; the trunk hangs
        from the neck straight down; a hand continues its forearm's line from the wrist. Written in
        Python floats (every tick of a monitored trial; nine capsules); :meth:`pose_reference` is the
        same in numpy, and a test checks that the two agree to the bit."""
        p, ok = self._resolve_floats(keypoints)
        centres, quats, mats = [], [], []
        for a, b, base, hangs, between, half in self._capsules:
            if ok[a] and ok[b] and ok[base]:
                if hangs:
                    ax, ay, az = 0.0, 0.0, -1.0
                else:
                    (bx, by, bz), (cx, cy, cz) = p[b], p[base]
                    ax, ay, az = bx - cx, by - cy, bz - cz
                n = max(math.sqrt(ax * ax + ay * ay + az * az), 1e-9)
                ax, ay, az = ax / n, ay / n, az / n
                (px, py, pz) = p[a]
                if between:
                    qx, qy, qz = p[b]
                    centres.append((0.5 * (px + qx), 0.5 * (py + qy), 0.5 * (pz + qz)))
                else:
                    centres.append((px + ax * half, py + ay * half, pz + az * half))
            else:  # not tracked yet: out of the cell
                ax, ay, az = 0.0, 0.0, -1.0
                centres.append((0.0, 0.0, -10.0))
            # The rotation taking +z to the axis (about z x axis), as a quaternion and a matrix.
            w, x, y, z = 1.0 + az, -ay, ax, 0.0
            if w < 1e-9:  # the axis straight down: half a turn about x
                w, x, y, z = 0.0, 1.0, 0.0, 0.0
            n = math.sqrt(((w * w + x * x) + y * y) + z * z)
            w, x, y, z = w / n, x / n, y / n, z / n
            quats.append((w, x, y, z))
            mats.append((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                         2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                         2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))
        centre = np.array(centres)
        quat = np.array(quats)
        data.mocap_pos[self.mocap] = centre
        data.mocap_quat[self.mocap] = quat
        data.geom_xpos[self.geoms] = centre
        data.geom_xmat[self.geoms] = np.array(mats)

    def pose_reference(self, data: mujoco.MjData, keypoints: Keypoints) -> None:
        """:meth:`pose` written with numpy arrays (the readable form)."""
        p, ok = self.resolve(keypoints)
        a, b, base = self._a, self._b, self._base
        axis = np.where(self._hangs[:, None], self._down, p[b] - p[base])
        axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-9)
        centre = np.where(self._between[:, None], 0.5 * (p[a] + p[b]), p[a] + axis * self.half_length[:, None])
        known = ok[a] & ok[b] & ok[base]
        centre[~known] = (0.0, 0.0, -10.0)  # not tracked yet: out of the cell
        axis[~known] = self._down[0]
        # The rotation taking +z to the axis (about z x axis), as a quaternion and a matrix.
        quat = np.column_stack([1.0 + axis[:, 2], -axis[:, 1], axis[:, 0], np.zeros(len(axis))])
        flip = quat[:, 0] < 1e-9  # the axis straight down: half a turn about x
        quat[flip] = (0.0, 1.0, 0.0, 0.0)
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        w, x, y, z = quat.T
        mat = np.column_stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                               2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                               2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])
        data.mocap_pos[self.mocap] = centre
        data.mocap_quat[self.mocap] = quat
        data.geom_xpos[self.geoms] = centre
        data.geom_xmat[self.geoms] = mat


class SeparationQuery(NamedTuple):
    """The closest human-robot pair: distance [m] and the two points (3,) [m] (world frame)."""

    distance: float
    human_point: np.ndarray
    robot_point: np.ndarray
    robot_geom: int  # -1 where nothing lay within the horizon


def closest_points(model: mujoco.MjModel, data: mujoco.MjData, human_geoms: np.ndarray, robot_geoms: np.ndarray,
                   human_rbound: np.ndarray, robot_rbound: np.ndarray,
                   horizon: float = SEPARATION_HORIZON) -> SeparationQuery:
    """Smallest distance between geoms ``human_geoms`` (h,) and ``robot_geoms`` (r,) with its points
    (:func:`hit_sim.safety.monitors.closest_pair`); ``horizon`` [m] is returned (points NaN) when no pair
    is closer."""
    best, _, j, fromto = closest_pair(model, data, human_geoms, robot_geoms, human_rbound, robot_rbound, horizon)
    if fromto is None:
        nan = np.full(3, np.nan)
        return SeparationQuery(best, nan, nan.copy(), -1)
    return SeparationQuery(float(best), fromto[:3], fromto[3:], int(robot_geoms[j]))


def intrusion_distance(detection_capability: float) -> float:
    """ISO 13855 C [m] for a detection capability ``d`` [m], 14 mm < d <= 40 mm: 8 (d - 14 mm)."""
    if not 0.014 <= detection_capability <= 0.040:
        raise ConfigError(f"detection_capability must be in [0.014, 0.040] m (ISO 13855 C = 8 (d - 14 mm)), "
                          f"got {detection_capability}")
    return ISO13855_C_SLOPE * (detection_capability - ISO13855_C_D0)


def keypoint_std(keypoints: Keypoints) -> np.ndarray:
    """(k,) [m] each keypoint's largest position std (its covariance's largest eigenvalue's root);
    inf where it is not tracked."""
    if keypoints.std is not None:
        return keypoints.std
    std = np.full(len(keypoints.valid), np.inf)
    ok = keypoints.valid
    if ok.any():
        std[ok] = np.sqrt(np.maximum(np.linalg.eigvalsh(keypoints.covariances[ok])[:, -1], 0.0))
    return std


def seen_keypoints(keypoints: Keypoints) -> np.ndarray:
    """(k,) bool: tracked and not lost (position std at most ``STALE_STD``)."""
    return keypoint_std(keypoints) <= STALE_STD


def position_uncertainty(keypoints: Keypoints, sigma_k: float) -> float:
    """Z_d [m]: ``sigma_k`` times the largest position std over the keypoints in view (tracked, not
    lost: a lost keypoint's filter only extrapolates, and the tracked body places it from its
    neighbours instead, :meth:`TrackedBody.pose`); 0 where none is."""
    std = keypoint_std(keypoints)
    seen = std <= STALE_STD
    return sigma_k * float(np.max(std[seen])) if seen.any() else 0.0


def human_approach_speed(keypoints: Keypoints, robot_point: np.ndarray, mode: str) -> float:
    """v_h [m/s]: 1.6 m/s (``iso13855``), or the largest tracked keypoint speed toward ``robot_point``
    (3,) [m] (``tracked``; 1.6 m/s while no keypoint is tracked or the point is unknown)."""
    if mode == "iso13855":
        return ISO_HUMAN_SPEED
    if mode != "tracked":
        raise ConfigError(f"human_speed must be iso13855 or tracked, got {mode!r}")
    ok = seen_keypoints(keypoints)
    if not ok.any() or not np.all(np.isfinite(robot_point)):
        return ISO_HUMAN_SPEED
    d = robot_point - keypoints.positions[ok]
    u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    return max(0.0, float(np.max(np.sum(keypoints.velocities[ok] * u, axis=1))))


def human_terms(keypoints: Keypoints, robot_point: np.ndarray, mode: str, sigma_k: float) -> tuple[float, float]:
    """(v_h [m/s], Z_d [m]): :func:`human_approach_speed` and :func:`position_uncertainty` in one
    compiled pass over the keypoints (every tick of every trial; the two functions are the
    readable form, and ``tests/test_ssm.py`` holds this equal to them to the bit)."""
    if mode not in ("iso13855", "tracked"):
        raise ConfigError(f"human_speed must be iso13855 or tracked, got {mode!r}")
    px, py, pz = robot_point.tolist()
    known = math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)
    speed, largest = seen_approach(keypoints.positions, keypoints.velocities, keypoint_std(keypoints),
                                   robot_point if known else _ORIGIN, STALE_STD)
    seen = largest > -math.inf
    z_d = sigma_k * largest if seen else 0.0
    if mode == "iso13855" or not seen or not known:
        return ISO_HUMAN_SPEED, z_d
    return max(0.0, speed), z_d


class SeparationBudget(NamedTuple):
    """The terms of S_p [m] (ISO/TS 15066 §5.5.4.2.3) and their sum."""

    s_h: float
    s_r: float
    s_s: float
    c: float
    z_d: float
    z_r: float

    @property
    def total(self) -> float:
        return self.s_h + self.s_r + self.s_s + self.c + self.z_d + self.z_r


def protective_separation(v_h: float, v_r: float, robot_speed: float, reaction_time: float,
                          stopping: StoppingModel, c: float, z_d: float, z_r: float) -> SeparationBudget:
    """S_p's terms for human speed ``v_h`` and robot speed ``v_r`` toward each other [m/s], the robot's
    TCP speed ``robot_speed`` [m/s] (its stop), reaction time ``reaction_time`` [s]."""
    t_s = stopping.time(robot_speed)
    return SeparationBudget(v_h * (reaction_time + t_s), v_r * reaction_time, stopping.distance(robot_speed),
                            c, z_d, z_r)


def allowed_speed(separation: float, v_h: float, reaction_time: float, stopping: StoppingModel, c: float,
                  z_d: float, z_r: float, v_max: float) -> float:
    """The largest TCP speed v [m/s] in [0, ``v_max``] with S_p(v) <= ``separation`` [m], where the robot
    moves at v toward the person (the worst direction): S_p(v) = a + b v + q v^2 with
    a = v_h (T_r + t0) + C + Z_d + Z_r, b = v_h / decel + T_r + d0, q = 1 / (2 decel); -1 when even
    v = 0 violates S_p (the protective stop's case)."""
    a = v_h * (reaction_time + stopping.time_offset) + c + z_d + z_r
    b = v_h / stopping.decel + reaction_time + stopping.distance_offset_s
    q = 1.0 / (2.0 * stopping.decel)
    room = separation - a
    if room < 0.0:
        return -1.0
    v = 2.0 * room / (b + math.sqrt(b * b + 4.0 * q * room))  # the positive root, cancellation-free
    return min(v, v_max)


class MonitorState(NamedTuple):
    """One tick of the monitor."""

    separation: float  # [m]
    sp: float  # [m] S_p at the robot's present speed and approach
    allowed: float  # [m/s] the speed law's TCP limit (0 while stopped)
    stopped: bool  # the protective stop holds
    violation: bool  # separation < S_p while the robot moved toward the person
    tcp_speed: float  # [m/s]


class SpeedSeparationMonitor:
    """S_p each tick, the speed law and the protective stop with hysteresis.

    The stop begins when the separation is below S_p at the robot's present speed and approach,
    or when even ``cfg.crawl_speed`` would violate S_p: tested at each tick (:meth:`update`, with
    the person's new tracks) and between ticks at the robot controller's 500 Hz (:meth:`check`,
    the robot as it moves against the person as last tracked). It ends at a tick at which the
    speed law allows ``cfg.resume_speed`` [m/s] again. S_p's stopping time and distance are those of the
    stop the monitor issues (``PROTECTIVE_STOP``, measured on the simulated arm).

    Args:
        cfg: the scenario's ``ssm`` section.
        stopping: the arm's measured stop (T_s, S_s).
    """

    def __init__(self, cfg: SSMConfig, stopping: StoppingModel = PROTECTIVE_STOP) -> None:
        self.cfg = cfg
        self.stopping = stopping
        self.c = intrusion_distance(cfg.detection_capability)
        self.stopped = False
        self.stops = 0
        self._separation = math.inf  # [m] the last update's tracked separation ...
        self._terms = (ISO_HUMAN_SPEED, 0.0)  # ... and its person's (v_h [m/s], Z_d [m])

    def sp_at(self, v: float, v_h: float, z_d: float) -> float:
        """S_p [m] with the robot at TCP speed ``v`` [m/s] toward the person."""
        cfg = self.cfg
        return protective_separation(v_h, v, v, cfg.reaction_time, self.stopping, self.c, z_d,
                                     cfg.robot_uncertainty).total

    def budget(self, query: SeparationQuery, keypoints: Keypoints, robot_point_velocity: np.ndarray,
               tcp_speed: float) -> tuple[float, float, float, float]:
        """(S_p [m], v_r [m/s], v_h [m/s], Z_d [m]) for the closest pair ``query``, the robot's closest
        point moving at ``robot_point_velocity`` (3,) [m/s] and its TCP at ``tcp_speed`` [m/s]."""
        cfg = self.cfg
        v_h, z_d = human_terms(keypoints, query.robot_point, cfg.human_speed, cfg.sigma_k)
        toward = query.human_point - query.robot_point
        dist = float(np.linalg.norm(toward))
        v_r = max(0.0, float(robot_point_velocity @ toward) / dist) if dist > 1e-9 and np.isfinite(dist) else 0.0
        sp = protective_separation(v_h, v_r, tcp_speed, cfg.reaction_time, self.stopping, self.c, z_d,
                                   cfg.robot_uncertainty).total
        return sp, v_r, v_h, z_d

    def violated(self, query: SeparationQuery, keypoints: Keypoints, robot_point_velocity: np.ndarray,
                 tcp_speed: float) -> tuple[bool, float]:
        """Whether the separation of ``query`` is below S_p while the robot moves toward the person,
        and that S_p [m] (for the simulated person's true separation: the metrics' ground truth)."""
        sp, v_r, _, _ = self.budget(query, keypoints, robot_point_velocity, tcp_speed)
        return bool(query.distance < sp and v_r > TOWARD_SPEED), sp

    def _assess(self, query: SeparationQuery, keypoints: Keypoints, robot_point_velocity: np.ndarray,
                tcp_speed: float) -> tuple[float, bool, float]:
        """(S_p [m], the violation, the speed law's limit [m/s]) of the closest pair ``query``; the
        person's terms (v_h, Z_d) are kept for :meth:`may_stop_within`."""
        cfg = self.cfg
        sp, v_r, v_h, z_d = self.budget(query, keypoints, robot_point_velocity, tcp_speed)
        sep = query.distance
        self._terms = (v_h, z_d)
        v = allowed_speed(sep, v_h, cfg.reaction_time, self.stopping, self.c, z_d, cfg.robot_uncertainty,
                          cfg.max_tcp_speed)
        return sp, bool(sep < sp and v_r > TOWARD_SPEED), v

    def _begins(self, violation: bool, v: float) -> bool:
        """Whether a stop begins (and count it): S_p violated, or even the crawl speed would be."""
        if violation or v < self.cfg.crawl_speed:
            self.stopped = True
            self.stops += 1
            return True
        return False

    def update(self, query: SeparationQuery, keypoints: Keypoints, robot_point_velocity: np.ndarray,
               tcp_speed: float, *, in_charge: bool = True) -> MonitorState:
        """One tick: ``query`` the separation (from the tracked body), ``keypoints`` the person's
        tracks, ``robot_point_velocity`` (3,) [m/s] of the robot's closest point, ``tcp_speed`` [m/s].

        ``in_charge``: the speed law limits the robot this tick (the automated motion of a monitored
        system); otherwise S_p and the violation are evaluated and any stop is released uncounted.
        """
        cfg = self.cfg
        sp, violation, v = self._assess(query, keypoints, robot_point_velocity, tcp_speed)
        self._separation = query.distance
        if not in_charge:
            self.stopped = False
        elif self.stopped:
            if v >= max(cfg.resume_speed, cfg.crawl_speed):
                self.stopped = False
        else:
            self._begins(violation, v)
        allowed = 0.0 if self.stopped else max(v, cfg.crawl_speed)
        return MonitorState(query.distance, sp, allowed, self.stopped, violation, tcp_speed)

    def may_stop_within(self, closing: float) -> bool:
        """Whether the robot, closing at most ``closing`` [m] on the person as tracked at the last
        :meth:`update`, could come below S_p (or the crawl speed's S_p): S_p at the law's ceiling
        (the UR5e's 1 m/s) exceeds the separation less ``closing``. Otherwise no speed the arm can
        reach violates S_p before the next update, and :meth:`check` need not run."""
        cfg = self.cfg
        v_h, z_d = self._terms
        return allowed_speed(self._separation - closing, v_h, cfg.reaction_time, self.stopping, self.c, z_d,
                             cfg.robot_uncertainty, cfg.max_tcp_speed) < cfg.max_tcp_speed

    def check(self, query: SeparationQuery, keypoints: Keypoints, robot_point_velocity: np.ndarray,
              tcp_speed: float) -> bool:
        """Between two updates, at the robot controller's rate: whether a protective stop begins now
        (counted), for the robot as it is now against the person as last tracked (``update``'s
        arguments). A stop that holds is left to the next update to release."""
        if self.stopped:
            return False
        _, violation, v = self._assess(query, keypoints, robot_point_velocity, tcp_speed)
        return self._begins(violation, v)


def speed_share(allowed_mps: float) -> float:
    """The controller's speed scale (share of the UR5e's 1 m/s) for a TCP limit [m/s], rounded down to
    ``SPEED_STEP`` (at least one step)."""
    steps = max(1, math.floor(allowed_mps / SPEED_STEP + 1e-9))
    return min(1.0, steps * SPEED_STEP / C.UR5E_MAX_TCP_SPEED)


# --------------------------------------------------------------------------------------------
# The stopping measurement
# --------------------------------------------------------------------------------------------
class StopMeasurement(NamedTuple):
    """One stop from a steady speed: how long and how far."""

    speed: float  # initial speed: TCP [m/s] or joint [rad/s]
    time: float  # [s] until the speed fell below the rest threshold
    tcp_distance: float  # [m] TCP path during the stop
    joint_distance: np.ndarray  # (6,) [rad] per joint


# The arm counts as stopped below these (chosen: a tenth of a percent of the maxima).
REST_TCP_SPEED = 1e-3  # [m/s]
REST_JOINT_SPEED = 3e-3  # [rad/s]
# UR's published stop data (UR5 CB3 user manual, Appendix A, stop category 0, full extension,
# full speed and payload): joint -> (angle [rad], time [s]).
UR5_CB3_CAT0 = {"base": (0.31, 0.244), "shoulder": (0.70, 0.530), "elbow": (0.22, 0.164)}
# Full extension, as UR's measurement: the arm straight out horizontally (chosen pose).
FULL_EXTENSION_Q = np.array([0.0, 0.0, 0.0, -math.pi / 2, 0.0, 0.0])


def _robot() -> tuple[mujoco.MjModel, mujoco.MjData, ArmIndices]:
    """The UR5e + Hand-E alone (gravity on, compensated by the actuators), at the trial's 2 ms step."""
    model = mujoco.MjModel.from_xml_path(str(C.ROBOT_XML))
    model.opt.timestep = C.PHYSICS_DT
    return model, mujoco.MjData(model), ArmIndices.from_model(model)


def measure_stop(q0: np.ndarray, qdot0: np.ndarray, *, kind: str = "ramp", max_time: float = 5.0) -> StopMeasurement:
    """Run the simulated arm (``ur5e_handE.xml``) from joints ``q0`` (6,) [rad] moving steadily at
    ``qdot0`` (6,) [rad/s] into a stop, and measure it.

    ``kind`` ``ramp``: the set points ramp to zero at URScript's movej / movel default accelerations,
    1.4 rad/s^2 and 1.2 m/s^2 (:func:`hit_sim.robot.controller.ramp_rates`' defaults; the cell's own
    ticks allow the joints 8 rad/s^2);
    ``step``: the set points zeroed at once (the protective stop), the servos brake within their
    torque limits.
    """
    if kind not in ("ramp", "step"):
        raise ConfigError(f"kind must be ramp or step, got {kind!r}")
    model, data, arm = _robot()
    data.qpos[arm.qpos] = q0
    data.qvel[arm.qvel] = qdot0
    data.act[arm.act] = qdot0
    mujoco.mj_forward(model, data)
    tcp_site = model.site(C.TCP_SITE).id
    jac = np.zeros((3, model.nv))
    tick_steps = round(1.0 / (C.TRACKING_HZ * C.PHYSICS_DT))
    tcp_prev = data.site_xpos[tcp_site].copy()
    q_start = data.qpos[arm.qpos].copy()
    path = 0.0
    speed0 = float(np.linalg.norm(qdot0))
    n = int(max_time / C.PHYSICS_DT)
    if kind == "step":
        apply_joint_velocities(data, arm, np.zeros(6))
    for k in range(n):
        if kind == "ramp" and k % tick_steps == 0:
            mujoco.mj_jacSite(model, data, jac, None, tcp_site)
            data.ctrl[arm.actuators] = ramp_rates(np.zeros(6), data.act[arm.act], jac[:, arm.qvel],
                                                  tick_steps * C.PHYSICS_DT)
        mujoco.mj_step(model, data)
        tcp = data.site_xpos[tcp_site].copy()
        path += float(np.linalg.norm(tcp - tcp_prev))
        tcp_prev = tcp
        mujoco.mj_jacSite(model, data, jac, None, tcp_site)
        v_tcp = float(np.linalg.norm(jac @ data.qvel))
        if v_tcp < REST_TCP_SPEED and np.max(np.abs(data.qvel[arm.qvel])) < REST_JOINT_SPEED:
            break
    return StopMeasurement(speed0, float(data.time), path, np.abs(data.qpos[arm.qpos] - q_start))


def tcp_stop(speed: float, *, kind: str = "ramp", direction: np.ndarray | None = None) -> StopMeasurement:
    """A stop from TCP ``speed`` [m/s] at the home pose, moving along ``direction`` (3,) (default +y,
    toward the person's side of the table); ``speed`` in the result is the TCP speed."""
    model, data, arm = _robot()
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac, None, model.site(C.TCP_SITE).id)
    u = np.array([0.0, 1.0, 0.0]) if direction is None else np.asarray(direction, float)
    u = u / np.linalg.norm(u)
    qdot = np.linalg.pinv(jac[:, arm.qvel]) @ (u * speed)  # the least-norm joint rates for it
    m = measure_stop(data.qpos[arm.qpos].copy(), qdot, kind=kind)
    return m._replace(speed=float(speed))


def joint_stop(joint: int, speed: float = C.UR5E_MAX_JOINT_SPEED, *, kind: str = "ramp") -> StopMeasurement:
    """A stop of joint ``joint`` (0 base, 1 shoulder, 2 elbow ...) alone from ``speed`` [rad/s], the arm at
    full extension (UR's stopping-data pose)."""
    qdot = np.zeros(6)
    qdot[joint] = speed
    m = measure_stop(FULL_EXTENSION_Q, qdot, kind=kind)
    return m._replace(speed=float(speed))


# Directions of the TCP stops: the six axes (the worst of them per speed enters the fit).
STOP_DIRECTIONS = ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0),
                   (0.0, 0.0, -1.0))


def stopping_table(speeds: tuple[float, ...] = STOP_SPEEDS, *, kind: str = "ramp",
                   directions: tuple[tuple[float, float, float], ...] = STOP_DIRECTIONS) -> list[StopMeasurement]:
    """Per TCP speed [m/s], the worst stop over ``directions`` from the home pose: the longest time and
    the longest TCP path (possibly of two directions), the joints' largest travel."""
    rows = []
    for v in speeds:
        ms = [tcp_stop(v, kind=kind, direction=np.array(d)) for d in directions]
        rows.append(StopMeasurement(float(v), max(m.time for m in ms), max(m.tcp_distance for m in ms),
                                    np.max([m.joint_distance for m in ms], axis=0)))
    return rows


def fit_stopping(measurements: list[StopMeasurement], source: str = "") -> StoppingModel:
    """Least-squares fit of :class:`StoppingModel` to TCP stops: T_s linear in v (its slope 1 / decel),
    then S_s - v^2 / (2 decel) proportional to v."""
    v = np.array([m.speed for m in measurements])
    t = np.array([m.time for m in measurements])
    s = np.array([m.tcp_distance for m in measurements])
    slope, t0 = np.polyfit(v, t, 1)
    decel = 1.0 / slope
    d0 = float(np.linalg.lstsq(v[:, None], s - v * v / (2 * decel), rcond=None)[0][0])
    return StoppingModel(float(decel), float(t0), d0, source)


__all__ = ["ISO_HUMAN_SPEED", "PROTECTIVE_STOP", "RAMP_STOP", "TrackedBody", "keypoints_from_estimate", "STOP_SPEEDS", "UR5_CB3_CAT0", "Keypoints", "MonitorState",
           "SeparationBudget", "SeparationQuery", "SpeedSeparationMonitor", "StopMeasurement", "StoppingModel",
           "allowed_speed", "closest_points", "fit_stopping", "human_approach_speed", "intrusion_distance",
           "human_terms", "joint_stop", "keypoints_from_wrist", "measure_stop", "position_uncertainty", "protective_separation",
           "speed_share", "tcp_stop"]
