"""The ``metrics.json`` contract in one place: what a trial accumulates, and the record.

Its keys and what they mean: docs/outputs.md, "metrics.json".

:class:`MetricsAccumulator` is fed by the loop at three rates: every physics step
while the human guides (force and energy), every 30 Hz tick (separation,
contacts, path, assemblies) and once at the end (:meth:`MetricsAccumulator.finish`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hit_sim import __version__
from hit_sim import constants as C
from hit_sim.vec import norm

TERMINATIONS = ("completed", "gave_up", "time_limit", "diverged")
RUNNING = "running"  # the termination of an episode that has not ended
STOPPED = "stopped"  # the termination of a run its user stopped (the viewer closed)


def _accuracy(p: np.ndarray, gt: np.ndarray) -> float | None:
    """Share of ticks whose most likely intention is the ground truth, over the ticks that have one
    (a label of -1 is unknown); None where none has."""
    known = gt >= 0
    if not known.any():
        return None
    return float(np.mean(np.argmax(p[known], axis=1) == gt[known]))


def majority_share(gt: np.ndarray) -> float | None:
    """Share of the ticks whose ground truth is the most frequent label among them.

    The accuracy of the best constant answer over the same ticks as :func:`_accuracy` ("always
    coexistence" at the high level, on most trials): the baseline a tracker's frame-wise
    accuracy should be read against. ``gt`` (n,) int labels, -1 unknown (left out); None where
    no tick has a label.
    """
    known = np.asarray(gt)
    known = known[known >= 0]
    if not known.size:
        return None
    return float(np.bincount(known).max() / known.size)


def tracking_delay(t: np.ndarray, gt: np.ndarray, p: np.ndarray) -> tuple[float | None, int]:
    """The tracker's delay: median time from a change of the ground truth to its first match.

    A change is a tick ``i`` whose ground truth differs from tick ``i - 1``'s, both known (a
    label of -1 is unknown: a person at the mouse has no ground truth). Its delay is
    ``t[j] - t[i]`` for the first tick ``j >= i`` at which the tracked most likely intention
    (argmax of ``p``, ties to the lower index as in the accuracy) equals the new ground truth,
    while that ground truth still holds; 0 when the tracker already agreed at ``i``. A change
    the tracker never matched before the ground truth changed again (or the trial ended) has no
    delay: it is counted as missed instead, so that the median is not of the matched ones alone
    without saying so.

    Args:
        t: (n,) tick times [s]. gt: (n,) int ground truth. p: (n, k) tracked probabilities.

    Returns:
        (median delay [s], or None where no change was matched; the number of missed changes).
    """
    gt = np.asarray(gt)
    tracked = np.argmax(p, axis=1)
    boundaries = np.flatnonzero(gt[1:] != gt[:-1]) + 1
    ends = np.append(boundaries[1:], gt.size) if boundaries.size else boundaries
    known = (gt[boundaries] >= 0) & (gt[boundaries - 1] >= 0)
    changes, ends = boundaries[known], ends[known]
    delays: list[float] = []
    missed = 0
    for start, end in zip(changes, ends, strict=True):
        match = np.flatnonzero(tracked[start:end] == gt[start])
        if match.size:
            delays.append(float(t[start + match[0]] - t[start]))
        else:
            missed += 1
    return (float(np.median(delays)) if delays else None), missed


def tracking_metrics(trace: dict[str, np.ndarray]) -> dict[str, Any]:
    """The trackers' record from the trace: accuracy, its majority-class baseline, delay, misses, per level."""
    out: dict[str, Any] = {}
    for level in ("low", "high"):
        gt, p = trace[f"gt_{level}"], trace[f"p_{level}"]
        out[f"tracking_accuracy_{level}"] = _accuracy(p, gt)
    for level in ("low", "high"):
        out[f"majority_share_{level}"] = majority_share(trace[f"gt_{level}"])
    for level in ("low", "high"):
        delay, missed = tracking_delay(trace["t"], trace[f"gt_{level}"], trace[f"p_{level}"])
        out[f"tracking_delay_{level}"] = delay
        out[f"tracking_missed_{level}"] = missed
    return out


