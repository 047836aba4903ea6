"""hit_sim.findings: Table I beside the paper and the findings' verdicts, on synthetic sweeps."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from hit_sim.findings import main
from hit_sim.study.findings import (
    FINDINGS,
    findings_markdown,
    sensitivity_markdown,
    study_table_markdown,
)


def _rows(hit_ct: float, coex_ct: float, spread: float, **setting: object) -> list[dict[str, object]]:
    """Five subjects x two seeds per system; HIT's completion time differs from coexistence's by a constant."""
    rows: list[dict[str, object]] = []
    for i, (subject, seed) in enumerate((s, k) for s in ("s1", "s2", "s3", "s4", "s5") for k in (0, 1)):
        jitter = spread * ((i * 7) % 5 - 2)  # shared by the pair: the person and the draws
        common = {"subject": subject, "seed": seed, "error": "", **setting}
        rows.append({**common, "system": "coexistence", "completion_time": coex_ct + jitter, "automated_path": 3.8,
                     "failures": 1 + (i % 2), "adjustments": 4, "termination": "gave_up"})
        rows.append({**common, "system": "cooperation", "completion_time": 35.0 + jitter + 0.1 * (i % 3),
                     "guided_path": 2.4, "human_force": 5.5 + 0.01 * i, "human_energy": 21.0, "failures": 0,
                     "termination": "completed"})
        rows.append({**common, "system": "hit", "completion_time": hit_ct + jitter + 0.1 * (i % 3),
                     "automated_path": 3.4 - 0.01 * i, "guided_path": 0.6 + 0.01 * i, "human_force": 0.5,
                     "human_energy": 5.7, "failures": 0, "termination": "completed",
                     "tracking_accuracy_low": 0.90, "majority_share_low": 0.35 + 0.01 * (i % 2),
                     "tracking_accuracy_high": 0.95, "majority_share_high": 0.80 + 0.01 * (i % 2),
                     "tracking_delay_low": 0.3 + 0.01 * (i % 2), "tracking_delay_high": 0.6})
    return rows


def test_verdicts_follow_the_paired_intervals() -> None:
    rows = _rows(hit_ct=97.0, coex_ct=104.0, spread=15.0)
    verdicts = {f.claim: f.check(rows) for f in FINDINGS}
    assert all(v.verdict == "yes" for v in verdicts.values()), verdicts
    # The pairs share a 15 s spread; the paired difference sees through it (-7 s, nearly constant).
    ct = verdicts["HIT finishes faster than the coexistence baseline"]
    assert ct.evidence.startswith("-6.9 s [") and ct.evidence.endswith(", 10 pairs")
    # The opposite direction, and a difference the pairs cannot resolve.
    slower = {f.claim: f.check(_rows(hit_ct=110.0, coex_ct=104.0, spread=15.0)) for f in FINDINGS}
    assert slower["HIT finishes faster than the coexistence baseline"].verdict == "no (opposite)"
    rows = _rows(hit_ct=104.0, coex_ct=104.0, spread=15.0)
    for r in rows:
        if r["system"] == "hit":
            r["completion_time"] += 3.0 if r["seed"] == 0 else -3.1
    tie = {f.claim: f.check(rows) for f in FINDINGS}
    assert tie["HIT finishes faster than the coexistence baseline"].verdict == "unresolved"


def test_study_table_marks_the_cells_within_two_std_of_the_paper() -> None:
    md = study_table_markdown(_rows(hit_ct=97.0, coex_ct=150.0, spread=1.0))
    lines = md.splitlines()
    coex = next(line for line in lines if line.startswith("| Coexistence Mode | simulated |"))
    assert "| 150.0 ± 1.5 ✗ |" in coex  # outside 104.2 ± 2 x 17.6
    assert "| 3.80 ± 0.00 ✓ |" in coex and "| 1.5 ± 0.5 |" in coex and coex.endswith("| 0 of 10 |")
    assert "|  | paper | 104.2 ± 17.6 | 3.80 ± 0.65 | N/A | N/A | N/A | 1.2 | 4.6 | – | – |" in lines
    hit = next(line for line in lines if line.startswith("| HIT System | simulated |"))
    assert "0.900 / 0.950" in hit and hit.endswith("| 10 of 10 |")


def test_sensitivity_table_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rows = _rows(97.0, 104.0, 15.0) + _rows(110.0, 104.0, 15.0, **{"control.push_goal_noise": 0.006})
    md = sensitivity_markdown(rows, ["control.push_goal_noise"])
    line = next(x for x in md.splitlines() if x.startswith("| HIT finishes faster than the coexistence"))
    assert line.endswith("| ✓ | ✗ |")
    assert "| defaults | 104.0 |" in md and "| control.push_goal_noise=0.006 | 104.0 |" in md
    # The command line reads results.csv (and sweep.json for the swept keys).
    columns = sorted({k for r in rows for k in r})
    with (tmp_path / "results.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, columns)
        writer.writeheader()
        writer.writerows(rows)
    assert main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| Coexistence Mode | simulated |" in out and findings_markdown(rows).splitlines()[0] in out
    (tmp_path / "sweep.json").write_text(json.dumps({"trials": [
        {"overrides": {"system": "hit", "seed": 0}}, {"overrides": {"control.push_goal_noise": 0.006}}]}))
    assert main([str(tmp_path)]) == 0
    assert capsys.readouterr().out == sensitivity_markdown(
        [{**r, "control.push_goal_noise": str(r.get("control.push_goal_noise", ""))} for r in rows],
        ["control.push_goal_noise"])
    assert main([str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err.startswith("hit_sim: error: ")
