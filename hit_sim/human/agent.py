"""The simulated human: a scripted, stochastic state machine that plans where the wrist goes and what the hand does.

The script (one Python generator, advanced once per 30 Hz tick) follows the
hidden task sequence: fetch a male part from the preparation area, carry it
to its region, align it on the female part (a dwell with small corrective
motions), let go, go back for the next one. Afterwards the human watches the
parts: a part that a push left unassembled, or that was knocked out of
alignment, is re-aligned; then, depending on the system,

* ``guidance="none"`` (coexistence baseline): the human only re-aligns, so
  the robot can retry; after ``max_adjustments`` re-alignments of a part, or
  when the subject's patience runs out, the human gives up on it;
* ``guidance="recovery"`` (HIT): after re-aligning, the human reaches for the
  gripper, takes hold of it and guides the robot to the ready-to-push
  position above the part, then lets go;
* ``guidance="always"`` (cooperation baseline): the human guides the robot
  to every part and pushes it home through the robot.

The ground truth (low level: parts 1–4, preparation area, failure recovery;
high level: coexistence, cooperation) is the state of this script, so every
tick has an exact label.

The agent plans; it does not move the physics. :meth:`HumanAgent.tick` reads the
tick's physics state (an argument) and the robot as the person sees it, advances
the script and returns what the person does, as :data:`HumanAction` values: take
hold of a part (:class:`GripPart`), carry it square beneath the palm
(:class:`CarryPart`), let go of it over its female with this error
(:class:`PlacePart`), take hold of the gripper (:class:`HoldGripper`), let go of it
(:class:`LetGo`). Its wrist follows :meth:`HumanAgent.wrist_position`. The cell's
person hook (:class:`hit_sim.env.substeps.HumanHook`) applies the actions to the
physics (the carry and guide welds, the hand coupling: a force-limited
spring-damper between the palm and a hold point on the gripper, applied to the
robot every physics step, which the wrist F/T sensor sees) and sets the wrist's
mocap target. The press through the robot is the wrist's plan while the hand
holds the gripper: the coupling carries its force.

The agent is the script: its state, its motion primitives and the order of its activities
(``_main``); each activity has its own room in :mod:`hit_sim.human.routine` (fetch and align,
guide, press, supervise), with its durations and distances. It delegates the arm's geometry to
:class:`~hit_sim.human.body.HumanBody`, what it sees of the robot to
:class:`~hit_sim.human.robot_view.RobotWatcher` and its record to
:class:`~hit_sim.human.events.EventLog`. Durations and distances of the script are
named constants (chosen where no source is given); the subject profile holds what differs
between people.
"""
from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.cell.insertion import InsertionModel
from hit_sim.config import HumanConfig, SceneConfig
from hit_sim.constants import COEXISTENCE_MODE as COEXISTENCE
from hit_sim.constants import COOPERATION_MODE as COOPERATION
from hit_sim.constants import FAILURE_RECOVERY_LABEL as FAILURE_RECOVERY
from hit_sim.constants import PREP_LABEL as PREP
from hit_sim.errors import ConfigError
from hit_sim.human.actions import CarryPart, GripPart, HoldGripper, HumanAction, LetGo, PlacePart
from hit_sim.human.body import HumanBody
from hit_sim.human.events import EventLog
from hit_sim.human.motion import Hold, Trajectory
from hit_sim.human.robot_view import RobotView, RobotWatcher
from hit_sim.human.routine.fetch import PALM_ABOVE_PART, FetchAndAlign
from hit_sim.human.routine.guide import Guide
from hit_sim.human.routine.press import Press
from hit_sim.human.routine.supervise import Supervise
from hit_sim.human.subjects import SubjectProfile

__all__ = ["COEXISTENCE", "COOPERATION", "FAILURE_RECOVERY", "GUIDANCE", "PREP", "CarryPart", "GripPart",
           "Guidance", "HoldGripper", "HumanAction", "HumanAgent", "HumanState", "LetGo",
           "PlacePart", "RobotView"]

Guidance = Literal["none", "recovery", "always"]
GUIDANCE: tuple[Guidance, ...] = ("none", "recovery", "always")

