"""The study beside the paper: Table I side by side, and which of the paper's findings hold.

It reads a sweep's ``results.csv`` (the command: ``python -m hit_sim.findings RUN_DIR``) (the ablation,
``scenarios/ablation.yaml``) and prints, in Markdown:

- the study table: every Table I cell simulated (mean ± std) beside the paper's, marked by
  whether it lies within the paper's mean ± 2 std (the paper gives a std for every cell but
  the failures), plus the adjustments and tracking accuracies the paper reports in its text;
- the findings table: each finding the paper states in §V, the simulated evidence (a paired
  difference with its 95 % interval, trials paired by subject and seed) and a verdict that
  follows from the interval alone: ``yes`` where it lies wholly on the paper's side of 0,
  ``no (opposite)`` where it lies wholly on the other side, ``unresolved`` where it holds 0.

A sweep that varies other keys besides system, subject and seed (``scenarios/sensitivity.yaml``)
gets the verdicts per setting, and the headline numbers per setting. The verdicts are
computed, not written; why a finding is not reproduced is for the README to say.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hit_sim.errors import ConfigError
from hit_sim.study.results import (
    SUMMARY_METRICS,
    SYSTEM_LABELS,
    MetricStats,
    SystemSummary,
    group_rows,
    mean_std,
    metric_value,
    paired_differences,
    summarize,
)

__all__ = ["FINDINGS", "PAPER_TABLE_I", "Finding", "Verdict", "findings_markdown", "read_rows",
           "sensitivity_markdown", "setting_keys", "study_table_markdown"]

# The paper's Table I: (mean, std) per system and metric; None where N/A; the failures have no std.
PAPER_TABLE_I: dict[str, dict[str, tuple[float, float | None] | None]] = {
    "coexistence": {"completion_time": (104.2, 17.6), "automated_path": (3.80, 0.65), "guided_path": None,
                    "human_force": None, "human_energy": None, "failures": (1.2, None)},
    "cooperation": {"completion_time": (35.2, 3.4), "automated_path": None, "guided_path": (2.36, 0.17),
                    "human_force": (5.51, 0.39), "human_energy": (21.04, 2.52), "failures": (0.0, None)},
    "hit": {"completion_time": (97.2, 15.5), "automated_path": (3.40, 0.51), "guided_path": (0.65, 0.37),
            "human_force": (0.48, 0.24), "human_energy": (5.71, 3.30), "failures": (0.0, None)},
}
PAPER_ADJUSTMENTS = {"coexistence": 4.6}  # paper §V: "in average 4.6 times of adjustments in one trial"
PAPER_ACCURACY = (0.904, 0.945)  # paper Fig. 6: frame-wise low / high accuracy of one HIT trial


@dataclass(frozen=True)
class Verdict:
    """What the simulated study says about one finding: ``yes``, ``no (opposite)``, ``unresolved`` or ``N/A``."""

    verdict: str
    evidence: str


def _interval_verdict(stats: MetricStats | None, sign: int, decimals: int, unit: str,
                      noun: str = "pairs") -> Verdict:
    """``sign`` -1: the paper says the difference is negative; +1 positive."""
    if stats is None or stats.interval is None:
        return Verdict("N/A", f"no {noun}")
    lo, hi = stats.interval
    text = f"{stats.mean:+.{decimals}f}{unit} [{lo:+.{decimals}f}, {hi:+.{decimals}f}], {stats.n} {noun}"
    if (sign < 0 and hi < 0) or (sign > 0 and lo > 0):
        return Verdict("yes", text)
    if (sign < 0 and lo > 0) or (sign > 0 and hi < 0):
        return Verdict("no (opposite)", text)
    return Verdict("unresolved", text)


def _mean(summary: Sequence[SystemSummary], system: str, key: str) -> float | None:
    for row in summary:
        if row.system == system and row.stats.get(key) is not None:
            return row.stats[key].mean
    return None


def _paired(rows: Sequence[Mapping[str, Any]], system: str, baseline: str, key: str) -> MetricStats | None:
    for d in paired_differences(rows, comparisons=((system, baseline),), metrics=(key,)):
        return d.stats[key]
    return None


def _within(rows: Sequence[Mapping[str, Any]], system: str, a: str, b: str) -> MetricStats | None:
    """``a`` − ``b`` within each clean trial of ``system`` (both non-null)."""
    diffs = [va - vb for r in rows if str(r.get("system")) == system and not r.get("error")
             if (va := metric_value(r, a)) is not None and (vb := metric_value(r, b)) is not None]
    return mean_std(diffs) if diffs else None


@dataclass(frozen=True)
class Finding:
    """One of the paper's findings (§V, Table I): what it says, the paper's numbers, and the test."""

    claim: str
    paper: str
    check: Callable[[Sequence[Mapping[str, Any]]], Verdict]


def _diff_check(system: str, baseline: str, key: str, sign: int, decimals: int, unit: str):  # noqa: ANN202
    return lambda rows: _interval_verdict(_paired(rows, system, baseline, key), sign, decimals, unit)


def _coexistence_adjusts_and_fails(rows: Sequence[Mapping[str, Any]]) -> Verdict:
    summary = summarize(rows)
    row = next((r for r in summary if r.system == "coexistence"), None)
    if row is None or row.stats.get("failures") is None:
        return Verdict("N/A", "no coexistence trials")
    fail, adj = row.stats["failures"], row.stats.get("adjustments")
    text = f"failures {fail.mean:.2f}"
    if fail.interval is not None:
        text += f" [{fail.interval[0]:.2f}, {fail.interval[1]:.2f}]"
    if adj is not None:
        text += f", adjustments {adj.mean:.1f}"
    ok = fail.interval is not None and fail.interval[0] > 0 and adj is not None and adj.mean > 0
    return Verdict("yes" if ok else ("unresolved" if fail.mean > 0 else "no"), text)


def _accuracy_check(rows: Sequence[Mapping[str, Any]]) -> Verdict:
    summary = summarize(rows)
    hit = next((r for r in summary if r.system == "hit"), None)
    if hit is None or hit.stats.get("tracking_accuracy_low") is None:
        return Verdict("N/A", "no HIT trials with tracking metrics")
    parts, ok = [], True
    for level, paper in zip(("low", "high"), PAPER_ACCURACY, strict=True):
        acc, gain = hit.stats[f"tracking_accuracy_{level}"], hit.stats.get(f"tracking_gain_{level}")
        base = hit.stats.get(f"majority_share_{level}")
        parts.append(f"{level} {acc.mean:.3f}" + (f" (baseline {base.mean:.3f})" if base is not None else ""))
        above = gain is not None and gain.interval is not None and gain.interval[0] > 0
        ok = ok and acc.mean >= paper - 0.05 and above
    return Verdict("yes" if ok else "no", ", ".join(parts))


# Each finding the paper states (§V and Table I), in the order of its text.
FINDINGS: tuple[Finding, ...] = (
    Finding("the coexistence baseline needs the human's adjustments and still leaves failures",
            "4.6 adjustments, 1.2 failures per trial", _coexistence_adjusts_and_fails),
    Finding("HIT leaves fewer failures than the coexistence baseline", "0.0 against 1.2",
            _diff_check("hit", "coexistence", "failures", -1, 2, "")),
    Finding("the cooperation baseline finishes fastest: faster than HIT", "35.2 s against 97.2 s",
            _diff_check("cooperation", "hit", "completion_time", -1, 1, " s")),
    Finding("the cooperation baseline finishes faster than the coexistence baseline", "35.2 s against 104.2 s",
            _diff_check("cooperation", "coexistence", "completion_time", -1, 1, " s")),
    Finding("HIT's guided path is shorter than cooperation's", "0.65 m against 2.36 m",
            _diff_check("hit", "cooperation", "guided_path", -1, 2, " m")),
    Finding("HIT's human force is far below cooperation's", "0.48 N against 5.51 N",
            _diff_check("hit", "cooperation", "human_force", -1, 2, " N")),
    Finding("HIT's human energy is far below cooperation's", "5.71 J against 21.04 J",
            _diff_check("hit", "cooperation", "human_energy", -1, 2, " J")),
    Finding("HIT's automated path is shorter than coexistence's", "3.40 m against 3.80 m",
            _diff_check("hit", "coexistence", "automated_path", -1, 2, " m")),
    Finding("HIT's total path (automated + guided) is longer than coexistence's", "4.05 m against 3.80 m",
            _diff_check("hit", "coexistence", "total_path", +1, 2, " m")),
    Finding("HIT finishes faster than the coexistence baseline", "97.2 s against 104.2 s",
            _diff_check("hit", "coexistence", "completion_time", -1, 1, " s")),
    Finding("the low-level tracker follows a change faster than the high-level one (HIT trials)",
            "stated in §V, no number",
            lambda rows: _interval_verdict(_within(rows, "hit", "tracking_delay_low", "tracking_delay_high"),
                                           -1, 2, " s", "trials")),
    Finding("HIT's frame-wise tracking accuracy is about the paper's and above the majority baseline",
            "0.904 / 0.945 (one trial)", _accuracy_check),
)


def _sim_cell(stats: MetricStats | None, paper: tuple[float, float | None] | None, decimals: int) -> str:
    if stats is None:
        return "N/A"
    text = f"{stats.mean:.{decimals}f}" + (f" ± {stats.std:.{decimals}f}" if stats.n > 1 else "")
    if paper is not None and paper[1] is not None:
        mean, std = paper
        text += " ✓" if abs(stats.mean - mean) <= 2.0 * std else " ✗"
    return text


def _paper_cell(paper: tuple[float, float | None] | None, decimals: int) -> str:
    if paper is None:
        return "N/A"
    mean, std = paper
    return f"{mean:.{decimals}f}" + (f" ± {std:.{decimals}f}" if std is not None else "")


def study_table_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """Table I simulated beside the paper's (✓: the simulated mean within the paper's mean ± 2 std)."""
    summary = summarize(rows)
    head = ["System", "", *(t for _, t, _ in SUMMARY_METRICS), "Adjustments", "Tracking accuracy low / high",
            "Completed"]
    lines = ["| " + " | ".join(head) + " |", "|---|---|" + "|".join([":---:"] * (len(head) - 2)) + "|"]
    for row in summary:
        paper = PAPER_TABLE_I.get(row.system, {})
        st = row.stats
        adj = st.get("adjustments")
        low, high = st.get("tracking_accuracy_low"), st.get("tracking_accuracy_high")
        acc = f"{low.mean:.3f} / {high.mean:.3f}" if low is not None and high is not None else "N/A"
        clean = row.trials - row.errors
        sim = [row.label, "simulated", *(_sim_cell(st.get(k), paper.get(k), d) for k, _, d in SUMMARY_METRICS),
               f"{adj.mean:.1f}" if adj is not None else "N/A", acc,
               f"{row.terminations.get('completed', 0)} of {clean}"]
        lines.append("| " + " | ".join(sim) + " |")
        if paper:
            adj_p = PAPER_ADJUSTMENTS.get(row.system)
            acc_p = f"{PAPER_ACCURACY[0]:.3f} / {PAPER_ACCURACY[1]:.3f} (one trial)" if row.system == "hit" else "–"
            ref = ["", "paper", *(_paper_cell(paper.get(k), d) for k, _, d in SUMMARY_METRICS),
                   f"{adj_p:.1f}" if adj_p is not None else "–", acc_p, "–"]
            lines.append("| " + " | ".join(ref) + " |")
    lines += ["", "Simulated: mean ± sample std over the clean trials of each system; ✓ / ✗: the simulated "
              "mean lies within / outside the paper's mean ± 2 std (the paper gives no std of the failures)."]
    return "\n".join(lines) + "\n"


def findings_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The paper's findings, the simulated evidence and the verdict each."""
    lines = ["| finding | paper | simulated (difference [95 % interval]) | reproduced? |", "|---|---|---|---|"]
    for f in FINDINGS:
        v = f.check(rows)
        lines.append(f"| {f.claim} | {f.paper} | {v.evidence} | {v.verdict} |")
    lines += ["", "Differences are between systems over the pairs of trials that share subject and seed (the "
              "same person and draws), with paired 95 % t-intervals; the verdict is yes where the interval "
              "lies on the paper's side of 0, no (opposite) where it lies on the other, unresolved where it "
              "holds 0."]
    return "\n".join(lines) + "\n"


