"""The learned HMM tracker, the nearest-goal baseline and the open-loop benchmark of the trackers."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hit_sim.errors import ConfigError
from hit_sim.intention.hmm import HMMModel, LearnedHMM, NearestGoal, learn_hmm
from hit_sim.scenario import load_scenario
from hit_sim.study import trackers as bench
from hit_sim.study.recordings import load, record_sweep
from hit_sim.trial import run_trial

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """12 HIT trials of 20 s, habit people of a generated population (train and test people both)."""
    tmp = tmp_path_factory.mktemp("rec")
    names = [f"pop0-{i:03d}" for i in range(12)]
    sweep = tmp / "s.yaml"
    sweep.write_text(f"name: s\nbase:\n  base: {REPO / 'scenarios' / 'hit.yaml'}\n  time_limit: 20\n"
                     f"  human: {{order_model: habit}}\ngrid:\n  human.subject: [{', '.join(names)}]\nseeds: [0]\n",
                     encoding="utf-8")
    record_sweep(sweep, tmp / "r.h5", workers=0)
    return tmp / "r.h5"


def test_the_hmm_learns_each_intentions_emission_and_filters_toward_it(recordings: Path) -> None:
    """Learned from labelled recordings, the HMM's emission means lie at the goals the hand visits,
    its transition rows are distributions, and its filter names the goal a hand rests in."""
    model = learn_hmm(load(recordings, "train"))
    assert np.allclose(model.transition.sum(axis=1), 1.0) and np.all(np.diag(model.transition) > 0.9)
    goals, halfs = bench._goals()
    assert np.all(np.linalg.norm(model.means[:, :2] - goals[:, :2], axis=1) < 0.15)
    hmm = LearnedHMM(goals, halfs, model=model)
    for _ in range(30):
        p = hmm.update(goals[2] + np.array([0.0, 0.0, 0.05]))
    assert int(np.argmax(p)) == 2 and p.sum() == pytest.approx(1.0)
    assert int(np.argmax(NearestGoal(goals, halfs).update(goals[4]))) == 4


def test_em_refines_the_labelled_hmm_from_the_wrist_alone(recordings: Path) -> None:
    """Baum-Welch from the labelled start, without labels: the states keep their goals (each mean
    still nearest its own goal), the parameters change, and the data's likelihood does not fall."""
    from hit_sim.intention.hmm import _segments, refine_em

    train = load(recordings, "train")
    start = learn_hmm(train)
    refined = refine_em(start, train, 2)
    goals, _ = bench._goals()
    nearest = np.argmin(np.linalg.norm(refined.means[:, None, :2] - goals[None, :, :2], axis=2), axis=1)
    assert list(nearest) == [0, 1, 2, 3, 4] and not np.allclose(refined.means, start.means)

    def loglik(m: HMMModel) -> float:
        total = 0.0
        for x in _segments(train):
            d = x[:, None, :] - m.means[None]
            log_b = -0.5 * (np.einsum("tki,kij,tkj->tk", d, m._inv, d) + m._logdet)
            a = np.log(m.start) + log_b[0]
            for t in range(1, len(x)):
                a = np.logaddexp.reduce(a[:, None] + np.log(m.transition), axis=0) + log_b[t]
            total += np.logaddexp.reduce(a)
        return total

    assert loglik(refined) >= loglik(start) - 1e-6


def test_a_learned_hmm_saves_loads_and_runs_a_trial(recordings: Path, tmp_path: Path) -> None:
    model = learn_hmm(load(recordings, "train"))
    path = tmp_path / "hmm.json"
    model.save(path)
    again = HMMModel.load(path)
    assert np.array_equal(again.covs, model.covs) and np.array_equal(again.transition, model.transition)
    r = run_trial(load_scenario("hit", {"time_limit": 8.0, "tracking.low.kind": "hmm", "tracking.low.model": str(path)}))
    assert r.metrics["ticks"] == 240 and np.isfinite(r.trace["p_low"]).all()
    with pytest.raises(ConfigError, match=r"needs a learned model"):
        LearnedHMM(*bench._goals())


