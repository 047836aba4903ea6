"""Recordings as one dataset: ``python -m hit_sim.record`` writes a sweep's trials tick by tick to
HDF5, readable with h5py alone, split by subject."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from hit_sim.env.gym_env import split_subjects
from hit_sim.errors import ConfigError
from hit_sim.scenario import load_scenario
from hit_sim.study.recordings import TICK_ARRAYS, load, record_sweep, splits_of, subject_split
from hit_sim.trial import run_trial

REPO = Path(__file__).resolve().parents[1]


def _sweep(tmp_path: Path, subjects: str = "[s1, s2]", seconds: float = 4.0) -> Path:
    path = tmp_path / "rec.yaml"
    path.write_text(f"name: rec\nbase:\n  base: {REPO / 'scenarios' / 'hit.yaml'}\n  time_limit: {seconds}\n"
                    f"grid:\n  human.subject: {subjects}\nseeds: [0]\n", encoding="utf-8")
    return path


def test_a_recording_round_trips_and_is_the_sweeps_trial(tmp_path: Path) -> None:
    """Written and read back (with h5py alone, then with the loader), every tick array is the trial's
    own: the ground truth and posteriors equal run_trial's trace to the bit."""
    out = tmp_path / "r.h5"
    assert record_sweep(_sweep(tmp_path), out, workers=0) == 2
    with h5py.File(out, "r") as f:  # no hit_sim needed to read it
        assert f.attrs["format"] == "hit_sim-recordings" and int(f.attrs["version"]) == 1
        assert list(f["trials"]) == ["0", "1"] and f["trials/0"].attrs["subject"] == "s1"
        assert f["trials/0/keypoints_tracked"].shape == (120, 8, 3)
    recs = load(out)
    ref = run_trial(load_scenario("hit", {"time_limit": 4.0, "human.subject": "s1", "seed": 0}))
    r = recs[0]
    for name in ("t", "gt_low", "gt_high", "p_low", "p_high", "tcp", "mode"):
        assert np.array_equal(r[name], ref.trace[name], equal_nan=r[name].dtype.kind == "f"), name
    assert np.array_equal(r["wrist_tracked"], ref.trace["wrist_tracked"], equal_nan=True)
    assert set(TICK_ARRAYS) <= set(r) and r["split"] == "test" and r["subject"] == "s1"
    assert list(r["task_sequence"]) == list(ref.metrics["task_sequence"])
    # The keypoints are tracked for most of the trial, and the person's events are there.
    assert (~np.isnan(r["keypoints_tracked"][:, 4, 0])).sum() > 60
    assert b"pick" in set(r["event_kind"].tolist())


def test_splits_are_by_subject_and_never_share_a_person(tmp_path: Path) -> None:
    """A person's trials lie in one split, decided by its name (the environments' test people are the
    same); loading a split gives only its people."""
    names = ["s1", "s2", "s3", "s4", "s5"] + [f"pop0-{i:03d}" for i in range(30)]
    splits = {n: subject_split(n) for n in names}
    assert {n for n, s in splits.items() if s == "test"} == set(split_subjects(names, "test"))
    assert set(splits.values()) == {"train", "validation", "test"}
    out = tmp_path / "r.h5"
    record_sweep(_sweep(tmp_path, "[s1, s2, pop0-001, pop0-002]", 1.0), out, workers=0)
    every = load(out)
    by = splits_of(every)
    assert sum(len(v) for v in by.values()) == 4 and not (by["train"] & by["test"]) and not (by["validation"] & by["test"])
    for split in ("train", "validation", "test"):
        assert {r["subject"] for r in load(out, split)} == by[split]


def test_recording_refuses_in_one_line_and_writes_whole_or_nothing(tmp_path: Path) -> None:
    sweep = _sweep(tmp_path, seconds=1.0)
    (tmp_path / "there.h5").write_bytes(b"x")
    with pytest.raises(ConfigError, match=r"there.h5 exists \(expected a new file"):
        record_sweep(sweep, tmp_path / "there.h5", workers=0)
    with pytest.raises(ConfigError, match=r"expected a file name ending in .h5 or .hdf5$"):
        record_sweep(sweep, tmp_path / "r.npz", workers=0)
    with pytest.raises(ConfigError, match=r"not an HDF5 file|not a hit_sim recordings file"):
        load(tmp_path / "there.h5")
    with pytest.raises(ConfigError, match=r"^split must be one of train, validation, test or None \(got 'dev'\)$"):
        load(tmp_path / "there.h5", "dev")
    proc = subprocess.run([sys.executable, "-m", "hit_sim.record", str(sweep), "--out", str(tmp_path / "c.h5"),
                           "--workers", "0"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip() == f"{tmp_path / 'c.h5'}: 2 trials recorded", proc.stderr
    bad = subprocess.run([sys.executable, "-m", "hit_sim.record", str(tmp_path / "nope.yaml"), "--out",
                          str(tmp_path / "d.h5")], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert bad.returncode == 2 and len(bad.stderr.splitlines()) == 1 and bad.stderr.startswith("hit_sim: error:")
    assert not (tmp_path / "d.h5").exists() and not list(tmp_path.glob("*.partial"))
