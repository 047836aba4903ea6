"""The simulated human (docs/models.md, "Simulated human").

- ``motion``: minimum-jerk reaches, holds, alignment dwells, tremor, the wrist's ``Trajectory``;
- ``subjects``: the five subject profiles and their per-trial variation;
- ``agent``: ``HumanAgent``, the task script, built on
- ``body`` (the arm's geometry), ``robot_view`` (what it sees of the robot) and ``events`` (its log).

The hand's coupling to the gripper is ``hit_sim.cell.coupling.HandCoupling``.
"""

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
