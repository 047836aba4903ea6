"""People with habits (human.order_model habit: a Plackett-Luce task-order habit) and the generated
population beside the five profiles."""

from __future__ import annotations

import itertools
import math
from collections import Counter
from dataclasses import fields, replace

import numpy as np
import pytest
from scipy.stats import chi2

from hit_sim.errors import ConfigError
from hit_sim.human.population import parse, person, population, population_names
from hit_sim.human.subjects import (
    SUBJECTS,
    SubjectProfile,
    draw_task_sequence,
    get_subject,
    order_probability,
    sample_trial_subject,
)
from hit_sim.scenario import load_scenario
from hit_sim.world import build_world

ORDERS = list(itertools.permutations((1, 2, 3, 4)))


def _chi_square(counts: Counter, expected: dict[tuple[int, ...], float], n: int) -> tuple[float, int]:
    """Pearson's statistic and degrees of freedom, the orders expected fewer than 5 times pooled."""
    big = [o for o in ORDERS if n * expected[o] >= 5]
    small = [o for o in ORDERS if n * expected[o] < 5]
    cells = [(counts[o], n * expected[o]) for o in big]
    if small:
        cells.append((sum(counts[o] for o in small), n * sum(expected[o] for o in small)))
    return sum((c - e) ** 2 / e for c, e in cells), len(cells) - 1


@pytest.mark.parametrize("subject", ["s1", "s3", "s5"])
def test_habit_orders_follow_their_plackett_luce_weights(subject: str) -> None:
    """6000 orders drawn under a subject's habit: their frequencies pass Pearson's chi-square test
    against the Plackett-Luce probabilities at the 0.1 % level; the probabilities add up to 1."""
    profile = SUBJECTS[subject]
    expected = {o: order_probability(o, profile) for o in ORDERS}
    assert math.isclose(sum(expected.values()), 1.0, rel_tol=1e-12)
    rng = np.random.default_rng(11)
    n = 6000
    counts = Counter(draw_task_sequence(rng, profile, "habit") for _ in range(n))
    stat, dof = _chi_square(counts, expected, n)
    assert stat < chi2.ppf(0.999, dof), (stat, dof)
    # ... and the habit shows: s1 (from part 1, consistency 2) starts with part 1 in 86 % of trials.
    if subject == "s1":
        first = sum(v for o, v in counts.items() if o[0] == 1) / n
        assert abs(first - 1 / (1 + math.exp(-2) + math.exp(-4) + math.exp(-6))) < 0.02


def test_no_habit_is_uniform_and_the_uniform_model_is_todays_draw() -> None:
    """Consistency 0 makes every order alike; the uniform model draws exactly the permutation it
    always drew (so the Table I study's trials are unchanged)."""
    flat = replace(SUBJECTS["s1"], order_consistency=0.0)
    assert all(math.isclose(order_probability(o, flat), 1 / 24) for o in ORDERS)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    for _ in range(50):
        assert draw_task_sequence(a, SUBJECTS["s1"], "uniform") == tuple(int(i) + 1 for i in b.permutation(4))
    with pytest.raises(ConfigError, match=r"^order model must be one of uniform, habit \(got 'sorted'\)$"):
        draw_task_sequence(a, SUBJECTS["s1"], "sorted")


def test_a_trial_variant_keeps_the_persons_habit() -> None:
    rng = np.random.default_rng(0)
    v = sample_trial_subject(SUBJECTS["s3"], 0.3, rng)
    assert (v.order_direction, v.order_consistency) == (-1.0, 1.5) and v.speed_factor != SUBJECTS["s3"].speed_factor
    varied = [f.name for f in fields(SubjectProfile) if f.name != "name" and not f.metadata.get("per_person")]
    # One standard normal a varied parameter, none for the habit: the stream as before the habit existed.
    rng2 = np.random.default_rng(0)
    zs = rng2.standard_normal(len(varied))
    assert v.speed_factor == pytest.approx(SUBJECTS["s3"].speed_factor * math.exp(0.3 * zs[0]))
    assert rng.random() == rng2.random()


