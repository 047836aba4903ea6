"""Tests for hit_sim.human.subjects: profiles, registry, per-trial variation, sequences."""

from __future__ import annotations

from dataclasses import fields, replace
from itertools import permutations

import numpy as np
import pytest

from hit_sim.errors import ConfigError
from hit_sim.human.subjects import (
    SUBJECTS,
    SubjectProfile,
    draw_task_sequence,
    get_subject,
    sample_trial_subject,
)


def test_five_named_profiles_are_registered() -> None:
    assert sorted(SUBJECTS) == ["s1", "s2", "s3", "s4", "s5"]
    for name, profile in SUBJECTS.items():
        assert profile.name == name
        assert get_subject(name) is profile
        assert 5.0 <= profile.guide_force_limit <= 25.0
        assert profile.tremor_amplitude < 0.001


def test_profiles_span_a_spread() -> None:
    speeds = [p.speed_factor for p in SUBJECTS.values()]
    patience = [p.patience for p in SUBJECTS.values()]
    errors = [p.align_error_std for p in SUBJECTS.values()]
    assert max(speeds) / min(speeds) > 1.4
    assert max(patience) / min(patience) > 3.0
    assert max(errors) > 1.35 * sorted(errors)[-2]  # one clearly sloppier subject


def test_unknown_subject_lists_valid_names() -> None:
    with pytest.raises(ConfigError, match=r"unknown subject 's9'; valid subjects: s1, s2, s3, s4, s5"):
        get_subject("s9")


def test_profile_validation_names_the_bad_field() -> None:
    with pytest.raises(ConfigError, match=r"subject 's1': guide_force_limit = 40.0 is outside \[5.0, 25.0\]"):
        replace(SUBJECTS["s1"], guide_force_limit=40.0)
    with pytest.raises(ConfigError, match="hesitation_prob"):
        replace(SUBJECTS["s1"], hesitation_prob=float("nan"))
    with pytest.raises(ConfigError, match="non-empty string"):
        replace(SUBJECTS["s1"], name="")


def test_most_placements_fit_and_one_subject_is_sloppier() -> None:
    tolerance = 0.001  # [m] radial fit tolerance
    rng = np.random.default_rng(0)
    share = {}
    for name, profile in SUBJECTS.items():
        errs = np.array([profile.draw_alignment_error(rng) for _ in range(4000)])
        assert np.all(errs[:, 2] == 0.0)
        share[name] = float(np.mean(np.linalg.norm(errs, axis=1) < tolerance))
    for name in ("s1", "s2", "s3", "s4"):
        assert share[name] > 0.85, share
    assert 0.3 < share["s5"] < 0.75, share


def test_trial_variation_is_seeded_clipped_and_median_preserving() -> None:
    base = SUBJECTS["s2"]
    assert sample_trial_subject(base, 0.0, np.random.default_rng(1)) == base
    a = sample_trial_subject(base, 0.1, np.random.default_rng(1))
    b = sample_trial_subject(base, 0.1, np.random.default_rng(1))
    c = sample_trial_subject(base, 0.1, np.random.default_rng(2))
    assert a == b and a != c and a.name == "s2"
    rng = np.random.default_rng(3)
    draws = [sample_trial_subject(base, 0.5, rng) for _ in range(1000)]
    for f in fields(SubjectProfile):
        if f.name == "name":
            continue
        values = np.array([getattr(d, f.name) for d in draws])
        assert values.min() >= f.metadata["lo"] and values.max() <= f.metadata["hi"], f.name
    dwell = np.array([d.dwell_mean for d in draws])
    assert np.median(dwell) == pytest.approx(base.dwell_mean, rel=0.06)
    assert np.std(np.log(dwell)) == pytest.approx(0.5, rel=0.1)
    with pytest.raises(ConfigError, match="variation must be in"):
        sample_trial_subject(base, -0.1, rng)


def test_task_sequences_are_uniform_permutations() -> None:
    rng = np.random.default_rng(4)
    seqs = [draw_task_sequence(rng) for _ in range(2400)]
    assert all(sorted(s) == [1, 2, 3, 4] and all(type(i) is int for i in s) for s in seqs)
    counts = {p: seqs.count(p) for p in permutations((1, 2, 3, 4))}
    assert len(counts) == 24 and min(counts.values()) > 60 and max(counts.values()) < 140
    assert draw_task_sequence(np.random.default_rng(9)) == draw_task_sequence(np.random.default_rng(9))


def test_behaviour_draws_follow_the_profile() -> None:
    rng = np.random.default_rng(6)
    s3, s4 = SUBJECTS["s3"], SUBJECTS["s4"]
    dwell = np.array([s3.draw_dwell_time(rng) for _ in range(4000)])
    assert dwell.min() > 0.0
    assert dwell.mean() == pytest.approx(s3.dwell_mean, rel=0.05)
    assert dwell.std() == pytest.approx(s3.dwell_std, rel=0.1)
    hes = np.array([s3.draw_hesitation(rng) for _ in range(4000)])
    assert np.mean(hes > 0) == pytest.approx(s3.hesitation_prob, abs=0.03)
    com = np.mean([s4.draws_change_of_mind(rng) for _ in range(4000)])
    assert com == pytest.approx(s4.change_of_mind_prob, abs=0.03)
    final = np.array([0.08, 0.45, 0.78])
    dwell_seg = s4.plan_alignment(1.0, final + [0.006, -0.004, 0.0], final, rng, duration=2.0)
    assert dwell_seg.n_corrections == 3  # 1.5 per second for 2 s
    np.testing.assert_allclose(dwell_seg.position(3.5), final)


def test_profiles_are_in_the_subject_registry() -> None:
    from hit_sim.registry import SUBJECTS as REGISTRY

    for name in ("s1", "s2", "s3", "s4", "s5"):
        assert REGISTRY.get(name) is SUBJECTS[name]
    with pytest.raises(ConfigError, match="unknown subject 'bob'"):
        REGISTRY.get("bob")
