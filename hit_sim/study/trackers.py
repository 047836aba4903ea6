"""The low-level trackers on one benchmark: held-out people's recordings, open loop.

:func:`benchmark` takes a recordings file (:mod:`hit_sim.study.recordings`), learns the task prior
(:mod:`hit_sim.intention.prior`) and the HMMs (:mod:`hit_sim.intention.hmm`) from its training
split, and replays every test recording through the two-level tracker with each low-level tracker
in it, as the cell feeds it (the tracked wrist and the failure-recovery goal's centre each tick the
wrist is tracked; the prior told the pairs assembled by then): the MIF with Eq. 2, the MIF with the
learned prior, the HMM learned from labels, the HMM refined by EM on the wrist alone, and the
nearest-goal baseline. Both levels' posteriors are scored against the ground truth as the study's
metrics score a trial: frame-wise accuracy, the delay after a change (the median per trial) and
the changes missed; then the mean over trials with its 95 % t-interval, and each tracker's paired
difference from the MIF.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from hit_sim.config import HighTrackerConfig, LowTrackerConfig, SceneConfig
from hit_sim.intention.hmm import learn_hmm, refine_em
from hit_sim.intention.prior import assembled_at, latches, learn_prior
from hit_sim.intention.two_level import LOW_LABELS, TwoLevelTracker
from hit_sim.study.metrics import tracking_delay

TRACKERS = ("mif", "mif_prior", "hmm", "hmm_em", "nearest")
EM_ITERATIONS = 5  # Baum-Welch iterations of hmm_em (chosen: the likelihood has levelled off by then)
METRICS = ("accuracy_low", "delay_low", "missed_low", "accuracy_high", "delay_high", "missed_high")


def _goals() -> tuple[np.ndarray, np.ndarray]:
    from hit_sim.cell.scene import Layout
    from hit_sim.world import tracker_goals

    return tracker_goals(Layout.from_config(SceneConfig()))


def replay(recording: Mapping[str, Any], tracker: Any, prior: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The two-level tracker's low (T, 6) and high (T, 2) posteriors at each tick of ``recording``,
    fed as the cell feeds it: the tracked wrist and the failure-recovery goal's centre (``grasp``)
    each tick the wrist is tracked (the prior told the pairs assembled by then); the posteriors as
    they stand on the other ticks."""
    w = np.asarray(recording["wrist_tracked"], float)
    grasp = np.asarray(recording["grasp"], float)
    t = np.asarray(recording["t"], float)
    latched = latches(recording)
    low, high = np.empty((len(t), len(LOW_LABELS))), np.empty((len(t), 2))
    for k in range(len(t)):
        if np.all(np.isfinite(w[k])):
            if prior:
                tracker.set_task_state(assembled_at(latched, t[k]))
            tracker.step(w[k], grasp[k])
        low[k], high[k] = tracker.low_posterior, tracker.high_posterior
    return low, high


def score(recording: Mapping[str, Any], low: np.ndarray, high: np.ndarray) -> dict[str, float]:
    """Accuracy, delay [s] (NaN where none) and changes missed at each level, as the study's metrics
    score a trial (:func:`hit_sim.study.metrics.tracking_metrics`)."""
    t = np.asarray(recording["t"])
    out: dict[str, float] = {}
    for level, p in (("low", low), ("high", high)):
        gt = np.asarray(recording[f"gt_{level}"])
        known = gt >= 0
        out[f"accuracy_{level}"] = float(np.mean(np.argmax(p[known], axis=1) == gt[known])) if known.any() else np.nan
        delay, missed = tracking_delay(t, gt, p)
        out[f"delay_{level}"] = np.nan if delay is None else float(delay)
        out[f"missed_{level}"] = float(missed)
    return out


def _settings(train: Sequence[Mapping[str, Any]], folder: Path, base: LowTrackerConfig) -> dict[str, LowTrackerConfig]:
    """Each tracker as the scenario's ``tracking.low`` section, its learned models saved in ``folder``."""
    from hit_sim.errors import ConfigError

    prior, hmm = learn_prior(train), learn_hmm(train)
    hmm_em = refine_em(hmm, train, EM_ITERATIONS)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        prior.save(folder / "task_prior.json")
        hmm.save(folder / "hmm.json")
        hmm_em.save(folder / "hmm_em.json")
    except OSError as exc:
        raise ConfigError(f"--save-models {folder}: cannot write the models there ({exc.strerror or exc}; expected a "
                          "folder, or a path where one can be made)") from None
    return {"mif": base, "mif_prior": replace(base, transition=str(folder / "task_prior.json")),
            "hmm": replace(base, kind="hmm", model=str(folder / "hmm.json")),
            "hmm_em": replace(base, kind="hmm", model=str(folder / "hmm_em.json")),
            "nearest": replace(base, kind="nearest")}


