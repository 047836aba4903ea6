"""The work cell of one trial, built once from a scenario: model, data, human, perception, trackers.

:func:`build_world` composes everything a trial needs before its first tick and
nothing that acts: the robot's policy (a built-in system or a user's) is built
separately from :meth:`World.system_context`.

The random streams follow the study protocol (README.md, "What a trial is"): a
trial's streams derive from (seed, subject), :func:`trial_seed_sequence`. The system is not part of it,
so at a given (seed, subject) the three systems meet the same person (the same
per-trial variant of the profile), the same task order and the same first draws
of every stream, and the study compares them pair by pair; two subjects at one
seed, or one subject at two seeds, are independent draws. The sequence is
spawned into four streams, the human, perception, trackers and control, so e.g.
an extra F/T read never shifts the human's draws.

:class:`CellIndex` holds the model's ids by role (robot links, human geoms,
sites, actuators), every name taken from :mod:`hit_sim.constants`.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.cell.insertion import InsertionModel
from hit_sim.cell.scene import Layout, build_model
from hit_sim.config import Scenario
from hit_sim.human.agent import HumanAgent
from hit_sim.human.body import HumanBody
from hit_sim.human.subjects import (
    SubjectProfile,
    draw_task_sequence,
    get_subject,
    sample_trial_subject,
)
from hit_sim.intention.two_level import TwoLevelTracker
from hit_sim.perception import Perception
from hit_sim.registry import LOW_TRACKERS, SUBJECTS, SYSTEMS
from hit_sim.robot.controller import ArmController, ArmIndices
from hit_sim.systems import System, SystemContext

# Height of the tracker's goals above the table: the hand works a few cm above it (chosen).
GOAL_HEIGHT = 0.05  # [m]
GOAL_HALF_HEIGHT = 0.05  # [m] vertical half size of every goal box (chosen)


@dataclass(frozen=True)
class CellIndex:
    """Model ids by role. Robot geoms are the colliding geoms of the arm's links and the gripper; human
    geoms are every geom of the person (``hit_sim.constants.HUMAN_GEOMS``, its order)."""

    tcp_site: int
    grasp_site: int
    flange_site: int
    gripper_body: int
    gripper_mass: float  # [kg] the Hand-E subtree, as the payload model knows it
    human_geoms: np.ndarray  # (h,) int
    robot_geoms: np.ndarray  # (r,) int
    human_rbound: np.ndarray  # (h,) bounding-sphere radii [m]
    robot_rbound: np.ndarray  # (r,)
    is_human: np.ndarray  # (ngeom,) bool
    is_robot: np.ndarray  # (ngeom,) bool
    part_geoms: np.ndarray  # (p,) the male parts' colliding geoms
    part_rbound: np.ndarray  # (p,)
    part_force_adr: np.ndarray  # (4, 3) sensordata addresses of the robot-part contact sensors
    human_force_adr: np.ndarray  # (h, 3) ... of the robot-person contact sensors, HUMAN_GEOMS order
    human_force_limits: np.ndarray  # (h,) [N] each region's ISO/TS 15066 quasi-static limit

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> CellIndex:
        human = np.array([model.geom(g).id for g in C.HUMAN_GEOMS])
        robot_bodies = {model.body(b).id for b in C.ROBOT_COLLISION_BODIES}
        robot = np.array([g for g in range(model.ngeom)
                          if model.geom_bodyid[g] in robot_bodies and model.geom_contype[g]])
        is_human = np.zeros(model.ngeom, bool)
        is_human[human] = True
        is_robot = np.zeros(model.ngeom, bool)
        is_robot[robot] = True
        gripper = model.body(C.GRIPPER_BODY).id
        male_bodies = {model.body(b).id for b in C.MALE_BODIES}
        parts = np.array([g for g in range(model.ngeom)
                          if model.geom_bodyid[g] in male_bodies and model.geom_contype[g]])

        def adr(names: tuple[str, ...]) -> np.ndarray:
            return np.array([model.sensor_adr[model.sensor(n).id] + np.arange(3) for n in names])

        return cls(
            tcp_site=model.site(C.TCP_SITE).id, grasp_site=model.site(C.GRASP_SITE).id,
            flange_site=model.site(C.FLANGE_SITE).id, gripper_body=gripper,
            gripper_mass=float(model.body_subtreemass[gripper]),
            human_geoms=human, robot_geoms=robot,
            human_rbound=model.geom_rbound[human], robot_rbound=model.geom_rbound[robot],
            is_human=is_human, is_robot=is_robot, part_geoms=parts, part_rbound=model.geom_rbound[parts],
            part_force_adr=adr(C.PART_CONTACT_SENSORS), human_force_adr=adr(C.HUMAN_CONTACT_SENSORS),
            human_force_limits=np.asarray(C.HUMAN_CONTACT_LIMITS, float),
        )


def resolve_system(name: str) -> type[System]:
    """The system class a scenario names (registered name or ``module:Class``)."""
    return SYSTEMS.get(name)


def _resolve_subject(name: str):  # noqa: ANN202 - SubjectProfile or a user's object
    return SUBJECTS.get(name) if ":" in name else get_subject(name)


@dataclass
class World:
    """Everything one trial runs on (see :func:`build_world`). Attributes are shared, not copied."""

    scenario: Scenario
    model: mujoco.MjModel
    data: mujoco.MjData
    index: CellIndex
    layout: Layout
    insertion: InsertionModel
    subject: object  # SubjectProfile, varied for this trial
    task_sequence: tuple[int, ...]
    system_cls: type[System]
    arm: ArmIndices
    controller: ArmController
    coexistence_share: float  # the coexistence speed as a share of the UR5e's 1 m/s
    part_tops: np.ndarray  # (4, 3) TCP positions with the fingertips on an aligned part's top [m]
    seated_tops_z: np.ndarray  # (4,) TCP heights with the fingertips on a seated part's top [m]
    home_tcp: np.ndarray  # (3,) the TCP at the home keyframe [m]
    human: HumanAgent
    perception: Perception
    tracker: TwoLevelTracker
    control_seed: np.random.SeedSequence

    def system_context(self) -> SystemContext:
        """What a system is built from; its generator is the trial's control stream (fresh each call)."""
        return SystemContext(self.scenario.control, self.part_tops, self.seated_tops_z, self.home_tcp,
                             np.random.default_rng(self.control_seed))

    def make_system(self) -> System:
        """The scenario's system, built on this world."""
        return self.system_cls(self.system_context())