_MARK = {"yes": "✓", "no (opposite)": "✗", "no": "✗", "unresolved": "~", "N/A": "–"}
_HEADLINES: tuple[tuple[str, str, int], ...] = (
    ("coexistence", "completion_time", 1), ("cooperation", "completion_time", 1), ("hit", "completion_time", 1),
    ("coexistence", "failures", 2), ("coexistence", "adjustments", 1), ("hit", "human_force", 2),
    ("cooperation", "human_force", 2),
)


def sensitivity_markdown(rows: Sequence[Mapping[str, Any]], setting_keys: Sequence[str]) -> str:
    """Per setting of ``setting_keys``: the headline numbers, and each finding's verdict."""
    groups = group_rows(rows, setting_keys)
    names = [name for name, _ in groups]
    head = ["setting", *(f"{SYSTEM_LABELS[s].split()[0]} {k.replace('_', ' ')}" for s, k, _ in _HEADLINES),
            "HIT − coexistence completion time"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "|".join([":---:"] * (len(head) - 1)) + "|"]
    for name, group in groups:
        summary = summarize(group)
        cells = [name]
        for system, key, d in _HEADLINES:
            m = _mean(summary, system, key)
            cells.append("N/A" if m is None else f"{m:.{d}f}")
        diff = _paired(group, "hit", "coexistence", "completion_time")
        cells.append("N/A" if diff is None or diff.interval is None else
                     f"{diff.mean:+.1f} [{diff.interval[0]:+.1f}, {diff.interval[1]:+.1f}]")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Means over each setting's clean trials; the difference is paired by subject and seed, "
              "[95 % interval].", ""]
    lines += ["| finding | " + " | ".join(names) + " |", "|---|" + "|".join([":---:"] * len(names)) + "|"]
    for f in FINDINGS:
        marks = [_MARK.get(f.check(group).verdict, "?") for _, group in groups]
        lines.append(f"| {f.claim} | " + " | ".join(marks) + " |")
    lines += ["", "✓ reproduced (the interval on the paper's side of 0), ✗ not (or the opposite), "
              "~ unresolved (the interval holds 0), – not measurable."]
    return "\n".join(lines) + "\n"


