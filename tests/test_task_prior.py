"""The learned, time-varying task prior (hit_sim.intention.prior) and the MIF's generalised Eq. 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hit_sim.errors import ConfigError
from hit_sim.intention._kernels import mutate_into, mutate_weighted_into
from hit_sim.intention.prior import N_GOALS, TaskPrior, goal_changes, learn_prior, state_index
from hit_sim.scenario import load_scenario
from hit_sim.trial import run_trial

DATA = Path(__file__).resolve().parent / "data"
PREP = 4


def _synthetic(order: tuple[int, ...], ticks_per_goal: int = 10) -> dict[str, np.ndarray]:
    """A recording of a person who fetches each part from the preparation area in ``order`` (0-based)
    and whose part the robot pushes home before the next fetch."""
    goals, push_t = [PREP], []
    for part in order:
        goals += [part, PREP]
    gt = np.repeat(goals, ticks_per_goal)
    t = np.arange(len(gt)) / 30.0
    for k in range(len(order)):  # latched while the person is back at the preparation area
        push_t.append(t[(2 * k + 2) * ticks_per_goal + 2])
    return {"gt_low": gt, "t": t, "push_t": np.array(push_t), "push_part": np.array(order),
            "push_success": np.ones(len(order), bool)}


def test_the_generalised_transition_with_equal_weights_is_eq_2_exactly() -> None:
    rng = np.random.default_rng(0)
    for p in (0.03, 0.2, 1.0):
        intent = rng.integers(0, 5, 20000)
        u = rng.random(20000)
        a, b = np.empty_like(intent), np.empty_like(intent)
        mutate_into(intent, u, p, 5, a)
        mutate_weighted_into(intent, u, p, np.ones((5, 5)), b)
        assert np.array_equal(a, b)


def test_a_weighted_mutation_goes_where_its_weights_say() -> None:
    rng = np.random.default_rng(1)
    w = np.array([[0, 1, 2, 3, 4]] * 5, float)
    intent = np.zeros(200000, np.int64)
    out = np.empty_like(intent)
    mutate_weighted_into(intent, rng.random(intent.size), 0.5, w, out)
    moved = out[out != 0]
    assert abs(moved.size / intent.size - 0.5) < 0.01
    share = np.bincount(moved, minlength=5)[1:] / moved.size
    assert np.allclose(share, np.array([1, 2, 3, 4]) / 10, atol=0.01)


def test_the_learned_prior_recovers_a_known_habit() -> None:
    """From recordings of a person who always goes 1, 2, 3, 4 (fetching each from the preparation
    area), the prior sends the tracker from the preparation area to the next part in that order,
    given the pairs assembled, and from a part back to the preparation area."""
    prior = learn_prior([_synthetic((0, 1, 2, 3))] * 20)
    for done in range(4):
        state = tuple(i < done for i in range(4))
        w = prior.weights(state)
        assert int(np.argmax(w[PREP])) == done and w[PREP, done] > 0.8, (done, w[PREP])
        assert np.allclose(w.sum(axis=1), 1.0) and np.all(np.diag(w) == 0.0)
    assert int(np.argmax(prior.weights((False,) * 4)[0])) == PREP
    assert list(goal_changes(_synthetic((2, 0, 1, 3))))[:2] == [(0, PREP, 2), (0, 2, PREP)]
    assert state_index((True, False, True, False)) == 5


def test_a_prior_saves_loads_and_is_refused_when_malformed(tmp_path: Path) -> None:
    prior = learn_prior([_synthetic((3, 2, 1, 0))])
    path = tmp_path / "p.json"
    prior.save(path)
    again = TaskPrior.load(path)
    assert np.array_equal(again.counts, prior.counts) and again.pseudo == prior.pseudo
    (tmp_path / "bad.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ConfigError, match=r"not a hit_sim task prior"):
        TaskPrior.load(tmp_path / "bad.json")
    with pytest.raises(ConfigError, match=r"^--set: tracking.low.transition: task prior "
                                          r".*nope.json: cannot read it \(.*; expected a JSON file"):
        load_scenario("hit", {"tracking.low.transition": str(tmp_path / "nope.json")})
    with pytest.raises(ConfigError, match=r"counts must be \(16, 5, 5\)"):
        TaskPrior(np.zeros((2, N_GOALS, N_GOALS)))


def test_a_trial_tracks_with_the_learned_prior() -> None:
    """A HIT trial with a task prior runs to its end, and its low-level posterior is not the uniform
    transition's (the default trial is unchanged: tests/test_fingerprints.py)."""
    base = {"time_limit": 20.0, "seed": 0, "human.order_model": "habit"}
    uniform = run_trial(load_scenario("hit", base))
    learned = run_trial(load_scenario("hit", {**base, "tracking.low.transition": str(DATA / "task_prior.json")}))
    assert learned.metrics["ticks"] == uniform.metrics["ticks"]
    assert not np.array_equal(learned.trace["p_low"], uniform.trace["p_low"])