def tracker_goals(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """The low-level goals (regions 1-4, preparation area): centres (5, 3) and half sizes (5, 3) [m]."""
    goals = np.vstack([layout.region_centers, layout.prep_center])
    goals[:, 2] += GOAL_HEIGHT
    halfs = np.array([[layout.region_half_size] * 2 + [GOAL_HALF_HEIGHT]] * C.NUM_PARTS
                     + [[*layout.prep_half_size, GOAL_HALF_HEIGHT]])
    return goals, halfs


def subject_key(subject: str) -> int:
    """A stable 64-bit integer for a subject's name: the first 8 bytes of its SHA-256, little-endian.

    The same in every process, on every machine and under every Python version (Python's own
    ``hash()`` of a string is salted per process, so it cannot seed a reproducible trial).
    """
    return int.from_bytes(hashlib.sha256(subject.encode("utf-8")).digest()[:8], "little")


def trial_seed_sequence(seed: int, subject: str) -> np.random.SeedSequence:
    """The root of a trial's random streams: entropy (seed, :func:`subject_key` of the subject name).

    ``subject`` is the scenario's ``human.subject`` as written (``s3``, or a user's
    ``module:Class``). The system does not enter, so the systems of a study are paired.
    """
    return np.random.SeedSequence([int(seed), subject_key(subject)])


def scale_alignment_error(subject: SubjectProfile, scale: float) -> SubjectProfile:
    """``subject`` with its alignment error (``align_error_std``) times ``scale``, clipped to its range.

    The sensitivity study's knob on the people (``human.align_error_scale``): the paper does not
    say how precisely its subjects placed the parts, and that error sets, with the push-goal
    noise, how often a push misses the part's seat.
    """
    meta = next(f.metadata for f in dataclasses.fields(subject) if f.name == "align_error_std")
    value = float(np.clip(subject.align_error_std * scale, meta["lo"], meta["hi"]))
    return dataclasses.replace(subject, align_error_std=value)


def build_world(scenario: Scenario) -> World:
    """Compose the work cell of ``scenario`` at its home keyframe, its human at rest."""
    ss = trial_seed_sequence(scenario.seed, scenario.human.subject)
    human_ss, perc_ss, track_ss, ctrl_ss = ss.spawn(4)
    human_rng = np.random.default_rng(human_ss)
    model = build_model(scenario.scene)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    layout = Layout.from_config(scenario.scene)
    insertion = InsertionModel(model, scenario.insertion)
    subject = sample_trial_subject(_resolve_subject(scenario.human.subject), scenario.human.variation, human_rng)
    if scenario.human.align_error_scale != 1.0:
        subject = scale_alignment_error(subject, scenario.human.align_error_scale)
    seq = scenario.human.task_sequence
    task_sequence = tuple(seq) if seq is not None else draw_task_sequence(human_rng, subject,
                                                                                 scenario.human.order_model)
    system_cls = resolve_system(scenario.system)
    # TCP heights when the fingertips rest on a part's top (aligned / seated).
    part_tops = np.array([insertion.aligned_pose(data, i) + [0, 0, insertion.geometry.male_height]
                          for i in range(C.NUM_PARTS)])
    part_tops[:, 2] += C.TCP_TO_FINGERTIP
    seated_z = np.array([insertion.seated_top_z(data, i) for i in range(C.NUM_PARTS)]) + C.TCP_TO_FINGERTIP
    arm = ArmIndices.from_model(model)
    # Coexistence speed (paper §IV-B, "30 %"): the teach pendant's speed slider scales the
    # program's speeds; the program's tool speed is URScript's movel default, 0.25 m/s, so the
    # arm moves at most 0.075 m/s, a share of the UR5e's 1 m/s that the controller takes.
    ctl = scenario.control
    share = ctl.speed_scale * ctl.nominal_tcp_speed / C.UR5E_MAX_TCP_SPEED
    controller = ArmController(layout.base_pos, speed_scale=share)
    home_tcp = data.site(C.TCP_SITE).xpos.copy()
    hc = scenario.human
    guidance = hc.guidance if hc.guidance is not None else system_cls.guidance
    # The person starts at rest where the keyframe puts the wrist, every body of it at its target.
    start = data.mocap_pos[model.body(C.HUMAN_WRIST_BODY).mocapid[0]].copy()
    human = HumanAgent(model, insertion, subject, task_sequence, human_rng, start=start, guidance=guidance,
                       react_to_robot=hc.react_to_robot,
                       max_adjustments=hc.max_adjustments if guidance == "none" else hc.max_guided_adjustments,
                       shoulder=scenario.scene.human_shoulder,
                       device=(scenario.control.admittance_mass, scenario.control.admittance_damping,
                               scenario.control.admittance_deadband))
    body = HumanBody(model, scenario.scene.human_shoulder)  # the initial condition, not the agent's doing
    body.set_wrist(data, start)
    body.place_arm(data)
    perception = Perception(model, scenario.perception, np.random.default_rng(perc_ss))
    goals, halfs = tracker_goals(layout)
    if scenario.tracking.low.goal_half_size is not None:  # one box size for every intention's goal samples
        halfs = np.full_like(halfs, scenario.tracking.low.goal_half_size)
    low_cls = LOW_TRACKERS.get(scenario.tracking.low.kind)
    tracker = TwoLevelTracker.from_config(scenario.tracking.low, scenario.tracking.high, goals, halfs,
                                          np.random.default_rng(track_ss), low_cls=low_cls)
    return World(scenario=scenario, model=model, data=data, index=CellIndex.from_model(model), layout=layout,
                 insertion=insertion, subject=subject, task_sequence=task_sequence, system_cls=system_cls,
                 arm=arm, controller=controller, coexistence_share=share, part_tops=part_tops,
                 seated_tops_z=seated_z, home_tcp=home_tcp, human=human, perception=perception,
                 tracker=tracker, control_seed=ctrl_ss)


__all__ = ["CellIndex", "World", "build_world", "resolve_system", "scale_alignment_error", "subject_key",
           "tracker_goals", "trial_seed_sequence"]
