"""Subject profiles: how one simulated person moves, aligns, hesitates and guides.

The paper's pilot study had five subjects (§V). ``s1`` ... ``s5`` are five
invented profiles spanning a realistic spread (fast/slow, skilled/sloppy,
patient/impatient), each with a task-order habit (used where ``human.order_model`` is
``habit``); every number is chosen, within the ranges in each field's metadata, but for the
alignment dwell: its mean and std (in the ratios the profiles
chose) are calibrated on the cooperation baseline, where the person sets the pace
(``docs/calibration.md``: 0.4 times the first choices). A trial draws its own variant of the profile with
:func:`sample_trial_subject` (``HumanConfig.variation``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hit_sim.constants import NUM_PARTS
from hit_sim.errors import ConfigError
from hit_sim.human.motion import (
    MAX_REACH_PEAK_SPEED,
    MIN_JERK_PEAK_FACTOR,
    Dwell,
    Reach,
    Tremor,
    bow_vector,
    make_dwell,
    reach_duration,
)
from hit_sim.registry import SUBJECTS as SUBJECT_REGISTRY

FloatArray = NDArray[np.float64]


def _p(lo: float, hi: float, doc: str) -> Any:
    """A profile parameter with its physical range [lo, hi] (inclusive)."""
    return field(metadata={"lo": lo, "hi": hi, "doc": doc})


def _habit(default: float, lo: float, hi: float, doc: str) -> Any:
    """A trait of the person, not of the trial: the same in every trial (no per-trial variation)."""
    return field(default=default, metadata={"lo": lo, "hi": hi, "doc": doc, "per_person": True})


@dataclass(frozen=True)
class SubjectProfile:
    """One simulated subject. Units in brackets; ranges in each field's metadata."""

    name: str
    speed_factor: float = _p(0.8, 1.4, "reach speed factor; reach duration divides by it [-]")
    duration_jitter: float = _p(0.0, 0.3, "relative std of single reach durations [-]")
    path_curvature: float = _p(0.0, 0.2, "bow of a reach: mid-path offset / reach distance [-]")
    tremor_amplitude: float = _p(0.0, 0.001, "bound on the tremor displacement [m] (sub-millimetre)")
    dwell_mean: float = _p(0.5, 12.0, "mean alignment dwell time [s]")
    dwell_std: float = _p(0.0, 5.0, "std of the alignment dwell time [s]")
    approach_error_std: float = _p(0.0, 0.02, "per-axis xy error at the end of the reach, before corrections [m]")
    align_error_std: float = _p(0.0001, 0.003, "per-axis xy std of the final alignment error [m]")
    correction_rate: float = _p(0.2, 3.0, "corrective motions per second of dwell [1/s]")
    hesitation_prob: float = _p(0.0, 1.0, "probability that a reach pauses midway [-]")
    hesitation_time: float = _p(0.0, 5.0, "mean length of such a pause [s]")
    change_of_mind_prob: float = _p(0.0, 1.0, "probability that a reach is retargeted midway [-]")
    guide_stiffness: float = _p(50.0, 2000.0, "stiffness of the hand-gripper spring when guiding [N/m]")
    guide_damping: float = _p(1.0, 200.0, "damping of the hand-gripper spring [N s/m]")
    guide_force_limit: float = _p(5.0, 25.0, "largest guiding force [N] (F/T range is 50 N)")
    patience: float = _p(2.0, 120.0, "how long the human waits for the robot before re-aligning / giving up [s]")
    slowdown_distance: float = _p(0.0, 1.0, "the human waits while the robot, at work or moving, is closer than this to where the hand must go [m]")
    # The task-order habit (human.order_model habit): Plackett-Luce log-worth -consistency x
    # direction x (i - 1) for part i, so direction +1 prefers parts 1, 2, 3, 4 in turn, -1 the reverse.
    order_direction: float = _habit(1.0, -1.0, 1.0, "the habit's sense: +1 from part 1 to 4, -1 from 4 to 1 [-]")
    order_consistency: float = _habit(0.0, 0.0, 5.0, "how strongly the person keeps to the habit: 0 any order "
                                                     "alike, 2 the habit's first part first in 86 % of trials [-]")

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"subject name must be a non-empty string, got {self.name!r}")
        for f in fields(self):
            if f.name == "name":
                continue
            value = getattr(self, f.name)
            lo, hi = f.metadata["lo"], f.metadata["hi"]
            if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
                raise ConfigError(
                    f"subject {self.name!r}: {f.name} = {value!r} is outside [{lo}, {hi}] ({f.metadata['doc']})"
                )

    # -- helpers for the agent ------------------------------------------------
    def reach_time(self, distance_m: float, rng: np.random.Generator | None = None) -> float:
        """Duration [s] of a reach over ``distance_m`` [m] for this subject.

        :func:`~hit_sim.human.motion.reach_duration` with this subject's speed
        factor; with ``rng``, times a log-normal jitter (``duration_jitter``,
        clipped at 2 std), never so short that the peak speed exceeds 1.5 m/s.
        """
        duration = reach_duration(distance_m, self.speed_factor)
        if rng is not None and self.duration_jitter > 0.0:
            z = float(np.clip(rng.standard_normal(), -2.0, 2.0))
            duration *= math.exp(self.duration_jitter * z)
        return max(duration, MIN_JERK_PEAK_FACTOR * distance_m / MAX_REACH_PEAK_SPEED, 0.2)

    def plan_reach(self, t0: float, start: ArrayLike, goal: ArrayLike, rng: np.random.Generator,
                   duration: float | None = None) -> Reach:
        """A bowed minimum-jerk reach from ``start`` to ``goal`` [m] starting at ``t0`` [s].

        The bow's size is ``path_curvature`` times the distance, its sideways
        sense random; the duration is :meth:`reach_time` unless given.
        """
        start_v = np.asarray(start, dtype=float)
        goal_v = np.asarray(goal, dtype=float)
        dist = float(np.linalg.norm(goal_v - start_v))
        side = 1.0 if rng.random() < 0.5 else -1.0
        bow = bow_vector(start_v, goal_v, self.path_curvature * rng.uniform(0.5, 1.5), side_sign=side)
        if duration is None:
            duration = self.reach_time(dist, rng)
        return Reach(t0, duration, start_v, goal_v, bow)

    def draw_dwell_time(self, rng: np.random.Generator) -> float:
        """Alignment dwell time [s]: gamma-distributed with ``dwell_mean`` and ``dwell_std``."""
        if self.dwell_std <= 0.0:
            return self.dwell_mean
        shape = (self.dwell_mean / self.dwell_std) ** 2
        return float(rng.gamma(shape, self.dwell_std**2 / self.dwell_mean))

    def draw_approach_error(self, rng: np.random.Generator) -> FloatArray:
        """Where the reach lands relative to the target: (3,) [m], xy Gaussian, z = 0."""
        return np.array([*(self.approach_error_std * rng.standard_normal(2)), 0.0])

    def draw_alignment_error(self, rng: np.random.Generator) -> FloatArray:
        """Final placement error of the male part: (3,) [m], xy Gaussian, z = 0."""
        return np.array([*(self.align_error_std * rng.standard_normal(2)), 0.0])

    def plan_alignment(self, t0: float, start: ArrayLike, final: ArrayLike, rng: np.random.Generator,
                       duration: float | None = None) -> Dwell:
        """Alignment dwell from ``start`` to ``final`` [m] with about ``correction_rate`` corrections per second."""
        if duration is None:
            duration = self.draw_dwell_time(rng)
        n = max(1, round(self.correction_rate * duration))
        jitter = max(self.approach_error_std, self.align_error_std) / 2.0
        return make_dwell(t0, duration, start, final, rng, n_corrections=n, jitter_m=jitter)

    def make_tremor(self, rng: np.random.Generator) -> Tremor:
        """This subject's tremor (8-12 Hz, norm at most ``tremor_amplitude``)."""
        return Tremor.sample(rng, self.tremor_amplitude)

    def draw_hesitation(self, rng: np.random.Generator) -> float:
        """Length [s] of a midway pause in the next reach; 0 for none."""
        if rng.random() >= self.hesitation_prob or self.hesitation_time <= 0.0:
            return 0.0
        return float(rng.exponential(self.hesitation_time))

    def draws_change_of_mind(self, rng: np.random.Generator) -> bool:
        """Whether the next reach is retargeted midway."""
        return bool(rng.random() < self.change_of_mind_prob)


