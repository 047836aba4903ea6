"""A learned, time-varying task prior for the low-level tracker: P(next goal | goal now, pairs done).

Paper §VI names "how to incorporate the prior knowledge of the assembly task sequence by learning
from task recordings" as future work. :class:`TaskPrior` holds, for each task state (which of the
four pairs are assembled: 16 states, what the robot is told) and each current goal (parts 1-4,
the preparation area), the probabilities of the goal the person turns to next. It is learned from
recordings (:mod:`hit_sim.study.recordings`) by counting the ground truth's changes of goal with a
Dirichlet prior (:func:`learn_prior`; counts, not a sequence model: the task state and the current
goal are all a next goal depends on in this task, and with 16 x 5 x 5 cells a few dozen trials
fill it). The MIF uses it as a time-varying transition (Eq. 2 generalised): a particle that
mutates goes to intention j with probability in proportion to P(j | its intention, the state),
instead of uniformly (``tracking.low.transition``: a prior's file; ``uniform`` keeps Eq. 2).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hit_sim import constants as C
from hit_sim.errors import ConfigError

N_GOALS = C.NUM_PARTS + 1  # parts 1-4 and the preparation area (the MIF's goals)
N_STATES = 2 ** C.NUM_PARTS  # which pairs are assembled, as a bit mask (part i: bit i)
FORMAT = "hit_sim-task-prior"
DIRICHLET = 1.0  # pseudo-count per cell (chosen: Laplace's rule; an unseen next goal keeps some chance)


def state_index(assembled: Sequence[bool]) -> int:
    """The task state's index: bit i set where pair i (0-based) is assembled."""
    return int(sum(1 << i for i, a in enumerate(assembled) if a))


class TaskPrior:
    """``counts`` (16, 5, 5): changes of goal seen, from the goal of axis 1 to that of axis 2, in each
    task state (axis 0); ``pseudo``: the Dirichlet pseudo-count added to each cell."""

    def __init__(self, counts: np.ndarray, pseudo: float = DIRICHLET) -> None:
        counts = np.asarray(counts, dtype=float)
        if counts.shape != (N_STATES, N_GOALS, N_GOALS) or not np.all(np.isfinite(counts)) or counts.min() < 0:
            raise ConfigError(f"task prior: counts must be ({N_STATES}, {N_GOALS}, {N_GOALS}) non-negative numbers "
                              f"(got shape {counts.shape})")
        if not (np.isfinite(pseudo) and pseudo > 0):
            raise ConfigError(f"task prior: the pseudo-count must be positive (got {pseudo})")
        self.counts = counts
        self.pseudo = float(pseudo)
        w = counts + pseudo
        for s in range(N_STATES):
            np.fill_diagonal(w[s], 0.0)
        self._weights = w / w.sum(axis=2, keepdims=True)

    def weights(self, assembled: Sequence[bool]) -> np.ndarray:
        """(5, 5) P(next goal j | goal i) in the task state ``assembled``; the diagonal 0."""
        return self._weights[state_index(assembled)]

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps({"format": FORMAT, "version": 1, "pseudo": self.pseudo,
                                          "counts": self.counts.tolist()}), encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> TaskPrior:
        """Raises ConfigError (one line) for a missing, malformed or out-of-version file."""
        data = read_model(path, "task prior", FORMAT, "hit_sim.intention.prior.TaskPrior.save")
        try:
            return cls(np.asarray(data.get("counts"), dtype=float), float(data.get("pseudo", DIRICHLET)))
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"task prior {path}: malformed ({' '.join(str(exc).split())[:200]}; expected counts "
                              f"({N_STATES}, {N_GOALS}, {N_GOALS}) and a positive pseudo-count)") from None


def read_model(path: str | Path, what: str, fmt: str, writer: str, version: int = 1) -> Mapping[str, Any]:
    """The JSON mapping of a learned model's file, checked for its ``format`` and ``version``.

    Raises:
        ConfigError: one line naming ``what`` and ``path``: unreadable, not JSON, another format or
            another version.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{what} {path}: cannot read it ({exc}; expected a JSON file that {writer} wrote)") from None
    if not isinstance(data, Mapping) or data.get("format") != fmt:
        raise ConfigError(f"{what} {path}: not a hit_sim {what} (expected format {fmt!r})")
    if data.get("version") != version:
        raise ConfigError(f"{what} {path}: version {data.get('version')!r} (expected {version})")
    return data


def latches(recording: Mapping[str, Any]) -> list[tuple[float, int]]:
    """(time [s], part) of each successful push of a recording (:mod:`hit_sim.study.recordings`)."""
    return [(float(pt), int(pp)) for pt, pp, ok in zip(recording["push_t"], recording["push_part"],
                                                       recording["push_success"], strict=True) if ok]


def assembled_at(latched: Sequence[tuple[float, int]], t: float) -> tuple[bool, ...]:
    """Which pairs are assembled at time ``t`` [s], from :func:`latches`."""
    done = [False] * C.NUM_PARTS
    for pt, pp in latched:
        if pt <= t:
            done[pp] = True
    return tuple(done)


def goal_changes(recording: Mapping[str, Any]) -> Iterable[tuple[int, int, int]]:
    """(state, from goal, to goal) for each change of the ground-truth low-level goal in one recording
    (ticks of failure recovery or no label are skipped; the state is the pairs assembled by then)."""
    gt = np.asarray(recording["gt_low"])
    t = np.asarray(recording["t"])
    latched = latches(recording)
    last = None
    for tick in range(len(gt)):
        g = int(gt[tick])
        if not 0 <= g < N_GOALS:
            continue
        if last is not None and g != last:
            yield state_index(assembled_at(latched, t[tick])), last, g
        last = g


def learn_prior(recordings: Iterable[Mapping[str, Any]], pseudo: float = DIRICHLET) -> TaskPrior:
    """Count the changes of goal of ``recordings`` (:func:`hit_sim.study.recordings.load`, the
    training split) into a :class:`TaskPrior`."""
    counts = np.zeros((N_STATES, N_GOALS, N_GOALS))
    for rec in recordings:
        for s, i, j in goal_changes(rec):
            counts[s, i, j] += 1
    return TaskPrior(counts, pseudo)


__all__ = ["DIRICHLET", "N_GOALS", "N_STATES", "TaskPrior", "assembled_at", "goal_changes", "latches", "learn_prior",
           "read_model", "state_index"]
