"""hit_sim.world: the study protocol (a trial's streams derive from (seed, subject)) and the world's parts."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hit_sim.config import HumanConfig, Scenario
from hit_sim.human.subjects import get_subject
from hit_sim.world import build_world, subject_key, trial_seed_sequence

REPO = Path(__file__).resolve().parents[1]
SYSTEMS = ("coexistence", "cooperation", "hit")
SUBJECTS = ("s1", "s2", "s3", "s4", "s5")


def _scenario(system: str = "hit", subject: str = "s1", seed: int = 0) -> Scenario:
    return Scenario(system=system, seed=seed, human=HumanConfig(subject=subject))


def _variation(world_subject: object, name: str) -> np.ndarray:
    """The per-trial log-normal factors of a world's subject, field by field (before clipping; the
    task-order habit is the person's and not varied)."""
    profile = get_subject(name)
    keys = [f.name for f in dataclasses.fields(profile)
            if f.name != "name" and not f.metadata.get("per_person") and getattr(profile, f.name) > 0]
    return np.array([getattr(world_subject, k) / getattr(profile, k) for k in keys])


def test_subject_key_is_pinned_and_stable_across_processes() -> None:
    # SHA-256 of the name, first 8 bytes little-endian: these values must never change, or every
    # published trial would change with them.
    assert subject_key("s1") == 9791369308001451240
    assert subject_key("s5") == 12138511953043428923
    assert trial_seed_sequence(0, "s1").entropy == [0, 9791369308001451240]
    np.testing.assert_array_equal(trial_seed_sequence(0, "s1").generate_state(2), [1988726364, 1362945281])
    # A different string hash salt in another interpreter gives the same key (Python's hash() would not).
    code = "from hit_sim.world import subject_key; print(subject_key('my_lab.subjects:FAST'))"
    env = {**os.environ, "PYTHONHASHSEED": "12345", "PYTHONPATH": str(REPO)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert int(out.stdout) == subject_key("my_lab.subjects:FAST")


@pytest.mark.parametrize(("seed", "subject"), [(0, "s1"), (7, "s4")])
def test_systems_meet_the_same_person_at_one_seed_and_subject(seed: int, subject: str) -> None:
    worlds = [build_world(_scenario(system, subject, seed)) for system in SYSTEMS]
    first = worlds[0]
    next_draws = [w.human.rng.random(3) for w in worlds]
    for w, draws in zip(worlds[1:], next_draws[1:], strict=True):
        assert w.subject == first.subject  # the same per-trial variant of the profile
        assert w.task_sequence == first.task_sequence
        np.testing.assert_array_equal(w.control_seed.generate_state(4), first.control_seed.generate_state(4))
        np.testing.assert_array_equal(w.human.tremor.phases_rad, first.human.tremor.phases_rad)
        # The human's stream stands at the same state after the world is built.
        np.testing.assert_array_equal(draws, next_draws[0])


def test_subjects_and_seeds_are_independent_draws() -> None:
    worlds = {(seed, s): build_world(_scenario("hit", s, seed)) for seed in range(4) for s in SUBJECTS}
    # At one seed the subjects' variations differ (the old protocol gave every subject of a seed the
    # same draws, so the factors were equal field by field).
    for seed in range(4):
        factors = [_variation(worlds[seed, s].subject, s) for s in SUBJECTS]
        for a in range(len(SUBJECTS)):
            for b in range(a + 1, len(SUBJECTS)):
                assert not np.allclose(factors[a], factors[b]), (seed, SUBJECTS[a], SUBJECTS[b])
    # One subject at two seeds differs too.
    assert not np.allclose(_variation(worlds[0, "s2"].subject, "s2"), _variation(worlds[1, "s2"].subject, "s2"))
    # Task orders are no longer shared by all the subjects of a seed.
    for seed in range(4):
        assert len({worlds[seed, s].task_sequence for s in SUBJECTS}) > 1, seed
    # The control streams (push-goal noise) differ between subjects and seeds.
    states = {k: tuple(w.control_seed.generate_state(2)) for k, w in worlds.items()}
    assert len(set(states.values())) == len(states)


def test_alignment_error_scale() -> None:
    base = build_world(_scenario("hit", "s5", 3))
    same = build_world(dataclasses.replace(_scenario("hit", "s5", 3),
                                           human=HumanConfig(subject="s5", align_error_scale=1.0)))
    assert same.subject == base.subject
    double = build_world(dataclasses.replace(_scenario("hit", "s5", 3),
                                             human=HumanConfig(subject="s5", align_error_scale=2.0)))
    assert double.subject.align_error_std == 2.0 * base.subject.align_error_std
    assert dataclasses.replace(double.subject, align_error_std=base.subject.align_error_std) == base.subject
    assert double.task_sequence == base.task_sequence  # the same person otherwise
    huge = build_world(dataclasses.replace(_scenario("hit", "s5", 3),
                                           human=HumanConfig(subject="s5", align_error_scale=10.0)))
    assert huge.subject.align_error_std == 0.003  # clipped to the profile field's range


def test_the_persons_guidance_defaults_to_the_systems_and_the_scenario_can_name_another() -> None:
    """``human.guidance``: null gives the system's (coexistence none, hit recovery, cooperation always),
    with the re-alignment budget that goes with it; a scenario may put any person beside any robot."""
    from hit_sim.config import HumanConfig

    hc = HumanConfig()
    for system, expected in (("coexistence", "none"), ("hit", "recovery"), ("cooperation", "always")):
        human = build_world(Scenario(system=system, seed=0)).human
        assert human.guidance == expected
        assert human.max_adjustments == (hc.max_adjustments if expected == "none" else hc.max_guided_adjustments)
    human = build_world(Scenario(system="coexistence", seed=0, human=HumanConfig(guidance="always"))).human
    assert human.guidance == "always" and human.max_adjustments == hc.max_guided_adjustments
    human = build_world(Scenario(system="cooperation", seed=0, human=HumanConfig(guidance="none"))).human
    assert human.guidance == "none" and human.max_adjustments == hc.max_adjustments
