"""The low-level trackers on one benchmark: held-out people's recordings, open loop.

:func:`benchmark` takes a recordings file (:mod:`hit_sim.study.recordings`), learns the task prior
(:mod:`hit_sim.intention.prior`) and the HMM (:mod:`hit_sim.intention.hmm`) from its training
split, and replays every test recording's tracked wrist through each tracker as the cell feeds it
(a sample each tick the wrist is tracked; the prior told the pairs assembled by then): the MIF with
Eq. 2, the MIF with the learned prior, the learned HMM (labelled), the HMM refined by EM on the
wrist alone, and the nearest-goal baseline. Each is
scored against the ground truth over the ticks whose intention is one of the five goals (failure
recovery, which the low level cannot name, is left out): frame-wise accuracy, the delay after a
change (the median per trial, as the study's metrics) and the changes missed; then the mean over
trials with its 95 % t-interval, and each tracker's paired difference from the MIF.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from hit_sim.config import LowTrackerConfig, SceneConfig
from hit_sim.intention.hmm import LearnedHMM, NearestGoal, learn_hmm, refine_em
from hit_sim.intention.mif import MutableIntentionFilter
from hit_sim.intention.prior import N_GOALS, learn_prior
from hit_sim.intention.two_level import low_tracker_params
from hit_sim.study.metrics import tracking_delay

TRACKERS = ("mif", "mif_prior", "hmm", "hmm_em", "nearest")
EM_ITERATIONS = 5  # Baum-Welch iterations of hmm_em (chosen: the likelihood has levelled off by then)
METRICS = ("accuracy", "delay", "missed")


def _goals() -> tuple[np.ndarray, np.ndarray]:
    from hit_sim.cell.scene import Layout
    from hit_sim.world import tracker_goals

    return tracker_goals(Layout.from_config(SceneConfig()))


def replay(recording: Mapping[str, Any], tracker: Any, prior: bool = False) -> np.ndarray:
    """(T, 5) the tracker's probabilities at each tick of ``recording`` (uniform before the wrist's
    first track), fed as the cell feeds the low level."""
    w = np.asarray(recording["wrist_tracked"], float)
    t = np.asarray(recording["t"], float)
    latched = [(float(pt), int(pp)) for pt, pp, ok in zip(recording["push_t"], recording["push_part"],
                                                          recording["push_success"], strict=True) if ok]
    out = np.empty((len(t), N_GOALS))
    p = np.full(N_GOALS, 1.0 / N_GOALS)
    for k in range(len(t)):
        if np.all(np.isfinite(w[k])):
            if prior:
                tracker.set_task_state(tuple(any(pp == i and pt <= t[k] for pt, pp in latched) for i in range(4)))
            p = tracker.update(w[k])
        out[k] = p
    return out


def score(recording: Mapping[str, Any], probabilities: np.ndarray) -> dict[str, float]:
    """Accuracy over the goal-labelled ticks, the delay [s] (NaN where none) and the changes missed."""
    gt = np.asarray(recording["gt_low"])
    scored = (gt >= 0) & (gt < N_GOALS)
    acc = float(np.mean(np.argmax(probabilities[scored], axis=1) == gt[scored])) if scored.any() else float("nan")
    padded = np.hstack([probabilities, np.zeros((len(gt), 1))])  # failure recovery: never said
    gt_goal = np.where(scored, gt, -1)
    delay, missed = tracking_delay(np.asarray(recording["t"]), gt_goal, padded)
    return {"accuracy": acc, "delay": float("nan") if delay is None else delay, "missed": float(missed)}


def _factories(train: Sequence[Mapping[str, Any]], low: LowTrackerConfig,
               save_models: str | Path | None = None) -> dict[str, Callable[[int], Any]]:
    goals, halfs = _goals()
    prior = learn_prior(train)
    hmm = learn_hmm(train)
    hmm_em = refine_em(hmm, train, EM_ITERATIONS)
    if save_models is not None:
        folder = Path(save_models)
        folder.mkdir(parents=True, exist_ok=True)
        prior.save(folder / "task_prior.json")
        hmm.save(folder / "hmm.json")
        hmm_em.save(folder / "hmm_em.json")
    params = low_tracker_params(low)
    return {
        "mif": lambda seed: MutableIntentionFilter(goals, halfs, rng=np.random.default_rng(seed), **params),
        "mif_prior": lambda seed: MutableIntentionFilter(goals, halfs, rng=np.random.default_rng(seed),
                                                         transition=prior, **params),
        "hmm": lambda seed: LearnedHMM(goals, halfs, model=hmm),
        "hmm_em": lambda seed: LearnedHMM(goals, halfs, model=hmm_em),
        "nearest": lambda seed: NearestGoal(goals, halfs),
    }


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
    folder to write the learned ``task_prior.json`` and ``hmm.json`` into, for closed-loop trials
    (``tracking.low.transition``, ``tracking.low.kind: hmm`` with ``tracking.low.model``)."""
    from hit_sim.errors import ConfigError
    from hit_sim.study.recordings import load

    low = low or LowTrackerConfig()
    train, test = load(path if learn_from is None else learn_from, "train"), load(path, "test")
    if not train or not test:
        raise ConfigError(f"{path}: the benchmark needs train and test recordings (got {len(train)} and {len(test)}; "
                          "expected a sweep over enough people, e.g. a generated population)")
    factories = _factories(train, low, save_models)
    per: dict[str, dict[str, np.ndarray]] = {}
    for name, make in factories.items():
        rows = [score(rec, replay(rec, make(i), prior=name == "mif_prior")) for i, rec in enumerate(test)]
        per[name] = {m: np.array([r[m] for r in rows]) for m in METRICS}
    report: dict[str, Any] = {"test_recordings": len(test), "train_recordings": len(train),
                              "test_people": len({r["subject"] for r in test}),
                              "train_people": len({r["subject"] for r in train}), "trackers": {}}
    for name in factories:
        entry = {m: _interval(per[name][m]) for m in METRICS}
        if name != "mif":
            entry["vs_mif"] = {m: _interval(per[name][m] - per["mif"][m]) for m in METRICS}
        report["trackers"][name] = entry
    return report


def format_report(report: Mapping[str, Any]) -> str:
    """The report as a Markdown table."""
    lines = [f"{report['test_recordings']} held-out recordings of {report['test_people']} people; learned from "
             f"{report['train_recordings']} recordings of {report['train_people']} others.", "",
             "| tracker | accuracy | delay (s) | missed | accuracy - MIF | delay - MIF (s) |", "|---|:---:|:---:|:---:|:---:|:---:|"]
    for name, e in report["trackers"].items():
        def cell(v: tuple[float, float, float], fmt: str = ".3f") -> str:
            return f"{v[0]:{fmt}} [{v[1]:{fmt}}, {v[2]:{fmt}}]"
        vs = e.get("vs_mif")
        lines.append(f"| {name} | {cell(e['accuracy'])} | {cell(e['delay'], '.2f')} | {e['missed'][0]:.1f} | "
                     f"{cell(vs['accuracy'], '+.3f') if vs else '–'} | {cell(vs['delay'], '+.2f') if vs else '–'} |")
    return "\n".join(lines)


__all__ = ["METRICS", "TRACKERS", "benchmark", "format_report", "replay", "score"]
