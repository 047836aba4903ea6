"""hit_sim.study.results: the study statistics, exactly on small synthetic sweeps."""

from __future__ import annotations

import math

import pytest

from hit_sim.study.results import (
    group_rows,
    mean_std,
    paired_differences,
    study_markdown,
    summarize,
    t_quantile,
)

T975_DOF3 = 3.182446305284263  # Student's t, 0.975 quantile, 3 degrees of freedom (tables)
T975_DOF9 = 2.262157162798205


def _row(system: str, subject: str, seed: int, ct: float, **more: object) -> dict[str, object]:
    row: dict[str, object] = {"system": system, "subject": subject, "seed": seed, "completion_time": ct,
                              "failures": 0, "error": None, "termination": "completed"}
    row.update(more)
    return row


def test_t_interval_of_the_mean() -> None:
    assert t_quantile(3) == pytest.approx(T975_DOF3, rel=1e-12)
    assert t_quantile(9) == pytest.approx(T975_DOF9, rel=1e-12)
    s = mean_std([1.0, 2.0, 3.0, 4.0])
    std = math.sqrt(5.0 / 3.0)
    assert (s.mean, s.n) == (2.5, 4) and s.std == pytest.approx(std, rel=1e-12)
    assert s.half_width == pytest.approx(T975_DOF3 * std / 2.0, rel=1e-12)
    assert s.interval == pytest.approx((2.5 - s.half_width, 2.5 + s.half_width))
    one = mean_std([7.0])
    assert (one.mean, one.std, one.n, one.half_width, one.interval) == (7.0, 0.0, 1, None, None)


def test_paired_differences_pair_by_subject_and_seed() -> None:
    hit = [10.0, 12.0, 14.0, 20.0]
    coex = [15.0, 15.0, 20.0, 21.0]
    keys = [("s1", 0), ("s1", 1), ("s2", 0), ("s2", 1)]
    rows = [_row("coexistence", s, seed, c) for (s, seed), c in zip(keys, coex, strict=True)]
    # The HIT rows arrive in another order: pairing is by (subject, seed), not by position.
    rows += [_row("hit", s, seed, h, guided_path=1.0) for (s, seed), h in reversed(list(zip(keys, hit, strict=True)))]
    rows.append(_row("cooperation", "s9", 0, 30.0))  # no HIT trial shares its subject: no pair
    (d_coex, d_coop) = paired_differences(rows)
    assert (d_coex.system, d_coex.baseline, d_coex.pairs) == ("hit", "coexistence", 4)
    ct = d_coex.stats["completion_time"]
    diffs = [-5.0, -3.0, -6.0, -1.0]
    std = math.sqrt(sum((d + 3.75) ** 2 for d in diffs) / 3.0)
    assert ct.mean == pytest.approx(-3.75) and ct.std == pytest.approx(std, rel=1e-12)
    assert ct.half_width == pytest.approx(T975_DOF3 * std / 2.0, rel=1e-12)
    # The unpaired spread would be far wider: the pairing removes the between-pair variation.
    assert ct.half_width < 0.5 * (mean_std(hit).half_width + mean_std(coex).half_width)
    assert d_coex.stats["failures"].mean == 0.0
    assert d_coex.stats["guided_path"] is None  # coexistence has none
    assert d_coop.pairs == 0 and d_coop.stats["completion_time"] is None

    # A trial with an error leaves its pair out; a key held twice pairs nothing.
    rows[5]["error"] = "RuntimeError: boom"  # hit (s2, 0)
    rows.append(_row("coexistence", "s1", 0, 99.0))
    d = paired_differences(rows)[0]
    assert d.pairs == 2  # (s1, 1) and (s2, 1)
    assert d.stats["completion_time"].mean == pytest.approx((-3.0 - 1.0) / 2)


def test_summary_counts_and_tracking_baseline() -> None:
    rows = [_row("hit", "s1", i, 50.0 + i, tracking_accuracy_high=0.9 + 0.01 * i, majority_share_high=0.8,
                 tracking_delay_high=0.2 * (i + 1)) for i in range(3)]
    rows.append(_row("hit", "s2", 0, 80.0, termination="gave_up", failures=1))
    (hit,) = summarize(rows)
    assert hit.terminations == {"completed": 3, "gave_up": 1}
    assert hit.stats["tracking_gain_high"].mean == pytest.approx(0.11)
    assert hit.stats["tracking_delay_high"].mean == pytest.approx(0.4)
    assert hit.stats["tracking_accuracy_low"] is None
    md = study_markdown(rows, title="t")
    assert "- HIT System: 4 trials (3 completed, 1 gave up)" in md
    assert "| HIT System | low | N/A | N/A | N/A | N/A | N/A |" in md
    assert "| HIT System | high | 0.910 ± 0.010 | 0.800 ± 0.000 | 0.110 [0.085, 0.135] | 0.40 ± 0.20 | N/A |" in md
    assert "## Paired differences" not in md  # one system: nothing to pair


def test_groups_by_setting() -> None:
    rows = [_row("hit", "s1", 0, 1.0), _row("hit", "s1", 0, 2.0, **{"control.push_goal_noise": 0.002}),
            _row("coexistence", "s1", 0, 3.0), _row("coexistence", "s1", 0, 5.0, **{"control.push_goal_noise": 0.002})]
    groups = group_rows(rows, ["control.push_goal_noise"])
    assert [(name, len(g)) for name, g in groups] == [("defaults", 2), ("control.push_goal_noise=0.002", 2)]
    assert group_rows(rows, [])[0][0] == "all"
    md = study_markdown(rows, title="t", setting_keys=["control.push_goal_noise"])
    assert "## control.push_goal_noise=0.002" in md and "### Paired differences" in md
    # Within a setting the systems pair: HIT − coexistence is -2.0 in the defaults and -3.0 in the other.
    assert "| HIT System − Coexistence Mode | 1 | -2.0 |" in md
    assert "| HIT System − Coexistence Mode | 1 | -3.0 |" in md


def test_empty_samples_are_value_errors_naming_the_value() -> None:
    with pytest.raises(ValueError, match=r"^mean_std needs at least one value, got \[\]$"):
        mean_std([])
    with pytest.raises(ValueError, match=r"^t_quantile needs dof >= 1, got 0$"):
        t_quantile(0)
