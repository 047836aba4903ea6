"""The simulated human: motion primitives, subject profiles (and the agent built on them)."""

from __future__ import annotations

from hit_sim.human.motion import (
    Dwell,
    Hold,
    Reach,
    Segment,
    Trajectory,
    Tremor,
    WristState,
    bow_vector,
    make_dwell,
    min_jerk,
    reach_duration,
)
from hit_sim.human.subjects import (
    SUBJECTS,
    SubjectProfile,
    draw_task_sequence,
    get_subject,
    sample_trial_subject,
)

__all__ = [
    "SUBJECTS",
    "Dwell",
    "Hold",
    "Reach",
    "Segment",
    "SubjectProfile",
    "Trajectory",
    "Tremor",
    "WristState",
    "bow_vector",
    "draw_task_sequence",
    "get_subject",
    "make_dwell",
    "min_jerk",
    "reach_duration",
    "sample_trial_subject",
]