# -- the script's timing (all chosen; each activity's own in hit_sim.human.routine) --------------
START_DELAY = (0.3, 1.0)  # [s] the first move starts after a uniform draw from this range (chosen: a
# moment to start, so that trials do not begin in step)
PLAN_HORIZON = 1.0  # [s] the plan keeps segments that ended less than this ago (chosen: bookkeeping,
# longer than anything the script looks back at)
CHANGE_OF_MIND_AT = (0.4, 0.7)  # a decoy reach turns at this share of its duration (uniform; chosen:
# late enough that the hand has visibly set off toward the decoy, early enough to turn before it)
HESITATION_AT = 0.5  # a hesitating reach pauses at this share of the way ... (chosen: midway)
HESITATION_RESUME = 0.6  # ... and covers the rest in this share of the reach's duration (chosen: a
# little slower than the half it has left)

_HUMAN_DEFAULTS = HumanConfig()


@dataclass
class HumanState:
    """The script's state: the ground-truth intentions (label indices of ``hit_sim.constants``) and
    the guiding flag."""

    low: int = PREP
    high: int = COEXISTENCE
    guiding: bool = False
    done: bool = False
    gave_up: set[int] = field(default_factory=set)


# A hand held back by the robot gives way: when the person presses on the robot with more than
# YIELD_FORCE while the wrist lags its plan by more than YIELD_LAG, the plan is dropped, the wrist
# holds where it is for YIELD_PAUSE and then reaches again for where it was going
# (Trajectory.rebase). Without it the wrist's target ran on up to 0.39 m ahead of a forearm
# pressed against the stopped robot, and the forearm struck the robot at 1.3 m/s when it slipped
# free (docs/models.md, "Contact forces, measured on every physics step", its impacts). All
# chosen: 20 N is a firm touch, a seventh of the hand's quasi-static limit; 5 cm twice the lag of
# an unobstructed reach at 0.8 m/s (the drive's 15 ms servo); 0.3 s a tactile reaction (0.15-0.2
# s) and the decision to go on.
YIELD_FORCE = 20.0  # [N]
YIELD_LAG = 0.05  # [m]
YIELD_PAUSE = 0.3  # [s]


