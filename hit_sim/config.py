"""Typed scenario configuration.

Each section is a frozen dataclass next to the defaults it configures. Field
metadata carries the allowed range (``lo``/``hi``, inclusive) or the allowed
``choices`` and a one-line ``doc``; the YAML loader (``hit_sim.scenario``)
validates against it, so a mistyped key or an out-of-range value is an error
rather than a silent default. Numbers marked "chosen" are ours: the paper does
not give them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


def _f(default: Any, doc: str, lo: float | None = None, hi: float | None = None,
       choices: tuple[Any, ...] | None = None) -> Any:
    meta: dict[str, Any] = {"doc": doc}
    if lo is not None:
        meta["lo"] = lo
    if hi is not None:
        meta["hi"] = hi
    if choices is not None:
        meta["choices"] = choices
    if isinstance(default, (list, dict)):
        raise TypeError("use tuples for sequence defaults")
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class SceneConfig:
    """Work-cell layout, world frame [m]; floor at z = 0, robot base at the origin of the table edge."""

    table_height: float = _f(0.75, "table top height [m] (chosen)", 0.3, 1.2)
    # Four task regions in a row between robot and human (chosen: reachable by both).
    region_centers: tuple[tuple[float, float], ...] = _f(
        ((-0.24, 0.45), (-0.08, 0.45), (0.08, 0.45), (0.24, 0.45)),
        "xy centres of regions 1..4 on the table [m]",
    )
    region_half_size: float = _f(0.05, "half side of each square task region [m] (chosen: a 10 cm square per pair)", 0.02, 0.15)
    prep_center: tuple[float, float] = _f((0.0, 0.72), "xy centre of the preparation area [m] (chosen: between the regions and the person)")
    prep_half_size: tuple[float, float] = _f((0.16, 0.05), "half sizes of the preparation area [m] (chosen: room for the four male parts)", 0.01, 0.3)
    human_shoulder: tuple[float, float, float] = _f(
        (0.0, 1.0, 1.30), "the human's right shoulder, world frame [m] (chosen)"
    )
    wrist_stiffness: float = _f(0.0, "the arm's elasticity lumped at the tool: a spring [N/m] in each direction "
                                     "between the flange and the Hand-E (three slide joints); 0: rigid "
                                     "(docs/models.md, \"Series compliance\")", 0.0, 1e7)
    wrist_damping: float = _f(600.0, "the damping [N s/m] of that spring (rarely matters: read only where wrist_stiffness > 0)",
                                  0.0, 1e5)


@dataclass(frozen=True)
class HumanConfig:
    """The simulated human: a named subject profile plus per-trial variation."""

    subject: str = _f("s1", "subject profile name (s1..s5) or import path module:Class")
    task_sequence: tuple[int, ...] | None = _f(
        None, "order of parts 1..4; null draws one from the trial seed and subject, by order_model"
    )
    order_model: str = _f("uniform", "how a trial's order is drawn where task_sequence is null: uniform (every order "
                                     "alike; the Table I study's, as the paper hid the order from the robot) or habit "
                                     "(the subject's Plackett-Luce task-order habit, docs/models.md)",
                          choices=("uniform", "habit"))
    variation: float = _f(0.1, "relative per-trial spread of the subject's parameters (chosen)", 0.0, 0.5)
    align_error_scale: float = _f(1.0, "multiplies the subject's alignment error (align_error_std), clipped to its "
                                       "range: the paper gives no placement error of its people (1.0 = the profiles)",
                                  0.0, 10.0)
    guidance: str | None = _f(None, "how the person uses the robot: none (re-aligns a failed part and waits for "
                                    "the robot), recovery (guides the robot to a failed part), always (guides it to "
                                    "every part and presses it home through it); null: the system's (coexistence "
                                    "none, hit recovery, cooperation always; the _ssm variants as their base)", choices=("none", "recovery", "always"))
    react_to_robot: bool = _f(True, "slow down / wait when the robot is in the way")
    max_adjustments: int = _f(2, "re-alignments of one part before the human gives up on it, guidance none "
                                 "(chosen: with the push failure rate this gives the paper's 4.6 adjustments per "
                                 "trial)", 0, 100)
    max_guided_adjustments: int = _f(4, "the same where the human guides the robot to the part itself (guidance "
                                        "recovery or always): it keeps at it longer (chosen)", 0, 100)


@dataclass(frozen=True)
class PerceptionConfig:
    """Skeleton detection from the two cameras, fused and Kalman-filtered (paper §IV-B)."""

    rate_hz: float = _f(30.0, "skeleton tracking rate [Hz] (paper §IV-B): a camera frame on the 30 Hz ticks nearest "
                              "each 1/rate, the last estimate held between; at most the loop's 30 Hz", 1.0, 30.0)
    noise_top: float = _f(0.012, "std of the top view's wrist detection error [m] (chosen)", 0.0, 0.2)
    noise_side: float = _f(0.015, "std of the side view's wrist detection error [m] (chosen)", 0.0, 0.2)
    dropout_top: float = _f(0.03, "probability that the top view misses a frame (chosen)", 0.0, 1.0)
    dropout_side: float = _f(0.05, "probability that the side view misses a frame (chosen)", 0.0, 1.0)
    occlusion: bool = _f(True, "drop a view whose line of sight to the wrist is blocked (rarely matters: with "
                               "the default layout the robot seldom stands between a camera and the wrist)")
    kf_accel_std: float = _f(3.0, "Kalman filter white-acceleration std [m/s^2] (chosen)", 0.01, 100.0)
    ft_noise: bool = _f(True, "add the F/T sensor's noise (UR5e datasheet precision)")


@dataclass(frozen=True)
class LowTrackerConfig:
    """Low-level tracker: Mutable Intention Filter with the ILM (paper §IV-C).

    Calibrated defaults (``MutableIntentionFilter`` itself keeps the authors' p = 0.01,
    T_f = 20, tau = 10): the simulated reaches last 0.5-1 s, so the authors' 20-sample
    window at 30 Hz covers a whole reach and the filter only turned once the hand had
    arrived. A 10-sample window, sharper weights and more mutation follow a new reach
    within about 0.3 s; with them the frame-wise accuracy is about 0.88 / 0.95 (README, Table I).
    """

    kind: str = _f("mif", "registered tracker name or import path module:Class")
    mutation_prob: float = _f(0.03, "MIF mutation probability p per update (alpha = 1 - p); authors' 0.01, calibrated", 0.0, 1.0)
    particles_per_intention: int = _f(25, "particles per intention (authors: 10-100; 25 tracks as well as 60 here)", 1, 10000)
    window: int = _f(10, "observation window T_f [samples]; authors' 20 spans a whole reach here, calibrated", 2, 1000)
    update_every: int = _f(2, "update every this many samples (chosen)", 1, 100)
    tau: float = _f(60.0, "weight temperature tau [1/m]; authors' about 10, calibrated", 0.0, 1e4)
    goal_half_size: float | None = _f(
        None, "half size of the goal box sampled per intention [m]; null: each region's own box "
              "(scene.region_half_size, scene.prep_half_size; 0.05 m high)", 0.0, 0.5)
    model: str | None = _f(None, "a learned tracker's model file (kind hmm: hit_sim.intention.hmm.learn_hmm's); null "
                                 "for the MIF (rarely matters: only a learned tracker reads it)")
    transition: str = _f("uniform", "the MIF's mutation: uniform (Eq. 2: to any other intention alike) or the path "
                                    "of a learned task prior's JSON file (hit_sim.intention.prior: to the next goal "
                                    "the recordings' people turned to, given the pairs assembled)")


@dataclass(frozen=True)
class HighTrackerConfig:
    """High-level tracker: Bayes filter with the Gaussian ILM (paper §IV-D, Eq. 12)."""

    rate_hz: float = _f(5.0, "high-level tracking rate [Hz] (paper §IV-D)", 0.1, 30.0)
    alpha_low: float = _f(0.5, "alpha of the low level in the hierarchy (Eq. 2) per high-level period (calibrated)", 0.0, 1.0)
    alpha_high: float = _f(0.99, "alpha of the high level (Eq. 2), larger than alpha_low (calibrated)", 0.0, 1.0)
    sigma: float = _f(0.01, "Gaussian ILM process noise std per 30 Hz step [m] (chosen)", 1e-4, 1.0)
    min_speed: float = _f(0.1, "Gaussian ILM: a hand heads for a goal it is not at at least this fast [m/s] (chosen)",
                          0.0, 2.0)
    fr_radius: float = _f(0.16, "failure-recovery goal: neighbourhood radius around the end effector [m] (calibrated)", 0.0, 1.0)


@dataclass(frozen=True)
class TrackingConfig:
    low: LowTrackerConfig = field(default_factory=LowTrackerConfig)
    high: HighTrackerConfig = field(default_factory=HighTrackerConfig)


@dataclass(frozen=True)
class ControlConfig:
    """Coexistence and cooperation modules (paper §IV-E). Gains are chosen."""

    speed_scale: float = _f(0.3, "speed slider in coexistence: share of the program's nominal speed (paper §IV-B)",
                            0.01, 1.0)
    nominal_tcp_speed: float = _f(0.25, "the program's tool speed the slider scales [m/s] (URScript movel default)",
                                  0.01, 1.0)
    guided_speed_scale: float = _f(1.0, "speed limit while guided, share of the UR5e maximum, 1 m/s (chosen)", 0.01, 1.0)
    detect_prob: float = _f(0.8, "task intention detected above this probability (paper §IV-E)", 0.0, 1.0)
    detect_hold: float = _f(1.5, "... held this long [s] (paper §IV-E)", 0.0, 30.0)
    finish_prob: float = _f(0.25, "alignment finished below this probability (paper §IV-E)", 0.0, 1.0)
    coop_prob: float = _f(0.9, "switch to cooperation above this P(CO) (paper §IV-E)", 0.0, 1.0)
    coop_hold: float = _f(0.5, "... held this long [s] (paper §IV-E)", 0.0, 30.0)
    apf_radius: float = _f(0.25, "repulsive field radius around the tracked wrist [m] (chosen)", 0.0, 2.0)
    apf_gain: float = _f(0.05, "repulsive field gain [m^2/s] (chosen)", 0.0, 10.0)
    approach_height: float = _f(0.10, "height of the ready-to-push pose above the part [m] (chosen)", 0.02, 0.5)
    push_force: float = _f(30.0, "push ends when the F/T force exceeds this [N] (chosen)", 1.0, 50.0)
    push_speed: float = _f(0.03, "downward speed of the force-controlled push [m/s] (chosen)", 0.001, 0.5)
    push_goal_noise: float = _f(0.004, "half width of the uniform noise on the push goal [m] (paper §IV-E)", 0.0, 0.1)
    admittance_mass: float = _f(10.0, "admittance virtual mass [kg] (chosen: with the hands' at most 25 N it "
                                      "asks no more than the guided ramp gives, so the hand-admittance loop "
                                      "stays linear and stable for every subject; docs/models.md)", 0.01, 100.0)
    admittance_damping: float = _f(30.0, "admittance virtual damping [N s/m] (chosen)", 0.1, 1000.0)
    contact_force: float = _f(3.0, "guidance contact detected above this F/T force [N] (chosen)", 0.1, 50.0)
    admittance_deadband: float = _f(1.5, "admittance ignores this much of the F/T force [N] (chosen)", 0.0, 20.0)
    release_force: float = _f(1.0, "guidance ends when the F/T force stays below this [N] ... (chosen)", 0.0, 50.0)
    release_time: float = _f(0.6, "... this long [s] (chosen)", 0.0, 10.0)
    contact_switch: bool = _f(True, "HIT: a hand on the gripper outside a push switches to cooperation (chosen) "
                                    "(rarely matters: the simulated human takes the gripper only once HIT is in "
                                    "cooperation)")
    smoothing_window: int = _f(5, "running mean of joint velocities over this many ticks (paper §IV-E)", 1, 100)


@dataclass(frozen=True)
class InsertionConfig:
    """Tolerances of the insertion model (``hit_sim.cell.insertion``; docs/models.md, "Connectors and insertion")."""

    insertion_force: float = _f(8.0, "the seal gives way above this push force on the part [N] (chosen)", 0.1, 100.0)
    capture_tolerance: float = _f(0.0015, "a part is seated within this lateral offset from its socket axis [m] "
                                          "(chosen: the reach of the socket mouth's chamfer)", 0.0, 0.02)
    yaw_tolerance_deg: float = _f(5.0, "... and within this yaw [deg] (chosen)", 0.0, 45.0)
    seat_height_tolerance: float = _f(0.003, "... and within this height of its aligned pose [m] (chosen)",
                                      0.0, 0.02)
    jam_offset: float = _f(0.003, "a push inserts when its axis lies within this of the part's axis [m] (chosen)",
                           0.0, 0.02)
    knock_distance: float = _f(0.005, "how far a jammed part is displaced sideways [m] (chosen)", 0.0, 0.05)


@dataclass(frozen=True)
class OutputConfig:
    """What a run writes besides metrics.json and trace.npz."""

    figures: bool = _f(True, "write the tracking and trajectory/force figures (output only: no metric or trace "
                             "changes; rendering reads the trace after the trial)")
    video: bool = _f(False, "write video.mp4 (also --video) (output only)")
    fps: float = _f(30.0, "video frame rate [Hz] (output only)", 1.0, 120.0)
    width: int = _f(480, "width of each camera view [px] (output only)", 64, 3840)
    height: int = _f(360, "height of each camera view [px] (output only)", 64, 2160)
    views: tuple[str, ...] = _f(("top", "side"), "cameras shown side by side (output only)")


@dataclass(frozen=True)
class RewardConfig:
    """The reward of the Gymnasium and dm_env environments (``hit_sim.env``), per 30 Hz tick.

    r = assembled * (pairs latched this tick) - time * (the tick's length [s], while a pair is left)
    - failure * (pairs left, once, when the person gives up) - human_force * (the human's impulse
    on the robot this tick [N s]) - human_energy * (the human's work on the robot this tick [J])
    - unintended_contact * (robot-human contacts begun while the human coexists)
    - separation * max(0, separation_margin - separation [m]) while the human coexists;
    ``variant`` dense adds the potential-based progress term ``reach * (d_before - d_after)``, d the
    TCP's distance [m] to the nearest part the person has aligned and the robot has not yet pushed
    home (0 while none waits). The weights are chosen. Only the environments read them: a trial's
    metrics and trace (``run``, ``sweep``) do not depend on them.
    """

    assembled: float = _f(1.0, "reward per pair latched home (chosen)", 0.0, 1e6)
    time: float = _f(0.01, "cost per second while a pair is left to assemble (chosen: a pair latched is worth "
                           "100 s of the cell's time, four times what the paper's slowest system takes a pair; "
                           "waiting is never free)", 0.0, 1e6)
    failure: float = _f(1.0, "cost per pair left when the person gives up (chosen: a pair left costs what a pair "
                             "latched earns)", 0.0, 1e6)
    human_force: float = _f(0.01, "cost per N s of the human's force on the robot (chosen)", 0.0, 1e6)
    human_energy: float = _f(0.01, "cost per J the human spends on the robot (chosen)", 0.0, 1e6)
    unintended_contact: float = _f(1.0, "cost per robot-human contact begun while the human coexists (chosen)",
                                   0.0, 1e6)
    separation: float = _f(1.0, "cost per m the separation falls short of separation_margin, each tick (chosen)",
                           0.0, 1e6)
    separation_margin: float = _f(0.1, "separation below which the separation cost applies [m] (chosen)", 0.0, 2.0)
    variant: str = _f("sparse", "sparse: the terms above; dense: with the potential-based progress term toward "
                                "the aligned part (Ng, Harada and Russell 1999: it leaves the best policy as it is)",
                      choices=("sparse", "dense"))
    reach: float = _f(1.0, "dense: reward per m the TCP comes nearer the aligned part waiting for it (chosen: the "
                           "approach to a part, about 0.3 m, earns a third of its latch)", 0.0, 1e6)


@dataclass(frozen=True)
class CostConfig:
    """The safety cost of the Gymnasium and dm_env environments, ``info["cost"]`` each 30 Hz tick
    (Safety-Gymnasium's convention: a cost beside the reward, for constrained learners).

    cost = contact * [a robot-person contact over its ISO/TS 15066 region limit this tick]
    + separation * [the separation below S_p while the robot moves toward the person]
    + part_force * [a robot-part force over ``safety.tool_force_limit`` this tick], each [.] 0 or 1.
    The weights are chosen; only the environments read them.
    """

    contact: float = _f(1.0, "cost of a tick with a robot-person contact over its ISO/TS 15066 limit (chosen)",
                        0.0, 1e6)
    separation: float = _f(1.0, "cost of a tick with the separation below S_p while the robot moves toward the "
                                "person (chosen)", 0.0, 1e6)
    part_force: float = _f(1.0, "cost of a tick with a robot-part force over the tool force limit (chosen)", 0.0, 1e6)


@dataclass(frozen=True)
class SSMConfig:
    """Speed and separation monitoring (ISO/TS 15066:2016 §5.5.4; :mod:`hit_sim.safety.ssm`, docs/ssm.md).

    With ``enabled`` (or a system that monitors by itself: ``coexistence_ssm``, ``hit_ssm``) the
    coexistence module's speed is the largest that keeps the separation at or above the
    protective separation distance S_p, instead of the fixed 30 % slider. S_p and its violation
    time are computed for every system either way (metrics ``ssm_violation_time``).
    """

    enabled: bool = _f(False, "the speed law sets the automated motion's speed for any system (the systems "
                              "coexistence_ssm and hit_ssm monitor regardless)")
    human_speed: str = _f("tracked", "human speed toward the robot in S_h: tracked (the keypoints' tracked "
                                     "velocity, as ISO/TS 15066 §5.5.4.2.3 allows where the speed is monitored) "
                                     "or iso13855 (1.6 m/s, the conservative option for an unmonitored speed)",
                          choices=("tracked", "iso13855"))
    reaction_time: float = _f(1.0 / 30.0 + 0.002, "T_r [s]: one 30 Hz camera frame (a motion begins just after a "
                                                   "frame) plus one 2 ms cycle of the controller's 500 Hz loop, in "
                                                   "which the monitor's stop is decided and written (chosen from the "
                                                   "loop)", 0.0, 2.0)
    detection_capability: float = _f(0.020, "d [m] of ISO 13855 C = 8 (d - 14 mm) for 14 < d <= 40 mm: what the "
                                            "tracked body (a keypoint skeleton with the body's radii) can miss of the person, about a finger "
                                            "(chosen)",
                                     0.014, 0.040)
    sigma_k: float = _f(3.0, "Z_d = sigma_k times the largest position std of a tracked keypoint (chosen)",
                        0.0, 10.0)
    robot_uncertainty: float = _f(3e-5, "Z_r [m]: UR5e pose repeatability +-0.03 mm (UR5e datasheet)", 0.0, 0.1)
    max_tcp_speed: float = _f(1.0, "ceiling of the speed law [m/s] (UR5e datasheet TCP speed)", 0.01, 1.0)
    crawl_speed: float = _f(0.01, "below this allowed TCP speed [m/s] the monitor issues a protective stop "
                                  "(chosen)", 0.0, 0.5)
    resume_speed: float = _f(0.05, "hysteresis: a stop ends once the speed law allows this TCP speed [m/s] again "
                                    "(chosen: five times the crawl speed)", 0.0, 1.0)


@dataclass(frozen=True)
class SafetyConfig:
    """The robot's own safety configuration (the UR e-Series safety settings' robot limits)."""

    tool_force_limit: float = _f(150.0, "the tool force limit [N]: a robot contact force held above it for "
                                        "force_limit_time is a protective stop, counted (UR e-Series safety "
                                        "configuration, robot limits: the factory Default preset's Force) (rarely matters: a "
                                        "press holds its part with the hand's 10-25 N, and an impact passes the "
                                        "limit for milliseconds)",
                                 10.0, 1000.0)
    force_limit_time: float = _f(0.25, "how long a force must stay above tool_force_limit before the stop [s] "
                                       "(UR manual, limiting safety functions: the TCP force limit's worst-case "
                                       "detection time, 250 ms; the limit is for clamping, not impacts)",
                                 0.0, 5.0)


@dataclass(frozen=True)
class Scenario:
    """One trial: scene, subject, hidden sequence, system, parameters, seed."""

    name: str = _f("default", "scenario name (output only: names the run folder, changes no result)")
    system: str = _f("hit", "hit | coexistence | cooperation, or import path module:Class")
    seed: int = _f(0, "trial seed: every random number derives from it and human.subject (the system not)", 0, 2**63 - 1)
    time_limit: float = _f(240.0, "trial time limit [s] (chosen)", 0.1, 3600.0)
    scene: SceneConfig = field(default_factory=SceneConfig)
    human: HumanConfig = field(default_factory=HumanConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    insertion: InsertionConfig = field(default_factory=InsertionConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    ssm: SSMConfig = field(default_factory=SSMConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