def _interval(x: np.ndarray) -> tuple[float, float, float]:
    """Mean and its 95 % t-interval over the finite entries."""
    x = x[np.isfinite(x)]
    if len(x) < 2:
        return float(np.mean(x)) if len(x) else float("nan"), float("nan"), float("nan")
    half = float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return float(x.mean()), float(x.mean() - half), float(x.mean() + half)


def benchmark(path: str | Path, low: LowTrackerConfig | None = None,
              learn_from: str | Path | None = None, save_models: str | Path | None = None) -> dict[str, Any]:
    """Every tracker on the test split of ``path``, learned from the train split of ``learn_from``
    (default ``path``; see the module docstring): per tracker and metric the mean and 95 % interval,
    and the paired difference from the MIF; the counts of recordings and people. ``save_models``: a
    folder to write the learned ``task_prior.json``, ``hmm.json`` and ``hmm_em.json`` into, for
    closed-loop trials (``tracking.low.transition``, ``tracking.low.kind: hmm`` with
    ``tracking.low.model``). ``low``: the MIF's parameters (the scenario's defaults)."""
    from hit_sim.errors import ConfigError
    from hit_sim.study.recordings import load

    low = low or LowTrackerConfig()
    source = path if learn_from is None else learn_from
    train, test = load(source, "train"), load(path, "test")
    if not train or not test:
        raise ConfigError(f"the benchmark needs train recordings (in {source}: {len(train)}) and test recordings (in "
                          f"{path}: {len(test)}) (expected a sweep over enough people, e.g. a generated population)")
    import tempfile

    from hit_sim.registry import LOW_TRACKERS

    goals, halfs = _goals()
    high = HighTrackerConfig()
    per: dict[str, dict[str, np.ndarray]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        settings = _settings(train, Path(save_models) if save_models is not None else Path(tmp), low)
        for name, cfg in settings.items():
            rows = []
            for i, rec in enumerate(test):
                tracker = TwoLevelTracker.from_config(cfg, high, goals, halfs, np.random.default_rng(i),
                                                      low_cls=LOW_TRACKERS.get(cfg.kind))
                rows.append(score(rec, *replay(rec, tracker, prior=cfg.transition != "uniform")))
            per[name] = {m: np.array([r[m] for r in rows]) for m in METRICS}
    report: dict[str, Any] = {"test_recordings": len(test), "train_recordings": len(train),
                              "test_people": len({r["subject"] for r in test}),
                              "train_people": len({r["subject"] for r in train}), "trackers": {}}
    for name in per:
        entry = {m: _interval(per[name][m]) for m in METRICS}
        if name != "mif":
            entry["vs_mif"] = {m: _interval(per[name][m] - per["mif"][m]) for m in METRICS}
        report["trackers"][name] = entry
    return report


def jsonable(report: Any) -> Any:
    """``report`` with NaN (a delay where no change was followed) as None, for strict JSON."""
    if isinstance(report, Mapping):
        return {k: jsonable(v) for k, v in report.items()}
    if isinstance(report, (list, tuple)):
        return [jsonable(v) for v in report]
    if isinstance(report, float) and not np.isfinite(report):
        return None
    return report


def format_report(report: Mapping[str, Any]) -> str:
    """The report as Markdown tables, one per level."""
    def value(x: float, fmt: str) -> str:
        """N/A where there is no value (a delay with no change), as the study's tables write it."""
        return f"{x:{fmt}}" if np.isfinite(x) else "N/A"

    def cell(v: Sequence[float], fmt: str) -> str:
        """Mean [95 % interval]; no interval where one recording cannot give one."""
        if not (np.isfinite(v[0]) and np.isfinite(v[1]) and np.isfinite(v[2])):
            return value(v[0], fmt)
        return f"{v[0]:{fmt}} [{v[1]:{fmt}}, {v[2]:{fmt}}]"

    def count(n: int, one: str, many: str) -> str:
        return f"{n} {one if n == 1 else many}"

    lines = [f"{count(report['test_recordings'], 'held-out recording', 'held-out recordings')} of "
             f"{count(report['test_people'], 'person', 'people')}; learned from "
             f"{count(report['train_recordings'], 'recording', 'recordings')} of "
             f"{count(report['train_people'], 'other', 'others')}."]
    for level in ("low", "high"):
        lines += ["", f"{level} level:", "",
                  "| tracker | accuracy | delay (s) | missed | accuracy - MIF | delay - MIF (s) |",
                  "|---|:---:|:---:|:---:|:---:|:---:|"]
        for name, e in report["trackers"].items():
            vs = e.get("vs_mif")
            lines.append(f"| {name} | {cell(e[f'accuracy_{level}'], '.3f')} | {cell(e[f'delay_{level}'], '.2f')} | "
                         f"{value(e[f'missed_{level}'][0], '.1f')} | "
                         f"{cell(vs[f'accuracy_{level}'], '+.3f') if vs else '–'} | "
                         f"{cell(vs[f'delay_{level}'], '+.2f') if vs else '–'} |")
    return "\n".join(lines)


__all__ = ["METRICS", "TRACKERS", "benchmark", "format_report", "jsonable", "replay", "score"]