def test_habit_trials_draw_the_order_from_the_subjects_habit() -> None:
    """In trials with order_model habit, s1 (from part 1) starts with part 1 far more often than the
    uniform model's one in four; a task_sequence the scenario names still stands."""
    firsts = [build_world(load_scenario("hit", {"seed": s, "human.order_model": "habit"})).task_sequence[0]
              for s in range(40)]
    assert sum(f == 1 for f in firsts) >= 25
    sc = load_scenario("hit", {"human.order_model": "habit", "human.task_sequence": [4, 3, 2, 1]})
    assert build_world(sc).task_sequence == (4, 3, 2, 1)


def test_the_population_is_made_from_its_names() -> None:
    """pop<seed>-<index> is the same person wherever it is named, within every parameter's range;
    the parameters' medians over many people are the five profiles' geometric means."""
    assert person(0, 17) == person(0, 17) == get_subject("pop0-017") != person(0, 18)
    assert person(1, 17) != person(0, 17) and parse("pop0-017") == (0, 17) and parse("pop-1") is None
    assert population_names(3, 3) == ("pop3-000", "pop3-001", "pop3-002")
    people = population(7, 400)
    for f in fields(SubjectProfile):
        if f.name == "name":
            continue
        values = np.array([getattr(p, f.name) for p in people])
        assert values.min() >= f.metadata["lo"] and values.max() <= f.metadata["hi"], f.name
    speeds = np.array([p.speed_factor for p in people])
    gmean = math.exp(np.mean(np.log([p.speed_factor for p in SUBJECTS.values()])))
    assert abs(np.median(speeds) / gmean - 1) < 0.03
    assert {p.order_direction for p in people} == {-1.0, 1.0}
    assert 0.0 <= min(p.order_consistency for p in people) and max(p.order_consistency for p in people) <= 3.0


def test_a_population_person_runs_a_trial_and_joins_a_pool() -> None:
    from hit_sim.env import HitEnv

    sc = load_scenario("hit", {"human.subject": "pop2-005", "human.order_model": "habit"})
    assert build_world(sc).subject.name == "pop2-005"
    env = HitEnv(overrides={"time_limit": 0.5}, subjects=population_names(2, 20), split="test")
    env.reset(seed=0)
    assert env.cell.scenario.human.subject in env.subjects and 0 < len(env.subjects) < 20
    with pytest.raises(ConfigError, match=r"unknown subject \(got .pop2-x.; expected one of s1, s2, s3, s4, s5, a generated person pop<seed>-<index>"):
        load_scenario("hit", {"human.subject": "pop2-x"})


def test_the_trackers_study_sweeps_hold_the_people_docs_results_names() -> None:
    """examples/trackers/: the 60 training-population people x 2 seeds, and the first 50 test people of
    population 0 x 2 seeds with habit and with uniform orders (docs/results.md)."""
    from pathlib import Path

    from hit_sim.human.population import person_split
    from hit_sim.study.sweep import expand, load_sweep

    folder = Path(__file__).resolve().parents[1] / "examples" / "trackers"
    first_test = [n for n in population_names(0, 300) if person_split(n) == "test"][:50]
    for name, people, order in (("pop", population_names(0, 60), "habit"), ("test100", first_test, "habit"),
                                ("uni100", first_test, "uniform")):
        trials = expand(load_sweep(folder / f"{name}.yaml"))
        assert sorted({t.scenario["human"]["subject"] for t in trials}) == sorted(people), name
        assert {t.scenario["seed"] for t in trials} == {0, 1} and len(trials) == 2 * len(people), name
        assert {t.scenario["human"]["order_model"] for t in trials} == {order}
        assert {t.scenario["system"] for t in trials} == {"hit"} and {t.scenario["time_limit"] for t in trials} == {120.0}