SUBJECTS: dict[str, SubjectProfile] = {
    p.name: p
    for p in (
        # Skilled and quick, patient: the "expert".
        SubjectProfile(
            name="s1", speed_factor=1.15, duration_jitter=0.08, path_curvature=0.06,
            tremor_amplitude=0.0003, dwell_mean=1.2, dwell_std=0.32, approach_error_std=0.004,
            align_error_std=0.00035, correction_rate=1.2, hesitation_prob=0.05, hesitation_time=0.6,
            change_of_mind_prob=0.05, guide_stiffness=400.0, guide_damping=25.0,
            guide_force_limit=15.0, patience=30.0, slowdown_distance=0.25,
            order_direction=1.0, order_consistency=2.0,
        ),
        # Average on every count.
        SubjectProfile(
            name="s2", speed_factor=1.0, duration_jitter=0.10, path_curvature=0.08,
            tremor_amplitude=0.0004, dwell_mean=1.4, dwell_std=0.4, approach_error_std=0.005,
            align_error_std=0.00045, correction_rate=1.0, hesitation_prob=0.10, hesitation_time=0.8,
            change_of_mind_prob=0.10, guide_stiffness=300.0, guide_damping=20.0,
            guide_force_limit=12.0, patience=25.0, slowdown_distance=0.30,
            order_direction=1.0, order_consistency=1.0,
        ),
        # Slow and careful, very patient, keeps well away from the robot.
        SubjectProfile(
            name="s3", speed_factor=0.85, duration_jitter=0.08, path_curvature=0.05,
            tremor_amplitude=0.0003, dwell_mean=2.0, dwell_std=0.48, approach_error_std=0.003,
            align_error_std=0.0003, correction_rate=0.8, hesitation_prob=0.15, hesitation_time=1.0,
            change_of_mind_prob=0.05, guide_stiffness=250.0, guide_damping=20.0,
            guide_force_limit=10.0, patience=45.0, slowdown_distance=0.40,
            order_direction=-1.0, order_consistency=1.5,
        ),
        # Fast and impatient, curved paths, pushes the robot hard.
        SubjectProfile(
            name="s4", speed_factor=1.3, duration_jitter=0.12, path_curvature=0.12,
            tremor_amplitude=0.0006, dwell_mean=1.04, dwell_std=0.28, approach_error_std=0.007,
            align_error_std=0.0005, correction_rate=1.5, hesitation_prob=0.05, hesitation_time=0.5,
            change_of_mind_prob=0.20, guide_stiffness=600.0, guide_damping=30.0,
            guide_force_limit=22.0, patience=12.0, slowdown_distance=0.15,
            order_direction=1.0, order_consistency=0.5,
        ),
        # Sloppy and hesitant: the one whose placements often miss the fit tolerance.
        SubjectProfile(
            name="s5", speed_factor=0.95, duration_jitter=0.15, path_curvature=0.10,
            tremor_amplitude=0.0007, dwell_mean=1.2, dwell_std=0.6, approach_error_std=0.008,
            align_error_std=0.0007, correction_rate=1.0, hesitation_prob=0.30, hesitation_time=1.2,
            change_of_mind_prob=0.15, guide_stiffness=350.0, guide_damping=20.0,
            guide_force_limit=18.0, patience=20.0, slowdown_distance=0.30,
            order_direction=-1.0, order_consistency=0.3,
        ),
    )
}