class HumanAgent(FetchAndAlign, Guide, Press, Supervise):
    """Scripted human for one trial, ready to play from its first :meth:`tick`.

    Args:
        model: the work cell (the ids the person's geometry uses).
        insertion: the parts' state as the person sees it (which parts are placed, assembled, and
            the pushes that landed); the agent only reads it (its rules and welds are the cell's,
            applied by the person hook).
        subject: this trial's subject profile (already varied per trial).
        task_sequence: permutation of (1, 2, 3, 4).
        rng: the human's generator.
        start: (3,) the wrist's position at time 0 [m] (where the person rests).
        guidance: how the human uses the robot (see module docstring).
        react_to_robot: wait while the robot works where the human wants to go.
        max_adjustments: re-alignments of one part before the human gives up on it; default
            ``HumanConfig``'s ``max_adjustments`` (guidance ``"none"``) or
            ``max_guided_adjustments`` (otherwise).
        shoulder: the right shoulder, world frame [m]; default ``SceneConfig``'s.
        device: the guided admittance as the person has learned it, ``(mass [kg], damping [N s/m],
            dead band [N])`` (the scenario's ``control.admittance_*``): guided moves pull with the
            force the TCP's planned motion needs (:class:`GuidedMove`). None: guided moves are
            plain minimum-jerk reaches of the wrist.
    """

    def __init__(self, model: mujoco.MjModel, insertion: InsertionModel, subject: SubjectProfile,
                 task_sequence: tuple[int, ...], rng: np.random.Generator, *, start: np.ndarray,
                 guidance: Guidance = "recovery", react_to_robot: bool = True, max_adjustments: int | None = None,
                 shoulder: tuple[float, float, float] = SceneConfig().human_shoulder,
                 device: tuple[float, float, float] | None = None) -> None:
        if sorted(task_sequence) != list(range(1, C.NUM_PARTS + 1)):
            raise ConfigError(f"task_sequence must be a permutation of 1..{C.NUM_PARTS}, got {task_sequence}")
        if guidance not in GUIDANCE:
            raise ConfigError(f"guidance must be 'none', 'recovery' or 'always', got {guidance!r}")
        if max_adjustments is None:
            max_adjustments = (_HUMAN_DEFAULTS.max_adjustments if guidance == "none"
                               else _HUMAN_DEFAULTS.max_guided_adjustments)
        self.insertion = insertion
        self.subject = subject
        self.sequence = tuple(task_sequence)
        self.rng = rng
        self.guidance = guidance
        self.react_to_robot = react_to_robot
        self.max_adjustments = max_adjustments
        self.device = device
        self.body = HumanBody(model, shoulder)
        self.grasp_site = model.site(C.GRASP_SITE).id  # the gripper's handle, where the hand takes hold
        self.robot = RobotWatcher()
        self.events = EventLog()
        self.tremor = subject.make_tremor(rng)
        self.state = HumanState()
        self.adjustments = [0] * C.NUM_PARTS
        self.yields = 0  # times the hand gave way to the robot (YIELD_FORCE)
        self.pushes_seen = [0] * C.NUM_PARTS
        self.placed_at = [np.inf] * C.NUM_PARTS  # when each part was last aligned [s]
        self.carrying: int | None = None  # the part in the hand
        start = np.array(start, dtype=float)
        self.traj = Trajectory(start, 0.0, tremor=self.tremor)
        self.rest = start.copy()
        self._script: Generator[None, None, None] = self._main()
        self._t = 0.0
        self._interp_span: tuple[float, float] | None = None
        self._interp: tuple[np.ndarray, np.ndarray] = (start, np.zeros(3))
        # The tick's physics state, as the person sees it: set by each tick() for its script to read
        # (the agent never writes it); and what the person does in that tick.
        self._seen: mujoco.MjData | None = None
        self._actions: list[HumanAction] = []

    # -- the body's names, as the trial and the tests use them ------------------------------------
    @property
    def hand_body(self) -> int:
        """Id of the dynamic arm body ``human_arm`` (the wrist the cameras see; parts weld to it)."""
        return self.body.hand_body

    @property
    def mocap(self) -> int:
        """Mocap index of the wrist."""
        return self.body.mocap

    @property
    def palm_site(self) -> int:
        """Id of the palm site ``human_grip``."""
        return self.body.palm_site

    @property
    def shoulder(self) -> np.ndarray:
        return self.body.shoulder

    # -- public ------------------------------------------------------------------
    def tick(self, t: float, data: mujoco.MjData, view: RobotView) -> list[HumanAction]:
        """Advance the script to time ``t`` [s] (30 Hz) on the physics state ``data`` (read only) and the
        robot as seen (``view``); returns what the person does this tick, in order."""
        self.robot.see(t, view)
        self._t, self._seen = t, data
        self._actions = []
        if not self.state.guiding and view.touch > YIELD_FORCE:
            wrist = data.xpos[self.body.hand_body].copy()
            if float(np.linalg.norm(self.traj.position(t) - wrist)) > YIELD_LAG:  # held back: give way
                self.traj.rebase(t, wrist, YIELD_PAUSE,
                                 self.subject.reach_time(float(np.linalg.norm(self.traj.end_position - wrist))))
                self.yields += 1
        try:
            if not self.state.done:
                try:
                    next(self._script)
                except StopIteration:
                    self.state.done = True
            if self.carrying is not None:  # the wrist holds the part square to its female, beneath the palm
                below = PALM_ABOVE_PART + self.insertion.geometry.male_height
                self._actions.append(CarryPart(self.carrying, self.body.palm(data) - [0.0, 0.0, below]))
        finally:
            self._seen = None  # the state is the tick's: never kept past it
        self.traj.prune(t - PLAN_HORIZON)
        return self._actions

    def wrist_position(self, t: float) -> np.ndarray:
        """Planned wrist position (3,) [m] at time ``t`` (plan + tremor)."""
        return self.traj.position(t)

    def wrist_between(self, t: float, t0: float, t1: float) -> np.ndarray:
        """Wrist position (3,) [m] at ``t`` in [t0, t1], interpolated linearly between the plan's poses
        at the two ticks (for every physics step while guiding: the plan is smooth at 30 Hz)."""
        if self._interp_span != (t0, t1):
            self._interp_span = (t0, t1)
            p0 = self.wrist_position(t0)
            self._interp = (p0, self.wrist_position(t1) - p0)
        a = (t - t0) / (t1 - t0)
        p0, dp = self._interp
        return p0 + a * dp

    @property
    def _data(self) -> mujoco.MjData:
        """The physics state of the tick being played (only inside :meth:`tick`)."""
        if self._seen is None:
            raise RuntimeError("the script reads the physics state only inside tick()")
        return self._seen

    @property
    def gt_low(self) -> int:
        return self.state.low

    @property
    def gt_high(self) -> int:
        return self.state.high

    @property
    def guiding(self) -> bool:
        return self.state.guiding

    # -- script helpers -----------------------------------------------------------
    def _wait_until(self, t_end: float) -> Generator[None, None, None]:
        while self._t < t_end:
            yield

    def _reach(self, goal: np.ndarray, low: int, *,
               allow_change_of_mind: bool = False) -> Generator[None, None, None]:
        """Reach ``goal`` [m] with label ``low``; maybe start toward another region first."""
        self.state.low = low
        self._sync()
        t0 = self.traj.end_time
        start = self.traj.end_position
        if allow_change_of_mind and low < PREP and self.subject.draws_change_of_mind(self.rng):
            others = [j for j in range(C.NUM_PARTS) if j != low and not self.insertion.assembled[j]]
            if others:
                decoy = int(self.rng.choice(others))
                decoy_goal = self._region_hover(decoy)
                seg = self.subject.plan_reach(t0, start, decoy_goal, self.rng)
                self.traj.append(seg)
                self.state.low = decoy
                t_switch = t0 + seg.duration * self.rng.uniform(*CHANGE_OF_MIND_AT)
                yield from self._wait_until(t_switch)
                self.state.low = low
                self.traj.retarget(self._t, goal, speed_factor=self.subject.speed_factor)
                yield from self._wait_until(self.traj.end_time)
                return
        pause = self.subject.draw_hesitation(self.rng)
        seg = self.subject.plan_reach(t0, start, goal, self.rng)
        if pause > 0.0:  # stop part way, then go on
            mid = self.traj.reach(start + HESITATION_AT * (goal - start), seg.duration * HESITATION_AT,
                                  HESITATION_AT * seg.bow)
            self.traj.append(Hold(mid.t_end, pause, mid.goal))  # at the reach's goal exactly
            self.traj.reach(goal, seg.duration * HESITATION_RESUME)
        else:
            self.traj.append(seg)
        yield from self._wait_until(self.traj.end_time)

    def _hold(self, duration: float) -> Generator[None, None, None]:
        self._sync()
        self.traj.hold(duration)
        yield from self._wait_until(self.traj.end_time)

    def _move(self, goal: np.ndarray, duration: float) -> Generator[None, None, None]:
        """A plain minimum-jerk reach of the wrist to ``goal`` [m] in ``duration`` [s], to its end."""
        self.traj.reach(goal, duration)
        yield from self._wait_until(self.traj.end_time)

    def _sync(self) -> None:
        """Make the plan reach the present (pad with a hold)."""
        if self._t > self.traj.end_time + 1e-9:
            self.traj.hold(self._t - self.traj.end_time)

    def _main(self) -> Generator[None, None, None]:
        yield from self._hold(float(self.rng.uniform(*START_DELAY)))
        for part in self.sequence:
            i = part - 1
            yield from self._fetch(i)
            yield from self._align(i, carried=True)
            if self.guidance == "always":
                # Having pressed the part home through the robot, the hand goes on to the next part:
                # the robot stays where it was let go, so there is no way to clear for it.
                yield from self._guide(i, push=True)
            else:
                yield from self._back_to_rest()
        yield from self._supervise()
