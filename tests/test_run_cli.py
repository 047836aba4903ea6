"""Tests for ``python -m hit_sim.run``: bad input exits 2 with one line; outputs are atomic."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hit_sim.run as run_mod
from hit_sim.registry import SYSTEMS
from hit_sim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
HIT = REPO / "scenarios" / "hit.yaml"

# (file text or None for "no such file", extra args, expected stderr line as a regex)
BAD_INPUTS: dict[str, tuple[str | None, list[str], str]] = {
    "unknown key": ("human:\n  subjekt: s2\n", [],
                    r"bad.yaml: human.subjekt: unknown key; did you mean 'subject'\? \(got 'subjekt'; expected one of "),
    "wrong type": ("seed: true\n", [], r"bad.yaml: seed: wrong type \(got true; expected an integer\)"),
    "negative time": ("time_limit: -5\n", [],
                      r"bad.yaml: time_limit: out of range \(got -5.0; expected 0.1 <= value <= 3600.0\)"),
    "missing file": (None, [], r"bad.yaml: file not found \(got .*bad.yaml; expected an existing scenario YAML file\)"),
    "malformed yaml": ("control: {push_force: 3\n", [], r"bad.yaml: line \d+, column \d+: malformed YAML: "),
    "object tag": ("name: !!python/object/new:os.system ['touch /tmp/hit_sim_pwned']\n", [],
                   r"bad.yaml: line 1, column 7: YAML tag not allowed \(got !!python/object/new:os.system; "),
    "bad --set": ("{}\n", ["--set", "control.push_force=500"],
                  r"--set: control.push_force: out of range \(got 500.0; expected 1.0 <= value <= 50.0\)"),
    "bad --seed": ("{}\n", ["--seed", "-1"], r"--seed: seed: out of range \(got -1; expected 0 <= value"),
    "bad option": ("{}\n", ["--frobnicate"], r"unrecognized arguments: --frobnicate"),
}
if len(SYSTEMS):
    BAD_INPUTS["unknown system"] = ("system: hitt\n", [],
                                    r"bad.yaml: system: unknown system; did you mean 'hit'\? \(got 'hitt'; expected one of ")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    return env


def test_bad_input_exit_2_one_line(tmp_path: Path) -> None:
    procs: dict[str, tuple[subprocess.Popen[str], Path]] = {}
    for i, (case, (text, extra, _)) in enumerate(BAD_INPUTS.items()):
        work = tmp_path / f"case{i}"
        work.mkdir()
        if text is not None:
            (work / "bad.yaml").write_text(text, encoding="utf-8")
        cmd = [sys.executable, "-m", "hit_sim.run", "bad.yaml", "--out", "out", *extra]
        procs[case] = (subprocess.Popen(cmd, cwd=work, env=_env(), text=True,
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE), work)
    for case, (proc, work) in procs.items():
        stdout, stderr = proc.communicate(timeout=60)
        pattern = BAD_INPUTS[case][2]
        assert proc.returncode == 2, (case, stderr)
        lines = stderr.splitlines()
        assert len(lines) == 1, (case, stderr)
        assert lines[0].startswith("hit_sim: error: "), (case, stderr)
        assert re.search(pattern, lines[0]), (case, lines[0])
        assert stdout == ""
        assert sorted(p.name for p in work.iterdir()) == (["bad.yaml"] if BAD_INPUTS[case][0] is not None else []), case
    assert not Path("/tmp/hit_sim_pwned").exists()


class _FakeResult:
    def __init__(self, seed: int) -> None:
        self.metrics = {"system": "hit", "subject": "s1", "seed": seed, "completed": True,
                        "completion_time": 12.5, "failures": 0, "termination": "completed",
                        "automated_path": np.float64(1.5), "guided_path": None}
        self.trace = {"t": np.arange(4) / 30.0, "tcp": np.zeros((4, 3)),
                      "low_labels": np.array(["part_1", "prep"])}


@pytest.fixture
def fake_trial(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    calls: list[Any] = []

    def run_trial(scenario: Any, progress: Any = None) -> _FakeResult:
        calls.append(scenario)
        return _FakeResult(scenario.seed)

    monkeypatch.setattr(run_mod, "_trial_runner", lambda: run_trial)
    return calls


def test_run_writes_folder(tmp_path: Path, fake_trial: list[Any], capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run1"
    status = run_mod.main([str(HIT), "--out", str(out), "--seed", "4", "--set", "output.figures=false",
                           "--set", "human.subject=s2"])
    assert status == 0
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "scenario.resolved.yaml", "trace.npz", "version.json"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["seed"] == 4 and metrics["automated_path"] == 1.5 and metrics["guided_path"] is None
    with np.load(out / "trace.npz") as trace:
        assert trace["tcp"].shape == (4, 3) and list(trace["low_labels"]) == ["part_1", "prep"]
    resolved = load_scenario(out / "scenario.resolved.yaml")
    assert resolved == fake_trial[0] and resolved.seed == 4 and resolved.human.subject == "s2"
    version = json.loads((out / "version.json").read_text())
    assert version["command"][-2:] == ["--set", "human.subject=s2"] and "mujoco" in version
    assert "wrote" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == ["run1"]  # no temp folder left behind

    # Rerunning the resolved scenario as is gives the same scenario; the old run folder is replaced.
    assert run_mod.main([str(out / "scenario.resolved.yaml"), "--out", str(out)]) == 0
    assert fake_trial[1] == fake_trial[0]


def test_failed_run_leaves_nothing(tmp_path: Path, fake_trial: list[Any], monkeypatch: pytest.MonkeyPatch) -> None:
    def broken_figures(trace: Any, metrics: Any, out_dir: Path) -> list[Path]:
        (out_dir / "half.png").write_bytes(b"x")
        raise RuntimeError("figure bug")

    monkeypatch.setattr(run_mod, "_optional", lambda *a: broken_figures)
    with pytest.raises(RuntimeError, match="figure bug"):
        run_mod.main([str(HIT), "--out", str(tmp_path / "run")])
    assert list(tmp_path.iterdir()) == []


def test_out_folder_guard(tmp_path: Path, fake_trial: list[Any], capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "precious.txt").write_text("keep")
    assert run_mod.main([str(HIT), "--out", str(tmp_path), "--set", "output.figures=false"]) == 2
    assert "folder exists and is not a hit_sim run" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["precious.txt"] and not fake_trial


def test_default_out_dir_is_fresh(tmp_path: Path) -> None:
    a = run_mod.default_out_dir("my scenario/x", 3, tmp_path)
    assert a.parent == tmp_path and a.name.startswith("my_scenario_x-") and a.name.endswith("-seed3")
    a.mkdir()
    assert run_mod.default_out_dir("my scenario/x", 3, tmp_path) != a


@pytest.mark.slow
def test_real_trial_cli_and_rerun(tmp_path: Path) -> None:
    """The real trial through the command line; its resolved scenario reruns to the same metrics."""
    out = tmp_path / "real"
    proc = subprocess.run(
        [sys.executable, "-m", "hit_sim.run", str(HIT), "--out", str(out), "--seed", "2",
         "--set", "time_limit=2.0", "--set", "system=coexistence"],
        cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in out.iterdir()}
    assert {"metrics.json", "trace.npz", "scenario.resolved.yaml", "version.json"} <= names
    assert any(n.endswith(".png") for n in names)
    assert "coexistence / s1 / seed 2" in proc.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["system"] == "coexistence" and metrics["seed"] == 2 and metrics["completion_time"] <= 2.0
    with np.load(out / "trace.npz") as trace:
        assert trace["t"].ndim == 1 and trace["qpos"].shape[0] == trace["t"].shape[0]

    from hit_sim.results import to_jsonable
    from hit_sim.trial import run_trial

    again = run_trial(load_scenario(out / "scenario.resolved.yaml"))
    assert to_jsonable(dict(again.metrics)) == metrics
