"""Tests for ``python -m hit_sim.run``: bad input exits 2 with one line; outputs are atomic."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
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
    "missing file": (None, [], r"bad.yaml: file not found \(got .*bad.yaml; expected an existing scenario YAML file, or a shipped name: ablation, .*\)"),
    "malformed yaml": ("control: {push_force: 3\n", [], r"bad.yaml: line \d+, column \d+: malformed YAML: "),
    "object tag": ("name: !!python/object/new:os.system ['touch /tmp/hit_sim_pwned']\n", [],
                   r"bad.yaml: line 1, column 7: YAML tag not allowed \(got !!python/object/new:os.system; "),
    "bad --set": ("{}\n", ["--set", "control.push_force=500"],
                  r"--set: control.push_force: out of range \(got 500.0; expected 1.0 <= value <= 50.0\)"),
    "bad --seed": ("{}\n", ["--seed", "-1"], r"--seed: seed: out of range \(got -1; expected 0 <= value"),
    "bad option": ("{}\n", ["--frobnicate"], r"unrecognized arguments: --frobnicate"),
    "empty file": ("# nothing but a comment\n", [], r"bad.yaml: empty file \(got null; expected a mapping"),
    "alias bomb with base": (f"base: {HIT}\n" + "a0: &a0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n" for i in range(1, 9)), [],
        r"bad.yaml: too large once its aliases are expanded"),
    "deep nesting": ("name: " + "[" * 5000 + "]" * 5000 + "\n", [], r"bad.yaml: nested too deeply"),
    "complex key": ("? [a, b]\n: 1\n", [], r"a key must be a plain name, not a list or mapping"),
    "negative prep area": ("scene: {prep_half_size: [-1, -1]}\n", [], r"scene.prep_half_size\[0\]: out of range"),
    "null section": ("{}\n", ["--set", "control=null"], r"--set: control: a section takes a mapping of its keys"),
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
    assert version["command"][-2:] == ["--set", "human.subject=s2"]
    from importlib import metadata

    from hit_sim.versions import RESULT_PACKAGES
    assert {name: version[name] for name in ("mujoco", "numba", "mink", "daqp")} == {
        name: metadata.version(name) for name in ("mujoco", "numba", "mink", "daqp")}
    assert set(RESULT_PACKAGES) | {"python", "machine", "hit_sim"} <= version.keys()
    assert "wrote" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == ["run1"]  # no temp folder left behind

    # Rerunning the resolved scenario as is gives the same scenario; the old run folder is replaced.
    assert run_mod.main([str(out / "scenario.resolved.yaml"), "--out", str(out)]) == 0
    assert fake_trial[1] == fake_trial[0]


def test_failure_after_the_trial_keeps_the_results(tmp_path: Path, fake_trial: list[Any],
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    def broken_figures(trace: Any, metrics: Any, out_dir: Path) -> list[Path]:
        (out_dir / "half.png").write_bytes(b"x")
        raise RuntimeError("figure bug")

    monkeypatch.setattr(run_mod, "_optional", lambda *a: broken_figures)
    out = tmp_path / "run"
    assert run_mod.main([str(HIT), "--out", str(out)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hit_sim: error: the figures (RuntimeError: figure bug")
    assert f"the trial's results are in {out} without it" in err[0]
    # The trial's results are kept; the half-written figure is not.
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "scenario.resolved.yaml", "trace.npz",
                                                     "version.json"]
    assert json.loads((out / "metrics.json").read_text())["seed"] == fake_trial[0].seed
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_a_failing_trial_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    def run_trial(scenario: Any, progress: Any = None) -> Any:
        return {}["no such key"]

    monkeypatch.setattr(run_mod, "_trial_runner", lambda: run_trial)
    assert run_mod.main([str(HIT), "--out", str(tmp_path / "run")]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("hit_sim: error: the trial failed: KeyError: 'no such key' [at test_run_cli.py:")
    assert list(tmp_path.iterdir()) == []


def test_out_folder_guard(tmp_path: Path, fake_trial: list[Any], capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "precious.txt").write_text("keep")
    assert run_mod.main([str(HIT), "--out", str(tmp_path), "--set", "output.figures=false"]) == 2
    assert "folder exists and is not a hit_sim run" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["precious.txt"] and not fake_trial


def test_a_folder_that_merely_holds_a_metrics_file_is_not_replaced(
        tmp_path: Path, fake_trial: list[Any], capsys: pytest.CaptureFixture[str]) -> None:
    thesis = tmp_path / "thesis"
    (thesis / "src").mkdir(parents=True)
    (thesis / "thesis.txt").write_text("years of work")
    for marker in ("metrics.json", "version.json"):
        (thesis / marker).write_text("{}")
        assert run_mod.main([str(HIT), "--out", str(thesis), "--set", "output.figures=false"]) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and "folder exists and is not a hit_sim run" in err[0] and "thesis.txt" in err[0]
    assert sorted(p.name for p in thesis.iterdir()) == ["metrics.json", "src", "thesis.txt", "version.json"]
    assert (thesis / "thesis.txt").read_text() == "years of work" and not fake_trial
    # A run's own folder with a forged version.json is not one either.
    forged = tmp_path / "forged"
    forged.mkdir()
    (forged / "metrics.json").write_text("{}")
    (forged / "version.json").write_text("[]")
    assert run_mod.main([str(HIT), "--out", str(forged)]) == 2
    assert "an invalid version.json" in capsys.readouterr().err


@pytest.mark.parametrize("case", ["under a file", "unwritable", "name too long"])
def test_output_problems_are_found_before_the_trial(tmp_path: Path, fake_trial: list[Any], case: str,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "a_file").write_text("")
    out = {"under a file": tmp_path / "a_file" / "run",
           "unwritable": Path("/proc/hit_sim_no_such_folder/run"),  # refused even to root
           "name too long": tmp_path / ("x" * 256)}[case]
    assert run_mod.main([str(HIT), "--out", str(out), "--set", "output.figures=false"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hit_sim: error: --out: "), err
    assert {"under a file": "is a file, not a folder", "unwritable": "cannot create",
            "name too long": "folder name too long (got 256 bytes"}[case] in err[0]
    assert not fake_trial  # nothing ran
    assert [p.name for p in tmp_path.iterdir()] == ["a_file"]


def test_unwritable_folder_before_the_trial(tmp_path: Path, fake_trial: list[Any],
                                            capsys: pytest.CaptureFixture[str]) -> None:
    if os.geteuid() == 0:
        pytest.skip("root may write anywhere; /proc covers the unwritable case")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    assert run_mod.main([str(HIT), "--out", str(locked / "run")]) == 2
    assert "cannot write into" in capsys.readouterr().err and not fake_trial


def test_a_legal_long_name_is_written(tmp_path: Path, fake_trial: list[Any]) -> None:
    out = tmp_path / ("r" * 250)  # the staging name beside it must fit as well
    assert run_mod.main([str(HIT), "--out", str(out), "--set", "output.figures=false"]) == 0
    assert (out / "metrics.json").is_file() and [p.name for p in tmp_path.iterdir()] == [out.name]


def test_a_second_writer_of_the_same_folder_is_refused(tmp_path: Path, fake_trial: list[Any],
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    from hit_sim.study.results import StagedFolder

    out = tmp_path / "run"
    first = StagedFolder(out)  # a run in progress into the same folder
    first.open()
    try:
        assert run_mod.main([str(HIT), "--out", str(out), "--set", "output.figures=false"]) == 2
        err = capsys.readouterr().err
        assert "another hit_sim process is writing" in err and not fake_trial
    finally:
        first.abort()
    # A writer that died (no lock on its staging folder any more) does not block the next run.
    stale = StagedFolder(out).path
    stale.mkdir()
    (stale / "video.partial.mp4").write_bytes(b"half")
    assert run_mod.main([str(HIT), "--out", str(out), "--set", "output.figures=false"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_gl_backend_is_checked_before_the_trial(tmp_path: Path) -> None:
    """``MUJOCO_GL=osmesa`` that cannot load: one line at once, no trial, no folder."""
    env = {**_env(), "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "egl"}  # (fails on any machine)
    proc = subprocess.run([sys.executable, "-m", "hit_sim.run", str(HIT), "--out", str(tmp_path / "v"),
                           "--video", "--set", "time_limit=200"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hit_sim: error: OSMesa not available"), proc.stderr
    assert list(tmp_path.iterdir()) == []


_PLUGIN_CASES = {
    "system is a function": ("system", "tests.data.bad_plugins:not_a_class",
                             "system: tests.data.bad_plugins:not_a_class is a function, not a System"),
    "system without step": ("system", "tests.data.bad_plugins:NoStep",
                            "system: tests.data.bad_plugins:NoStep lacks step(obs, dt)"),
    "tracker wrong shape": ("tracking.low.kind", "tests.data.bad_plugins:WrongShapeTracker",
                            "tracking.low.kind: tests.data.bad_plugins:WrongShapeTracker.update returned shape (3,) "
                            "for 5 goals"),
    "tracker NaN": ("tracking.low.kind", "tests.data.bad_plugins:NaNTracker",
                    "tracking.low.kind: tests.data.bad_plugins:NaNTracker.update returned values that are not "
                    "finite for 5 goals"),
    "tracker without update": ("tracking.low.kind", "tests.data.bad_plugins:NoUpdateTracker",
                               "tracking.low.kind: tests.data.bad_plugins:NoUpdateTracker lacks update()"),
    "tracker not a class": ("tracking.low.kind", "tests.data.bad_plugins:not_a_class",
                            "tracking.low.kind: tests.data.bad_plugins:not_a_class is a function, not a class"),
    "subject not a profile": ("human.subject", "tests.data.bad_plugins:NoStep",
                              "human.subject: tests.data.bad_plugins:NoStep is class NoStep, not a SubjectProfile"),
}


@pytest.mark.parametrize("case", list(_PLUGIN_CASES))
def test_plugin_interfaces_are_checked_before_the_trial(case: str, tmp_path: Path, fake_trial: list[Any],
                                                        monkeypatch: pytest.MonkeyPatch,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.syspath_prepend(str(REPO))
    key, value, message = _PLUGIN_CASES[case]
    assert run_mod.main([str(HIT), "--out", str(tmp_path / "o"), "--set", f"{key}={value}"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"hit_sim: error: {message}"), err
    assert not fake_trial and list(tmp_path.iterdir()) == []


def _wait_for(predicate: Any, proc: subprocess.Popen[str], timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


@pytest.mark.parametrize(("sig", "during"), [(signal.SIGINT, "trial"), (signal.SIGTERM, "trial"),
                                             (signal.SIGTERM, "video"), (signal.SIGINT, "video"),
                                             (signal.SIGHUP, "trial"), (signal.SIGHUP, "video")])
@pytest.mark.slow
def test_signals_stop_a_run_with_one_line_and_leave_nothing(tmp_path: Path, sig: int, during: str) -> None:
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "hit_sim.run", str(HIT), "--out", str(out), "--set", "output.figures=false",
           "--set", "time_limit=600" if during == "trial" else "time_limit=4"]
    if during == "video":
        cmd += ["--video", "--set", "output.width=64", "--set", "output.height=64"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=_env(), text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    if during == "trial":
        _wait_for(lambda: any(p.name.endswith(".hit_sim-tmp") for p in tmp_path.iterdir()), proc)
        time.sleep(1.0)  # well inside the 600 s trial
    else:
        _wait_for(lambda: any(tmp_path.glob(".*.hit_sim-tmp/video.partial.mp4")), proc)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, stderr
    lines = [ln for ln in stderr.splitlines() if not ln.startswith(f"hit_sim: running {HIT.stem}")]
    assert lines == [f"hit_sim: interrupted by {signal.Signals(sig).name}; nothing was written to {out}"], stderr
    assert stdout == ""
    assert list(tmp_path.iterdir()) == []  # no run folder, no staging folder, no partial video


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_while_a_command_starts_is_one_line(tmp_path: Path, sig: int) -> None:
    """A stop signal in a command's first moments (its imports, parsing and set-up, before its own
    handling of the work: a sweep's expansion of 200k trials takes seconds) is one line and 128 +
    the signal, not a traceback or a silent death; every command's __main__ runs under it."""
    for name in ("run", "sweep", "render", "findings", "scenario", "bench", "view", "record", "trackers"):
        text = (REPO / "hit_sim" / f"{name}.py").read_text(encoding="utf-8")
        assert "command(main)" in text.split('if __name__ == "__main__":', 1)[1], name
    probe = ("import os, signal, sys\n"
             "import hit_sim.interrupt as i\n"
             "import hit_sim.sweep as m\n"
             "def main():\n"
             f"    os.kill(os.getpid(), {int(sig)})\n"  # as if it arrived while the sweep expanded
             "    return m.main(['--help'])\n"
             "raise SystemExit(i.command(main))\n")
    proc = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 128 + sig, proc.stderr
    assert proc.stderr.splitlines() == [f"hit_sim: interrupted by {signal.Signals(sig).name}"]
    assert list(tmp_path.iterdir()) == []
    # And for real, while `python -m hit_sim.sweep` loads its modules and expands its trials.
    for delay in (0.3, 0.6, 1.0):  # (Python's own start, about 0.1 s, is before any of hit_sim runs)
        live = subprocess.Popen([sys.executable, "-m", "hit_sim.sweep", "ablation", "--out", str(tmp_path / "o")],
                                cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        live.send_signal(sig)
        _, stderr = live.communicate(timeout=60)
        assert live.returncode == 128 + sig, stderr
        lines = stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"hit_sim: interrupted by {signal.Signals(sig).name}"), stderr