for _name, _profile in SUBJECTS.items():
    SUBJECT_REGISTRY.register(_name)(_profile)


def get_subject(name: str) -> SubjectProfile:
    """The registered profile called ``name``; ConfigError listing the valid names otherwise."""
    try:
        return SUBJECTS[name]
    except (KeyError, TypeError):
        from hit_sim.human.population import resolve

        person = resolve(name)
        if person is not None:
            return person
        raise ConfigError(
            f"unknown subject {name!r}; valid subjects: {', '.join(sorted(SUBJECTS))}, or a generated person "
            "pop<seed>-<index>"
        ) from None


def sample_trial_subject(profile: SubjectProfile, variation: float,
                         rng: np.random.Generator) -> SubjectProfile:
    """Per-trial variant of ``profile``.

    Every numeric parameter but the task-order habit is multiplied by ``exp(variation * z)``, ``z``
    standard normal (median-preserving log-normal with relative spread
    ``variation``), then clipped to the parameter's physical range. The draws
    happen in field order, so the same generator state gives the same variant.
    """
    if not (math.isfinite(variation) and 0.0 <= variation <= 1.0):
        raise ConfigError(f"variation must be in [0, 1], got {variation!r}")
    changes: dict[str, float] = {}
    for f in fields(profile):
        if f.name == "name" or f.metadata.get("per_person"):  # (a habit is the person's, in every trial)
            continue
        z = rng.standard_normal()
        value = getattr(profile, f.name) * math.exp(variation * z)
        changes[f.name] = float(np.clip(value, f.metadata["lo"], f.metadata["hi"]))
    return replace(profile, **changes)