def test_the_benchmark_scores_every_tracker_on_held_out_people(recordings: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """The prior and the HMM learn from the train split alone, and every tracker is scored on the test
    people only, with intervals and paired differences from the MIF."""
    seen: list[set[str]] = []
    real_prior, real_hmm = bench.learn_prior, bench.learn_hmm
    monkeypatch.setattr(bench, "learn_prior", lambda recs: (seen.append({r["subject"] for r in recs}),
                                                            real_prior(recs))[1])
    monkeypatch.setattr(bench, "learn_hmm", lambda recs: (seen.append({r["subject"] for r in recs}),
                                                          real_hmm(recs))[1])
    report = bench.benchmark(recordings)
    test_people = {r["subject"] for r in load(recordings, "test")}
    assert seen and all(s and not (s & test_people) for s in seen)
    assert set(report["trackers"]) == set(bench.TRACKERS) and report["test_people"] == len(test_people) > 0
    mif = report["trackers"]["mif"]
    for level in ("low", "high"):
        acc = mif[f"accuracy_{level}"]
        assert 0.3 < acc[0] <= 1.0 and acc[1] <= acc[0] <= acc[2]
    for name in ("mif_prior", "hmm", "hmm_em", "nearest"):
        assert set(report["trackers"][name]["vs_mif"]) == set(bench.METRICS)
    models = recordings.parent / "models"
    again = bench.benchmark(recordings, learn_from=recordings, save_models=models)  # the same split
    assert json.dumps(again, sort_keys=True) == json.dumps(report, sort_keys=True)  # (NaN where no change)
    assert load_scenario("hit", {"tracking.low.kind": "hmm", "tracking.low.model": str(models / "hmm.json"),
                                 "tracking.low.transition": "uniform"}).tracking.low.kind == "hmm"
    assert load_scenario("hit", {"tracking.low.transition": str(models / "task_prior.json")})
    text = bench.format_report(report)
    assert text.count("| tracker | accuracy |") == 2 and "| hmm_em |" in text and "high level:" in text
    # The command prints the same, or JSON; a file without test people is one line, exit 2.
    proc = subprocess.run([sys.executable, "-m", "hit_sim.trackers", str(recordings), "--json"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and set(json.loads(proc.stdout)["trackers"]) == set(bench.TRACKERS)
    assert "NaN" not in proc.stdout  # strict JSON: a delay with no change is null


def test_replay_feeds_the_tracker_as_the_cell_does() -> None:
    """A replay feeds the two-level tracker one sample a tick where the wrist is tracked (none before
    its first track), with the grasp point, and reads both posteriors every tick."""
    rec = {"wrist_tracked": np.array([[np.nan] * 3, [0.0, 0.5, 0.9], [0.1, 0.5, 0.9]]), "t": np.arange(3) / 30,
           "grasp": np.full((3, 3), 0.3), "push_t": np.zeros(0), "push_part": np.zeros(0, int),
           "push_success": np.zeros(0, bool)}

    class Count:
        calls: list = []
        low_posterior = np.full(6, 1 / 6)
        high_posterior = np.array([0.5, 0.5])

        def step(self, wrist: np.ndarray, grasp: np.ndarray) -> None:
            Count.calls.append((wrist.copy(), grasp.copy()))
            self.low_posterior = np.eye(6)[len(Count.calls)]
            self.high_posterior = np.array([0.0, 1.0])

    low, high = bench.replay(rec, Count())
    assert len(Count.calls) == 2 and np.array_equal(Count.calls[1][0], [0.1, 0.5, 0.9])
    assert np.allclose(low[0], 1 / 6) and low[1, 1] == 1.0 and low[2, 2] == 1.0 and high[2, 1] == 1.0


def test_bad_models_files_and_names_are_one_line_errors(recordings: Path, tmp_path: Path) -> None:
    """What the review found: a person under another spelling, malformed or out-of-version model files,
    a model for a tracker that reads none, a recording missing a dataset, an unwritable models folder;
    each refused in one line when the scenario loads or the command starts."""
    import h5py

    from hit_sim.human.population import parse

    assert parse("pop0-17") is None and parse("pop00-017") is None and parse("pop0-017") == (0, 17)
    with pytest.raises(ConfigError, match=r"unknown subject"):
        load_scenario("hit", {"human.subject": "pop0-17"})
    good = learn_hmm(load(recordings, "train"))
    good.save(tmp_path / "hmm.json")
    data = json.loads((tmp_path / "hmm.json").read_text())
    cases = {"nokeys": {"format": "hit_sim-hmm", "version": 1},
             "version": {**data, "version": 7},
             "negative": {**data, "transition": (-np.asarray(data["transition"])).tolist()},
             "singular": {**data, "covs": np.zeros((5, 6, 6)).tolist()}}
    for name, content in cases.items():
        (tmp_path / f"{name}.json").write_text(json.dumps(content))
        with pytest.raises(ConfigError, match=r"^--set: tracking.low.model: HMM model .*expected"):
            load_scenario("hit", {"tracking.low.kind": "hmm", "tracking.low.model": str(tmp_path / f"{name}.json")})
    with pytest.raises(ConfigError, match=r"tracking.low.model: only a learned tracker reads it"):
        load_scenario("hit", {"tracking.low.model": str(tmp_path / "hmm.json")})
    with pytest.raises(ConfigError, match=r"tracking.low.model: the hmm tracker needs its learned model"):
        load_scenario("hit", {"tracking.low.kind": "hmm"})
    from hit_sim.intention.prior import TaskPrior, learn_prior

    learn_prior(load(recordings, "train")).save(tmp_path / "p.json")
    prior = json.loads((tmp_path / "p.json").read_text())
    for bad in ({**prior, "version": 7}, {**prior, "pseudo": "x"}):
        (tmp_path / "bad_prior.json").write_text(json.dumps(bad))
        with pytest.raises(ConfigError, match=r"^task prior .*bad_prior.json: (version 7|malformed)"):
            TaskPrior.load(tmp_path / "bad_prior.json")
    broken = tmp_path / "broken.h5"
    broken.write_bytes(recordings.read_bytes())
    with h5py.File(broken, "a") as f:
        second = sorted(f["trials"])[1]
        del f[f"trials/{second}/gt_low"]
    with pytest.raises(ConfigError, match=rf"broken.h5: trials/{second} lacks 'gt_low'"):
        load(broken)
    with pytest.raises(ConfigError, match=r"nope.h5: no such file"):
        load(tmp_path / "nope.h5")
    (tmp_path / "a_file").write_text("x")
    proc = subprocess.run([sys.executable, "-m", "hit_sim.trackers", str(recordings), "--save-models",
                           str(tmp_path / "a_file")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1 and "--save-models" in proc.stderr


def test_the_markdown_report_writes_missing_values_as_the_study_tables_do() -> None:
    """One held-out recording has no interval and a trial with no change of goal no delay: the Markdown
    printed nan where the JSON has null."""
    from hit_sim.study.trackers import format_report

    nan = float("nan")
    entry = {f"{m}_{lv}": [0.87, nan, nan] for m in ("accuracy", "missed") for lv in ("low", "high")}
    entry |= {"delay_low": [0.53, nan, nan], "delay_high": [nan, nan, nan]}
    other = dict(entry, vs_mif={"accuracy_low": [0.004, nan, nan], "delay_low": [-0.07, nan, nan],
                                "accuracy_high": [0.0, -0.001, 0.001], "delay_high": [nan, nan, nan]})
    text = format_report({"test_recordings": 1, "test_people": 1, "train_recordings": 3, "train_people": 2,
                          "trackers": {"mif": entry, "mif_prior": other}})
    assert "nan" not in text.lower()
    assert text.splitlines()[0] == "1 held-out recording of 1 person; learned from 3 recordings of 2 others."
    assert "| mif | 0.870 | 0.53 | 0.9 | – | – |" in text
    assert "| mif_prior | 0.870 | N/A | 0.9 | +0.000 [-0.001, +0.001] | N/A |" in text