def test_default_out_dir_is_fresh(tmp_path: Path) -> None:
    a = run_mod.default_out_dir("my scenario/x", 3, tmp_path)
    assert a.parent == tmp_path and a.name.startswith("my_scenario_x-") and a.name.endswith("-seed3")
    a.mkdir()
    assert run_mod.default_out_dir("my scenario/x", 3, tmp_path) != a
    long = run_mod.default_out_dir("n" * 240, 3, tmp_path)  # a long name still makes a folder one can create
    assert long.name.startswith("n" * run_mod.SLUG_CHARS + "-") and len(long.name) < 120
    long.mkdir()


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

    from hit_sim.study.results import to_jsonable
    from hit_sim.trial import run_trial

    again = run_trial(load_scenario(out / "scenario.resolved.yaml"))
    assert to_jsonable(dict(again.metrics)) == metrics


@pytest.mark.slow
def test_a_run_reruns_into_its_own_folder(tmp_path: Path) -> None:
    """Every file a run writes (every figure included) marks its folder as a previous run's, so the
    same command run again replaces it instead of refusing it."""
    out = tmp_path / "again"
    cmd = [sys.executable, "-m", "hit_sim.run", str(HIT), "--out", str(out), "--set", "time_limit=1.0"]
    first = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120)
    assert first.returncode == 0, first.stderr
    written = {p.name for p in out.iterdir()}
    assert written <= run_mod.RUN_FILES, written - run_mod.RUN_FILES
    second = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120)
    assert second.returncode == 0, second.stderr
    assert {p.name for p in out.iterdir()} == written
