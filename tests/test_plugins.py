"""Plug-in points: a tracker defined here, named by import path, runs inside a real trial."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hit_sim.errors import ConfigError
from hit_sim.registry import LOW_TRACKERS, SYSTEMS, import_object
from hit_sim.scenario import scenario_from_dict
from hit_sim.trial import run_trial

REPO = Path(__file__).resolve().parents[1]


class NearestGoalTracker:
    """A deliberately simple low-level tracker: softmax of the negative distance to each goal."""

    instances: list[NearestGoalTracker] = []

    def __init__(self, goal_centers, goal_half_sizes=0.02, *, rng=None, scale=0.05, **params):  # noqa: ANN001
        self.goals = np.asarray(goal_centers, float)
        self.scale = scale
        self.calls = 0
        self.reset()
        NearestGoalTracker.instances.append(self)

    def reset(self) -> None:
        self.probabilities = np.full(len(self.goals), 1.0 / len(self.goals))

    def update(self, position: np.ndarray) -> np.ndarray:
        self.calls += 1
        logits = -np.linalg.norm(self.goals - np.asarray(position), axis=1) / self.scale
        p = np.exp(logits - logits.max())
        self.probabilities = p / p.sum()
        return self.probabilities


@pytest.fixture(autouse=True)
def _importable(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(REPO))


def test_mif_is_the_registered_default() -> None:
    from hit_sim.intention import MutableIntentionFilter

    assert LOW_TRACKERS.get("mif") is MutableIntentionFilter
    assert set(SYSTEMS.names()) >= {"hit", "coexistence", "cooperation"}


def test_trial_runs_with_a_tracker_defined_in_this_file() -> None:
    # Named by import path, the class is imported as ``tests.test_plugins`` (pytest's own import
    # of this file may be a different module object), so look at that module's class.
    cls = import_object("tests.test_plugins:NearestGoalTracker")
    cls.instances.clear()
    scenario = scenario_from_dict({
        "system": "coexistence", "seed": 4, "time_limit": 6.0,
        "tracking": {"low": {"kind": "tests.test_plugins:NearestGoalTracker"}},
    })
    result = run_trial(scenario)
    (tracker,) = cls.instances
    assert tracker.calls > 100  # one update per 30 Hz tick once the wrist is tracked
    # The trace's low-level posterior is built from this tracker's probabilities (Eq. 8),
    # so its argmax over parts/prep is the nearest goal to the tracked wrist.
    wrist = result.trace["wrist_tracked"][-1]
    nearest = int(np.argmin(np.linalg.norm(tracker.goals - wrist, axis=1)))
    assert int(np.argmax(result.trace["p_low"][-1][:5])) == nearest


def test_unknown_tracker_path_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="tracking.low.kind"):
        scenario_from_dict({"tracking": {"low": {"kind": "no_such_module:Tracker"}}})


def test_validating_or_rendering_a_scenario_imports_no_plugin(tmp_path: Path) -> None:
    """A plug-in's module is code: ``python -m hit_sim.scenario`` and ``render`` read a scenario that
    names one without importing it (a module that leaves a mark when imported leaves none), while a
    run imports it; a malformed path is still refused without an import."""
    import os
    import subprocess
    import sys

    (tmp_path / "marking_mod.py").write_text("import pathlib\npathlib.Path('imported').write_text('x')\n"
                                             "from hit_sim.systems.hit import HitSystem as X\n")
    scenario = tmp_path / "s.yaml"
    scenario.write_text("system: marking_mod:X\ntime_limit: 0.2\noutput: {figures: false}\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[1]),
                                                        os.environ.get("PYTHONPATH", "")])}

    def cli(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", *args], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=300)

    checked = cli("hit_sim.scenario", "s.yaml")
    assert checked.returncode == 0 and "system: marking_mod:X" in checked.stdout, checked.stderr
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "scenario.resolved.yaml").write_text(checked.stdout)
    (run_dir / "trace.npz").write_bytes(b"")  # refused after the scenario is read
    rendered = cli("hit_sim.render", "run")
    assert rendered.returncode == 2 and "not a readable trace.npz" in rendered.stderr, rendered.stderr
    assert not (tmp_path / "imported").exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text("system: 'marking mod:X'\n")
    refused = cli("hit_sim.scenario", "bad.yaml")
    assert refused.returncode == 2 and "system: malformed import path" in refused.stderr
    ran = cli("hit_sim.run", "s.yaml", "--out", "out")
    assert ran.returncode == 0, ran.stderr
    assert (tmp_path / "imported").exists()  # a run imports it: that is how plug-ins work