ORDER_MODELS = ("uniform", "habit")


def order_log_worths(profile: SubjectProfile) -> FloatArray:
    """(4,) the Plackett-Luce log-worths of parts 1..4 under ``profile``'s habit."""
    return -profile.order_consistency * profile.order_direction * np.arange(NUM_PARTS, dtype=float)


def order_probability(order: tuple[int, ...], profile: SubjectProfile) -> float:
    """The probability of the order ``order`` (parts 1..4) under ``profile``'s habit (Plackett-Luce)."""
    w = np.exp(order_log_worths(profile))
    left = list(range(NUM_PARTS))
    p = 1.0
    for part in order:
        p *= w[part - 1] / w[left].sum()
        left.remove(part - 1)
    return float(p)


def draw_task_sequence(rng: np.random.Generator, profile: SubjectProfile | None = None,
                       model: str = "uniform") -> tuple[int, ...]:
    """An order of the parts 1..4, e.g. ``(2, 3, 1, 4)``.

    ``uniform``: every order alike (a random permutation). ``habit``: the person's habit, a
    Plackett-Luce model (Luce 1959, Plackett 1975) with the log-worths of
    :func:`order_log_worths`: the next part is drawn from those left with probability in
    proportion to its worth, one uniform draw a part.
    """
    if model == "uniform" or profile is None:
        return tuple(int(i) + 1 for i in rng.permutation(NUM_PARTS))
    if model not in ORDER_MODELS:
        raise ConfigError(f"order model must be one of {', '.join(ORDER_MODELS)} (got {model!r})")
    if not hasattr(profile, "order_consistency"):
        raise ConfigError(f"human.order_model habit: the subject {type(profile).__name__} has no task-order habit "
                          "(expected a SubjectProfile with order_direction and order_consistency)")
    w = np.exp(order_log_worths(profile))
    left = list(range(NUM_PARTS))
    order = []
    for _ in range(NUM_PARTS - 1):
        p = w[left] / w[left].sum()
        k = min(int(np.searchsorted(np.cumsum(p), rng.random(), side="right")), len(left) - 1)
        order.append(left.pop(k) + 1)
    order.append(left[0] + 1)
    return tuple(order)