# A sweep's results.csv is read no further than this (150 trials write about 150 kB).
MAX_RESULTS_BYTES = 200_000_000


def read_rows(folder: Path) -> list[dict[str, Any]]:
    """The rows of a sweep's ``results.csv`` in ``folder``.

    Raises:
        ConfigError: the file is unreadable, not UTF-8 CSV, larger than ``MAX_RESULTS_BYTES``, or
            lacks the columns a sweep writes (``system`` and the Table I metrics), or a metric
            cell is neither empty nor a number (one line each).
    """
    path = folder / "results.csv"
    from hit_sim.scenario import read_limited

    try:
        raw = read_limited(path, MAX_RESULTS_BYTES, "a sweep's results.csv")
        rows = list(csv.DictReader(io.StringIO(raw.decode("utf-8"), newline="")))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(f"{path}: cannot read ({type(exc).__name__}: {exc}; expected a sweep's results.csv)") from None
    if not rows:
        raise ConfigError(f"{path}: no trials (got the header only; expected a row per finished trial)")
    needed = ["system", *(k for k, _, _ in SUMMARY_METRICS)]
    columns = set(rows[0]) if rows else set()
    missing = [k for k in needed if k not in columns]
    if missing:
        raise ConfigError(f"{path}: not a sweep's results (got {len(rows)} rows without the columns "
                          f"{', '.join(missing)}; expected the columns a sweep writes)")
    for n, row in enumerate(rows, start=2):
        for k in needed[1:]:
            cell = row.get(k) or ""
            try:
                if cell:
                    float(cell)
            except ValueError:
                raise ConfigError(f"{path}: line {n}: {k} = {cell[:40]!r} (expected a number or an empty cell)") from None
    return rows


def setting_keys(folder: Path) -> list[str]:
    """The keys a sweep varied besides system, subject and seed (from its ``sweep.json``)."""
    path = folder / "sweep.json"
    if not path.is_file():
        return []
    try:
        sweep = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot read ({type(exc).__name__}; expected a sweep's sweep.json)") from None
    trials = sweep.get("trials", []) if isinstance(sweep, dict) else None
    if not isinstance(trials, list) or not all(isinstance(t, dict) and isinstance(t.get("overrides", {}), dict)
                                               for t in trials):
        raise ConfigError(f"{path}: not a sweep's sweep.json (expected an object whose trials each have an "
                          "overrides mapping)")
    keys: list[str] = []
    for trial in trials:
        keys += [k for k in trial.get("overrides", {}) if k not in keys and k not in ("system", "human.subject", "seed")]
    return keys