class MetricsAccumulator:
    """Running sums of one trial.

    Args:
        has_coexistence, has_cooperation: the system's modules (a metric of a mode the system
            lacks is ``None`` in the record).
        dt_physics: the physics step [s].
    """

    def __init__(self, *, has_coexistence: bool, has_cooperation: bool, dt_physics: float) -> None:
        self.has_coexistence = has_coexistence
        self.has_cooperation = has_cooperation
        self.dt = dt_physics
        self.automated_path = 0.0  # [m]
        self.guided_path = 0.0  # [m]
        self.force_integral = 0.0  # [N s]
        self.energy = 0.0  # [J]
        self.min_separation = np.inf  # [m]
        self.unintended_contacts = 0
        self._in_contact = False
        self.max_part_force = 0.0  # [N]
        self.max_human_contact_force = 0.0  # [N]
        self.max_human_contact_share = 0.0  # of the region's ISO/TS 15066 quasi-static limit
        self.t_last_assembly: float | None = None
        self.n_assembled = 0
        self.ssm_violation_time = 0.0  # [s]
        self._automated_speed_sum = 0.0  # [m/s] summed over the automated ticks
        self._automated_ticks = 0

    # -- every physics step while the human guides ---------------------------------
    def add_guidance(self, force: np.ndarray, hold_velocity: np.ndarray) -> None:
        """The human's force on the gripper (3,) [N] and the hold point's velocity (3,) [m/s] over one step."""
        self.force_integral += norm(force) * self.dt
        self.energy += abs(float(force @ hold_velocity)) * self.dt

    # -- every tick ----------------------------------------------------------------
    def add_separation(self, distance: float) -> None:
        """A coexisting tick's person-robot separation [m]: the running minimum, capped at 1 m."""
        self.min_separation = min(self.min_separation, distance, 1.0)

    def add_contact_state(self, touching: bool, coexisting: bool) -> None:
        """A human-robot contact that begins while the human means to coexist is unintended."""
        if touching and not self._in_contact and coexisting:
            self.unintended_contacts += 1
        self._in_contact = touching

    def add_contact_forces(self, part_force: float, human_contact_force: float, human_contact_share: float = 0.0) -> None:
        """A tick's largest robot-part and robot-human contact forces [N] (over its physics steps), and
        the largest robot-human force as a share of its body region's ISO/TS 15066 limit."""
        self.max_part_force = max(self.max_part_force, part_force)
        self.max_human_contact_force = max(self.max_human_contact_force, human_contact_force)
        self.max_human_contact_share = max(self.max_human_contact_share, human_contact_share)

    def add_ssm(self, violation: bool, tcp_speed: float, dt_tick: float, *, automated: bool) -> None:
        """A tick of the separation monitor: whether the separation fell short of S_p while the robot
        moved toward the person (counted while the human coexists), and the TCP speed [m/s]."""
        if violation:
            self.ssm_violation_time += dt_tick
        if automated:
            self._automated_speed_sum += tcp_speed
            self._automated_ticks += 1

    def add_path(self, step_len: float, *, guided: bool, automated: bool) -> None:
        """TCP path [m] of one tick, charged to guidance or to the coexistence module."""
        if guided:
            self.guided_path += step_len
        elif automated:
            self.automated_path += step_len

    def add_assemblies(self, n_assembled: int, t: float) -> bool:
        """The number of pairs assembled after a tick at time ``t`` [s]; True if it grew."""
        if n_assembled > self.n_assembled:
            self.t_last_assembly = t
            self.n_assembled = n_assembled
            return True
        return False

    # -- the record ----------------------------------------------------------------
    def completion_time(self, termination: str, duration: float, time_limit: float) -> float:
        """When the task ended [s], as the paper's Table I counts it (failures included).

        ``completed``: the last assembly. ``gave_up``: the end of the trial, the tick at which the
        human had given up on every part left and the robot had finished what it was doing, so
        the task ended with failures. Otherwise (the time limit, a diverged or running episode)
        neither happened and the time limit stands in.
        """
        if termination == "completed" and self.t_last_assembly is not None:
            return float(self.t_last_assembly)
        if termination == "gave_up":
            return float(duration)
        return float(time_limit)

    def finish(self, *, system: str, subject: str, seed: int, task_sequence: tuple[int, ...],
               time_limit: float, termination: str, duration: float, ticks: int, n_assembled: int,
               push_attempts: int, failed_pushes: int, adjustments: int, ik_failures: int,
               trace: dict[str, np.ndarray], protective_stops: int = 0, force_limit_stops: int = 0,
               ssm_stops: int = 0) -> dict[str, Any]:
        """The ``metrics.json`` record (JSON-serialisable); the accuracies come from ``trace``."""
        if termination not in (*TERMINATIONS, RUNNING, STOPPED):
            raise ValueError(f"termination must be one of {(*TERMINATIONS, RUNNING, STOPPED)}, got {termination!r}")
        completed = termination == "completed"
        guided = self.has_cooperation
        return {
            "system": system,
            "subject": subject,
            "seed": seed,
            "task_sequence": list(task_sequence),
            "completed": completed,
            "completion_time": self.completion_time(termination, duration, time_limit),
            "automated_path": self.automated_path if self.has_coexistence else None,
            "guided_path": self.guided_path if guided else None,
            "human_force": self.force_integral / max(duration, 1e-9) if guided else None,
            "human_energy": self.energy if guided else None,
            "failures": C.NUM_PARTS - n_assembled,
            "push_attempts": push_attempts,
            "failed_pushes": failed_pushes,
            "adjustments": adjustments,
            **tracking_metrics(trace),
            "min_separation": float(self.min_separation),
            "unintended_contacts": int(self.unintended_contacts),
            "max_part_force": float(self.max_part_force),
            "max_human_contact_force": float(self.max_human_contact_force),
            "max_human_contact_share": float(self.max_human_contact_share),
            "protective_stops": int(protective_stops),
            "force_limit_stops": int(force_limit_stops),
            "ssm_violation_time": float(self.ssm_violation_time),
            "ssm_stops": int(ssm_stops),
            "automated_tcp_speed": (self._automated_speed_sum / self._automated_ticks
                                    if self.has_coexistence and self._automated_ticks else None),
            "ik_failures": int(ik_failures),
            "termination": termination,
            "sim_time": duration,
            "ticks": ticks,
            "version": __version__,
        }


__all__ = ["RUNNING", "STOPPED", "TERMINATIONS", "MetricsAccumulator", "majority_share", "tracking_delay",
           "tracking_metrics"]
