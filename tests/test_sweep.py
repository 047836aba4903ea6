"""Tests for hit_sim.sweep: expansion, executors agree row for row, kill + resume, summary."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hit_sim.errors import ConfigError
from hit_sim.study.results import SUMMARY_METRICS, SYSTEM_LABELS
from hit_sim.study.sweep import expand, load_sweep, record_digest, run_sweep, sweep_from_dict

REPO = Path(__file__).resolve().parents[1]
SMALL = REPO / "tests" / "data" / "small_sweep.yaml"
HIT = REPO / "scenarios" / "hit.yaml"
RUNNER = "hit_sim.trial:run_trial"  # the real trial, 3 s simulated per trial (small_sweep.yaml)
FAKE = "tests.data.fake_trial:run_trial"  # a stand-in that can raise or report divergence on request


@pytest.fixture(autouse=True)
def _importable_runner(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(REPO))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))


def _compared(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_expand_order_ids_and_ablation() -> None:
    spec = load_sweep(SMALL)
    trials = expand(spec)
    assert [(t.overrides["system"], t.overrides["human.subject"]) for t in trials] == [
        ("coexistence", "s1"), ("coexistence", "s2"), ("cooperation", "s1"),
        ("cooperation", "s2"), ("hit", "s1"), ("hit", "s2")]
    assert [t.index for t in trials] == list(range(6))
    assert trials[0].trial_id.startswith("coexistence-s1-seed0-")
    assert [t.trial_id for t in expand(load_sweep(SMALL))] == [t.trial_id for t in trials]
    assert all(t.scenario["time_limit"] == 3.0 for t in trials)
    # The id hashes the resolved scenario: a changed base is a different trial.
    other = sweep_from_dict({"base": {"base": str(HIT), "time_limit": 4.0}, "grid": {"system": ["hit"]}})
    assert expand(other)[0].trial_id.split("-")[:2] == ["hit", "seed0"]
    assert expand(other)[0].trial_id != trials[4].trial_id

    ablation = expand(load_sweep(REPO / "scenarios" / "ablation.yaml"))
    assert len(ablation) == 150 and len({t.trial_id for t in ablation}) == 150
    assert {t.scenario["system"] for t in ablation} == {"hit", "coexistence", "cooperation"}
    assert {t.scenario["human"]["subject"] for t in ablation} == {f"s{i}" for i in range(1, 6)}
    assert sorted({t.scenario["seed"] for t in ablation}) == list(range(10))


def test_list_and_seeds() -> None:
    spec = sweep_from_dict({"base": str(HIT), "grid": {"system": ["hit", "cooperation"]},
                            "list": [{"control.push_force": 20.0}, {"control.push_force": 25}],
                            "seeds": {"start": 3, "count": 2}})
    trials = expand(spec)
    assert len(trials) == 8
    assert spec.swept_keys == ("system", "control.push_force", "seed")
    assert [(t.scenario["system"], t.scenario["control"]["push_force"], t.scenario["seed"]) for t in trials[:4]] == [
        ("hit", 20.0, 3), ("hit", 20.0, 4), ("hit", 25.0, 3), ("hit", 25.0, 4)]


@pytest.mark.parametrize(("data", "message"), [
    ({"base": str(HIT), "gird": {}}, "s.yaml: gird: unknown key; did you mean 'grid'? (got 'gird'; expected one of name, base, grid, list, seeds)"),
    ({"grid": {}}, "s.yaml: base: missing (got null; expected a scenario file path or an inline scenario mapping)"),
    ({"base": "nope.yaml"}, "s.yaml: base: file not found (got 'nope.yaml'; expected a scenario file relative to ."),
    ({"base": str(HIT), "grid": {"system": "hit"}}, "s.yaml: grid.system: not a list of values (got 'hit'; expected a non-empty list)"),
    ({"base": str(HIT), "seeds": [0, -1]}, "s.yaml: seeds[1]: not a seed (got -1; expected an integer >= 0)"),
    ({"base": str(HIT), "seeds": {"start": 0}}, "s.yaml: seeds.count: not a count (got null; expected an integer >= 1)"),
    ({"base": str(HIT), "grid": {"seed": [1]}, "seeds": [0]}, "s.yaml: seeds: seed also swept in grid/list"),
    ({"base": str(HIT), "grid": {"time_limit": [1.0, -1.0]}}, "s.yaml: time_limit: out of range (got -1.0; expected 0.1 <= value <= 3600.0)"),
    ({"base": str(HIT), "grid": {"control.pushforce": [1.0]}}, "s.yaml: control.pushforce: unknown key; did you mean 'push_force'?"),
    ({"base": str(HIT), "grid": {"seed": [1, 1]}}, "s.yaml: grid: trials 0 and 1 resolve to the same scenario"),
])
def test_sweep_errors(data: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        expand(sweep_from_dict(data, "s.yaml"))
    assert str(info.value).startswith(message)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The small sweep on one worker process: what every other way of running it must match."""
    out = tmp_path_factory.mktemp("sweep") / "reference"
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(REPO))
        mp.setenv("PYTHONPATH", os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
        run_sweep(load_sweep(SMALL), out, workers=1, runner=RUNNER)
    return out


def test_workers_agree_and_summary(tmp_path: Path, reference: Path) -> None:
    spec = load_sweep(SMALL)
    rows2 = run_sweep(spec, tmp_path / "w2", workers=2, runner=RUNNER)
    assert len(rows2) == 6 and not any(r["error"] for r in rows2)
    csv1, csv2 = _csv_rows(reference / "results.csv"), _csv_rows(tmp_path / "w2" / "results.csv")
    assert _compared(csv1) == _compared(csv2)  # type: ignore[arg-type]
    assert [r["trial_id"] for r in csv1] == [t.trial_id for t in expand(spec)]
    assert (reference / "summary.md").read_text() == (tmp_path / "w2" / "summary.md").read_text()
    _check_summary_against_csv(reference)
    tex = (reference / "summary.tex").read_text()
    assert "Coexistence Mode &" in tex and "N/A" in tex and "$\\pm$" in tex


def _check_summary_against_csv(out: Path) -> None:
    """Recompute mean ± std per system from results.csv and find it in summary.md."""
    rows = [r for r in _csv_rows(out / "results.csv") if not r["error"]]
    md_lines = (out / "summary.md").read_text().splitlines()
    for system, label in SYSTEM_LABELS.items():
        mine = [r for r in rows if r["system"] == system]
        cells = []
        for key, _, digits in SUMMARY_METRICS:
            values = [float(r[key]) for r in mine if r[key] != ""]
            if not values:
                cells.append("N/A")
                continue
            mean = f"{statistics.fmean(values):.{digits}f}"
            cells.append(f"{mean} ± {statistics.stdev(values):.{digits}f}" if len(values) > 1 else mean)
        assert f"| {label} | " + " | ".join(cells) + " |" in md_lines


def test_error_rows_do_not_stop_the_sweep(tmp_path: Path) -> None:
    spec = sweep_from_dict({"base": {"base": str(HIT), "time_limit": 3.0}, "grid": {"system": ["hit"]},
                            "list": [{"control.push_force": 13.0}, {"control.push_force": 14.0},
                                     {"control.push_force": 20.0}]})
    rows = run_sweep(spec, tmp_path / "e", workers=2, runner=FAKE)
    assert rows[0]["error"].startswith("RuntimeError: fake trial asked to fail [at fake_trial.py:")
    assert rows[0]["system"] == "hit" and rows[0].get("completion_time") is None
    assert rows[1]["error"] == "diverged" and rows[1]["completion_time"] is not None
    assert rows[2]["error"] is None
    md = (tmp_path / "e" / "summary.md").read_text()
    assert "- HIT System: 3 trials, 2 with errors (left out)" in md
    # The summary uses only the clean trial: its mean alone, no spread.
    assert f"| HIT System | {rows[2]['completion_time']:.1f} |" in md
    assert "± 0.0" not in md


def test_out_folder_rules(tmp_path: Path) -> None:
    spec = load_sweep(SMALL)
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "file").write_text("")
    with pytest.raises(ConfigError, match="folder exists and is not empty"):
        run_sweep(spec, tmp_path / "x", workers=0, runner=RUNNER)
    with pytest.raises(ConfigError, match="--workers: must be >= 0"):
        run_sweep(spec, tmp_path / "y", workers=-1, runner=RUNNER)


@pytest.mark.slow
def test_kill_and_resume(tmp_path: Path, reference: Path) -> None:
    ids = [t.trial_id for t in expand(load_sweep(SMALL))]
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "hit_sim.sweep", str(SMALL), "--out", str(out), "--workers", "2",
           "--runner", RUNNER]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "trials").is_dir() and any((out / "trials").glob("*.json")):
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    with pytest.raises(ProcessLookupError):  # the workers exit with their parent
        for _ in range(50):
            os.killpg(proc.pid, 0)
            time.sleep(0.1)
    finished = {p.name: p.stat().st_mtime_ns for p in (out / "trials").glob("*.json")}
    assert 1 <= len(finished) < len(ids), "the kill should land partway"
    assert not (out / "results.csv").exists()

    status = subprocess.run([*cmd, "--resume"], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert status.returncode == 0, status.stderr
    trial_files = sorted(p.name for p in (out / "trials").iterdir())
    assert trial_files == sorted(f"{i}.json" for i in ids)  # every trial once, no temp files left
    for name, mtime in finished.items():  # finished trials were not run again
        assert (out / "trials" / name).stat().st_mtime_ns == mtime
    rows = _csv_rows(out / "results.csv")
    assert [r["trial_id"] for r in rows] == ids
    assert _compared(rows) == _compared(_csv_rows(reference / "results.csv"))  # type: ignore[arg-type]
    record = json.loads((out / "trials" / f"{ids[0]}.json").read_text())
    assert record["overrides"] == {"system": "coexistence", "human.subject": "s1", "seed": 0}


@pytest.mark.slow
def test_ray_executor_same_rows(tmp_path: Path, reference: Path) -> None:
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install hit_sim[ray])")
    spec = load_sweep(SMALL)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        rows = run_sweep(spec, tmp_path / "ray", executor="ray", runner=RUNNER)
    finally:
        ray.shutdown()
    assert _compared(_csv_rows(tmp_path / "ray" / "results.csv")) == _compared(  # type: ignore[arg-type]
        _csv_rows(reference / "results.csv"))  # type: ignore[arg-type]
    assert len(rows) == 6
    assert (tmp_path / "ray" / "summary.md").read_text() == (reference / "summary.md").read_text()


def test_missing_ray_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ConfigError, match=r"Ray is not installed .*pip install hit_sim\[ray\]"):
        run_sweep(load_sweep(SMALL), tmp_path / "r", executor="ray", runner=FAKE)


def test_cli_bad_sweep_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from hit_sim.sweep import main

    bad = tmp_path / "bad.yaml"
    bad.write_text(f"base: {HIT}\ngrid:\n  human.subject: [s1, s9]\n")
    assert main([str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"hit_sim: error: {bad}: human.subject: unknown subject")
    assert main([str(SMALL), "--resume"]) == 2
    assert "--resume: needs the folder to resume" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main([str(SMALL), "--executor", "dask"])
    assert info.value.code == 2
    assert "invalid choice: 'dask'" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_cli_sweep_whose_every_trial_fails_exits_1(tmp_path: Path) -> None:
    sweep = tmp_path / "all_fail.yaml"
    sweep.write_text(f"name: all_fail\nbase: {{base: {HIT}, control: {{push_force: 13.0}}}}\n"
                     "grid: {system: [hit, coexistence]}\nseeds: [0]\n")
    cmd = [sys.executable, "-m", "hit_sim.sweep", str(sweep), "--out", str(tmp_path / "o"), "--workers", "0",
           "--runner", FAKE]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 1, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("hit_sim: error: every trial failed; the first: RuntimeError: fake trial asked to fail")
    assert (tmp_path / "o" / "results.csv").is_file()  # the rows with their errors are still written


def _sweep_file(tmp_path: Path, name: str, forces: list[float], seeds: str = "[0]") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {{base: {HIT}, time_limit: 3.0}}\ngrid: {{system: [hit]}}\n"
                    f"list: [{', '.join(f'{{control.push_force: {f}}}' for f in forces)}]\nseeds: {seeds}\n")
    return path


def _cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hit_sim.sweep", *args], cwd=REPO, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.slow
def test_a_trial_that_kills_its_worker_is_an_error_row(tmp_path: Path) -> None:
    sweep = _sweep_file(tmp_path, "deaths", [15.0, 20.0, 16.0, 21.0, 22.0])
    out = tmp_path / "o"
    proc = _cli(str(sweep), "--out", str(out), "--workers", "2", "--runner", FAKE)
    assert proc.returncode == 0, proc.stderr
    rows = _csv_rows(out / "results.csv")
    assert [r["control.push_force"] for r in rows] == ["15.0", "20.0", "16.0", "21.0", "22.0"]
    assert rows[0]["error"] == ("WorkerLost: the trial's process exited with status 3 before returning a result")
    assert rows[2]["error"] == "WorkerLost: the trial's process was killed by SIGSEGV"
    assert rows[0]["system"] == "hit" and rows[0]["seed"] == "0"  # error rows still say what ran
    assert all(r["error"] == "" and r["completion_time"] for r in (rows[1], rows[3], rows[4]))
    assert "- HIT System: 5 trials, 2 with errors (left out)" in (out / "summary.md").read_text()
    # Resuming runs nothing again: the dead trials are finished, with their errors.
    before = {p.name: p.stat().st_mtime_ns for p in (out / "trials").iterdir()}
    proc = _cli(str(sweep), "--out", str(out), "--workers", "2", "--runner", FAKE, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (out / "trials").iterdir()} == before


@pytest.mark.slow
def test_resume_refuses_another_sweeps_folder(tmp_path: Path) -> None:
    first = _sweep_file(tmp_path, "first", [20.0])
    other = _sweep_file(tmp_path, "other", [21.0])
    out = tmp_path / "o"
    assert _cli(str(first), "--out", str(out), "--workers", "0", "--runner", FAKE).returncode == 0
    kept = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    for sweep, runner, folder in ((other, FAKE, out), (first, RUNNER, out), (first, FAKE, tmp_path)):
        proc = _cli(str(sweep), "--out", str(folder), "--workers", "0", "--runner", runner, "--resume")
        assert proc.returncode == 2
        lines = proc.stderr.splitlines()
        assert len(lines) == 1, proc.stderr
        if folder == out:
            assert lines[0].startswith(f"hit_sim: error: --resume: {out} belongs to another sweep (got 1 trials of "
                                       f"sweep 'first' from {first}; expected this sweep's 1 trials of ")
        else:  # a folder that holds sweep files but is not a sweep's own
            assert lines[0].startswith(f"hit_sim: error: --resume: not a sweep folder (got {tmp_path} without")
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == kept
    assert sorted(p.name for p in tmp_path.iterdir()) == ["first.yaml", "o", "other.yaml"]
    first.write_text(first.read_text().replace("time_limit: 3.0", "time_limit: 4.0"))  # the same file, edited
    proc = _cli(str(first), "--out", str(out), "--workers", "0", "--runner", FAKE, "--resume")
    assert proc.returncode == 2 and proc.stderr.splitlines() == [
        f"hit_sim: error: --resume: {out} was written by {first} as it was then (got trials that resolve to other "
        "scenarios; expected this sweep's 1 trials: a file it reads, the sweep or a base: scenario, was edited "
        "since; run it into a new folder)"]


@pytest.mark.slow
def test_trial_records_are_validated_before_reuse(tmp_path: Path) -> None:
    sweep = _sweep_file(tmp_path, "records", [20.0, 21.0, 22.0])
    out = tmp_path / "o"
    assert _cli(str(sweep), "--out", str(out), "--workers", "0", "--runner", FAKE).returncode == 0
    full = _csv_rows(out / "results.csv")
    ids = [r["trial_id"] for r in full]
    (out / "trials" / f"{ids[0]}.json").write_text(json.dumps({"trial_id": ids[0]}))
    record = json.loads((out / "trials" / f"{ids[1]}.json").read_text())
    record["scenario"]["seed"] = 7  # someone else's trial under this trial's name ...
    record["digest"] = record_digest(record)  # ... with a digest of its own
    (out / "trials" / f"{ids[1]}.json").write_text(json.dumps(record))
    (out / "trials" / f"{ids[2]}.json").write_text("{not json")
    proc = _cli(str(sweep), "--out", str(out), "--workers", "0", "--runner", FAKE, "--resume")
    assert proc.returncode == 0, proc.stderr
    warnings = proc.stderr.splitlines()
    assert len(warnings) == 3 and all(w.startswith("hit_sim: warning: ") for w in warnings)
    assert "(it has no digest); running it again" in warnings[0]
    assert "(its scenario is not this trial's)" in warnings[1]
    assert "(not a JSON object)" in warnings[2]
    assert _compared(_csv_rows(out / "results.csv")) == _compared(full)  # type: ignore[arg-type]


def test_resume_trusts_no_field_of_a_record(tmp_path: Path) -> None:
    """Records whose overrides are not the trial's, whose numbers are text or NaN, run again with a
    warning each (they were tracebacks, or NaN taken silently); a folder where a record should be is
    one line, exit 2, before any trial."""
    sweep = _sweep_file(tmp_path, "fields", [20.0, 21.0, 22.0])
    out = tmp_path / "o"
    assert _cli(str(sweep), "--out", str(out), "--workers", "0", "--runner", FAKE).returncode == 0
    full = _csv_rows(out / "results.csv")
    ids = [r["trial_id"] for r in full]
    for trial_id, change in zip(ids, ({"overrides": "x"}, {"completion_time": "fast"}, {"failures": math.nan}),
                                strict=True):
        path = out / "trials" / f"{trial_id}.json"
        record = json.loads(path.read_text())
        if "overrides" in change:
            record.update(change)
        else:
            record["metrics"].update(change)
        if not any(isinstance(v, float) and math.isnan(v) for v in change.values()):
            record["digest"] = record_digest(record)  # the digest agrees: the field's own check refuses it
        path.write_text(json.dumps(record))
    proc = _cli(str(sweep), "--out", str(out), "--workers", "0", "--runner", FAKE, "--resume")
    assert proc.returncode == 0, proc.stderr
    warnings = proc.stderr.splitlines()
    assert len(warnings) == 3 and all(w.startswith("hit_sim: warning: ") for w in warnings), warnings
    assert "(its overrides are not this trial's)" in warnings[0]
    assert "(metric completion_time is 'fast', not a finite number >= 0)" in warnings[1]
    assert "(it holds what JSON cannot)" in warnings[2]
    assert _compared(_csv_rows(out / "results.csv")) == _compared(full)  # type: ignore[arg-type]
    huge = out / "trials" / f"{ids[1]}.json"  # a record far larger than a sweep writes: not read whole
    huge.write_bytes(b'{"trial_id": "' + b"x" * (2**20 + 10) + b'"}')
    proc = _cli(str(sweep), "--out", str(out), "--workers", "0", "--runner", FAKE, "--resume")
    assert proc.returncode == 0 and "(not a JSON object); running it again" in proc.stderr, proc.stderr
    record = out / "trials" / f"{ids[0]}.json"
    record.unlink()
    record.mkdir()
    before = sorted(p.name for p in (out / "trials").iterdir())
    proc = _cli(str(sweep), "--out", str(out), "--workers", "0", "--runner", FAKE, "--resume")
    assert proc.returncode == 2 and proc.stderr.splitlines() == [
        f"hit_sim: error: --out: {record} is not a file (expected a trial's record, or nothing, there)"]
    assert sorted(p.name for p in (out / "trials").iterdir()) == before


def test_fuzzed_records_are_refused_in_one_line_or_rerun(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Three hundred seeded damages of a finished sweep's records (bytes flipped or cut, fields
    retyped; half of the retyped with a digest made to agree, as a deliberate edit): every
    --resume either reruns what is damaged, giving the sweep's own rows again, or refuses in one
    line; an edit with an agreeing digest may stand (a number within its range), never as a
    traceback."""
    import hit_sim.study.figures
    import tests.data.fake_trial
    from hit_sim.errors import OutputError

    monkeypatch.setattr(hit_sim.study.figures, "write_sweep_figure", lambda rows, path: None)  # not under test
    monkeypatch.setattr(tests.data.fake_trial.time, "sleep", lambda s: None)
    sweep = load_sweep(_sweep_file(tmp_path, "fuzz", [20.0, 21.0]))
    out = tmp_path / "o"
    full = _compared(run_sweep(sweep, out, workers=0, runner=FAKE))
    good = {p: p.read_bytes() for p in sorted((out / "trials").glob("*.json"))}
    rng = np.random.default_rng(29)
    reran = 0
    for _ in range(300):
        path = list(good)[int(rng.integers(len(good)))]
        raw = bytearray(good[path])
        kind, edited = rng.integers(3), False
        if kind == 0:
            for i in rng.integers(0, len(raw), rng.integers(1, 8)):
                raw[i] = int(rng.integers(32, 127))
        elif kind == 1:
            raw = raw[: int(rng.integers(0, len(raw)))]
        else:
            record = json.loads(raw)
            where = record["metrics"] if rng.random() < 0.5 else record
            key = str(rng.choice(sorted(where)))
            where[key] = [None, "x", -1, 1e308, [1], {"a": 1}][int(rng.integers(6))]
            edited = bool(rng.random() < 0.5)
            if edited:  # an edit, its digest made to agree: no digest finds it
                record["digest"] = record_digest(record)
            raw = bytearray(json.dumps(record).encode())
        path.write_bytes(bytes(raw))
        try:
            with np.errstate(over="ignore"):  # an edited 1e308 overflows the summary's squares: fine
                rows = run_sweep(sweep, out, workers=0, runner=FAKE, resume=True)
        except (ConfigError, OutputError) as exc:
            assert "\n" not in str(exc)
        else:
            reran += path.read_bytes() != bytes(raw)
            # Damage is rerun (or left the content as it was); an edit may stand, but never as a traceback.
            assert edited or _compared(rows) == full
        for p, b in good.items():
            p.write_bytes(b)
    assert reran > 50


def test_sweep_level_failures_are_one_line(tmp_path: Path) -> None:
    """What stops a whole sweep is one line, not a traceback: a file size limit (as a full disk),
    its folder deleted while it runs, and trial processes that cannot start (MUJOCO_GL set to no
    backend: found before anything is written)."""
    import resource

    sweep = _sweep_file(tmp_path, "fail", [20.0, 21.0], seeds="{start: 0, count: 4}")

    def small_files() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (1024, 1024))

    out = tmp_path / "small"
    proc = subprocess.run([sys.executable, "-m", "hit_sim.sweep", str(sweep), "--out", str(out), "--workers", "1",
                           "--runner", FAKE], cwd=REPO, capture_output=True, text=True, timeout=120,
                          preexec_fn=small_files)
    assert proc.returncode == 1 and proc.stderr.splitlines() == [
        f"hit_sim: error: the sweep cannot write {out} (File too large)"], proc.stderr

    out = tmp_path / "gone"
    cmd = [sys.executable, "-m", "hit_sim.sweep", str(sweep), "--out", str(out), "--workers", "1", "--runner", FAKE]
    first = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not any((out / "trials").glob("*.json")) if (out / "trials").is_dir() else True:
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.005)
    import shutil

    shutil.rmtree(out)
    _, stderr = first.communicate(timeout=120)
    assert first.returncode == 1 and len(stderr.splitlines()) == 1, stderr
    assert stderr.startswith(f"hit_sim: error: the sweep cannot write {out}"), stderr

    out = tmp_path / "gl"
    proc = subprocess.run(cmd[:5] + [str(out)] + cmd[6:], cwd=REPO, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "MUJOCO_GL": "bogus"})
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert "the trial processes cannot import hit_sim.trial (RuntimeError: invalid value for environment " \
           "variable MUJOCO_GL: bogus" in proc.stderr
    assert not out.exists()


def test_duplicate_trials_are_found_by_their_resolved_scenario() -> None:
    with pytest.raises(ConfigError, match=r"s.yaml: grid: trials 0 and 1 resolve to the same scenario "
                                          r"\(got time_limit=3, seed=0 and time_limit=3.0, seed=0;"):
        expand(sweep_from_dict({"base": str(HIT), "grid": {"time_limit": [3, 3.0]}}, "s.yaml"))
    with pytest.raises(ConfigError, match="resolve to the same scenario"):  # a list entry equal to the base
        expand(sweep_from_dict({"base": str(HIT), "list": [{"control.push_force": 30.0}, {}]}, "s.yaml"))


def test_a_nan_commanding_system_is_a_diverged_error_row(tmp_path: Path) -> None:
    spec = sweep_from_dict({"base": {"base": str(HIT), "time_limit": 3.0, "output": {"figures": False}},
                            "grid": {"system": ["tests.data.bad_plugins:NanSystem", "coexistence"]}})
    rows = run_sweep(spec, tmp_path / "nan", workers=0, runner=RUNNER)
    assert rows[0]["error"] == "diverged" and rows[0]["termination"] == "diverged"
    assert rows[0]["sim_time"] < 1.0  # it commands NaN from 0.5 s on
    assert rows[1]["error"] is None and rows[1]["termination"] == "time_limit"


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_signals_stop_a_sweep_with_one_line(tmp_path: Path, sig: int) -> None:
    sweep = _sweep_file(tmp_path, "sig", [20.0], seeds="{start: 0, count: 8}")
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "hit_sim.sweep", str(sweep), "--out", str(out), "--workers", "2", "--runner", FAKE]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 60
    while not any((out / "trials").glob("*.json")) if (out / "trials").is_dir() else True:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.005)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 128 + sig
    assert stderr.splitlines() == [f"hit_sim: interrupted by {signal.Signals(sig).name}; finished trials are in "
                                   f"{out / 'trials'}, continue with --resume --out {out}"]
    with pytest.raises(ProcessLookupError):  # its trial processes are gone with it
        for _ in range(50):
            os.killpg(proc.pid, 0)
            time.sleep(0.1)
    left = sorted(p.name for p in out.rglob("*"))
    assert not [n for n in left if n.endswith(".tmp")] and "results.csv" not in left
    assert 1 <= len(list((out / "trials").iterdir())) < 8
    resumed = _cli(*cmd[3:], "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert len(_csv_rows(out / "results.csv")) == 8


def _free_ports(n: int) -> list[int]:
    import socket

    sockets = [socket.socket() for _ in range(n)]
    try:
        for s in sockets:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()


@pytest.fixture(scope="module")
def ray_cluster() -> Any:
    """A local Ray cluster started as a user would (``ray start --head``), stopped afterwards.

    ``--block`` keeps ``ray start`` in the foreground: SIGTERM to it stops the node it
    started (and nothing else: every port is its own, ``ray stop`` is not used). The
    whole process group is killed as a fallback, and the test waits at most 60 s for it.
    """
    import shutil
    import tempfile

    pytest.importorskip("ray", reason="Ray is not installed (pip install hit_sim[ray])")
    ray_bin = shutil.which("ray", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ["PATH"]]))
    if ray_bin is None:
        pytest.skip("the ray command is not installed")
    temp = tempfile.mkdtemp(prefix="hsray", dir="/tmp")  # (Ray's socket paths must stay short)
    head, dash, agent, agent_grpc, runtime, metrics = _free_ports(6)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
           "RAY_USAGE_STATS_ENABLED": "0"}
    proc = subprocess.Popen(
        [ray_bin, "start", "--head", "--block", f"--port={head}", "--num-cpus=2", f"--temp-dir={temp}",
         "--include-dashboard=false", f"--dashboard-port={dash}",
         f"--dashboard-agent-listen-port={agent}", f"--dashboard-agent-grpc-port={agent_grpc}",
         f"--runtime-env-agent-port={runtime}", f"--metrics-export-port={metrics}", "--disable-usage-stats"],
        env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    address = f"127.0.0.1:{head}"
    try:
        deadline = time.monotonic() + 90
        while not list(Path(temp).glob("session_*/sockets/raylet")):  # the node is up
            assert proc.poll() is None, "ray start --head failed"
            assert time.monotonic() < deadline, "ray start --head did not come up within 90 s"
            time.sleep(0.2)
        yield address
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pass
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                os.killpg(proc.pid, signal.SIGKILL if time.monotonic() > deadline - 20 else 0)
            except ProcessLookupError:
                break  # every process of the cluster is gone
            time.sleep(0.2)
        with pytest.raises(ProcessLookupError):
            os.killpg(proc.pid, 0)
        shutil.rmtree(temp, ignore_errors=True)


@pytest.mark.slow
def test_ray_cluster_rows_match_the_process_pool(tmp_path: Path, reference: Path, ray_cluster: str) -> None:
    out = tmp_path / "ray"
    proc = _cli(str(SMALL), "--out", str(out), "--executor", "ray", "--ray-address", ray_cluster,
                "--runner", RUNNER, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert _compared(_csv_rows(out / "results.csv")) == _compared(  # type: ignore[arg-type]
        _csv_rows(reference / "results.csv"))  # type: ignore[arg-type]
    assert (out / "summary.md").read_text() == (reference / "summary.md").read_text()


@pytest.mark.slow
def test_a_trial_that_kills_its_ray_worker_is_an_error_row(tmp_path: Path, ray_cluster: str) -> None:
    sweep = _sweep_file(tmp_path, "raydeath", [15.0, 20.0])
    out = tmp_path / "o"
    proc = _cli(str(sweep), "--out", str(out), "--executor", "ray", "--ray-address", ray_cluster,
                "--runner", FAKE, timeout=240)
    assert proc.returncode == 0, proc.stderr
    rows = _csv_rows(out / "results.csv")
    assert rows[0]["error"].startswith("WorkerLost: the trial's Ray task failed (")
    assert rows[0]["system"] == "hit" and rows[1]["error"] == "" and rows[1]["completion_time"]


def test_process_executor_arguments_are_config_errors() -> None:
    from hit_sim.study.executors.process import ProcessExecutor

    with pytest.raises(ConfigError, match=r"^ProcessExecutor needs workers >= 1 \(got 0\)$"):
        ProcessExecutor(workers=0)
    with pytest.raises(ConfigError, match=r"^start_method must be 'forkserver' or 'spawn' \(got 'fork'\)$"):
        ProcessExecutor(workers=1, start_method="fork")


@pytest.mark.parametrize("second", ["fresh", "resume"])
def test_one_sweep_writer_per_folder(tmp_path: Path, second: str) -> None:
    """A second sweep into a folder another live sweep writes (started fresh, or as --resume) is
    refused in one line, exit 2, and writes nothing; the first's trials are each written once."""
    sweep = _sweep_file(tmp_path, "lock", [20.0], seeds="{start: 0, count: 8}")
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "hit_sim.sweep", str(sweep), "--out", str(out), "--workers", "1", "--runner", FAKE]
    first = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "sweep.json").exists():
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.005)
    extra = ["--resume"] if second == "resume" else []
    proc = _cli(*cmd[3:], *extra)
    assert first.poll() is None, "the first sweep ended before the second could meet it"
    assert proc.returncode == 2 and proc.stderr.splitlines() == [
        f"hit_sim: error: --out: another hit_sim sweep is writing {out} (got its lock .hit_sim-sweep.lock; "
        "expected one sweep writer per folder)"], proc.stderr
    assert first.wait(timeout=120) == 0, first.communicate()
    assert len(_csv_rows(out / "results.csv")) == 8
    assert _cli(*cmd[3:], "--resume").returncode == 0  # the lock died with the first: a resume runs (nothing left)


def test_two_fresh_sweeps_started_together_run_each_trial_once(tmp_path: Path) -> None:
    """Started at the same moment, one of two fresh sweeps into one folder runs the trials; the
    other is refused (the lock, or the folder the first has filled), and no record is written twice."""
    sweep = _sweep_file(tmp_path, "pair", [20.0], seeds="{start: 0, count: 6}")
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "hit_sim.sweep", str(sweep), "--out", str(out), "--workers", "1", "--runner", FAKE]
    procs = [subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outcomes = sorted((p.wait(timeout=120), p.communicate()[1]) for p in procs)
    assert [rc for rc, _ in outcomes] == [0, 2], outcomes
    refusal = outcomes[1][1].splitlines()
    assert len(refusal) == 1 and ("another hit_sim sweep is writing" in refusal[0]
                                  or "folder exists and is not empty" in refusal[0]), refusal
    assert len(_csv_rows(out / "results.csv")) == 6


@pytest.mark.parametrize("link", ["empty", "dangling", "previous"])
def test_a_symlinked_out_is_resolved_or_refused_before_any_trial(tmp_path: Path, link: str) -> None:
    """``--out`` a symbolic link: to a folder, the run goes there (the link then names the results);
    to nothing, one line and exit 2 before the trial; to a previous run, that run is replaced as a
    previous run's folder is."""
    real = tmp_path / "real"
    if link == "empty":
        real.mkdir()
    elif link == "previous":
        first = subprocess.run([sys.executable, "-m", "hit_sim.run", "hit", "--out", str(real), "--set",
                                "time_limit=0.5", "--set", "output.figures=false"], cwd=REPO,
                               capture_output=True, text=True, timeout=300)
        assert first.returncode == 0, first.stderr
    out = tmp_path / "out"
    out.symlink_to(real)
    proc = subprocess.run([sys.executable, "-m", "hit_sim.run", "hit", "--out", str(out), "--set", "time_limit=0.5",
                           "--set", "output.figures=false"], cwd=REPO, capture_output=True, text=True, timeout=300)
    hidden = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    if link == "dangling":
        assert proc.returncode == 2 and proc.stderr.splitlines() == [
            f"hit_sim: error: --out: {out} is a symbolic link to {real}, which does not exist (expected a folder, "
            "or a link to an existing one)"], proc.stderr
        assert not real.exists() and hidden == []
        return
    assert proc.returncode == 0, proc.stderr
    assert out.is_symlink() and (real / "metrics.json").is_file() and hidden == []
    assert json.loads((out / "metrics.json").read_text())["sim_time"] == pytest.approx(0.5, abs=0.04)


def test_a_bad_executor_option_writes_nothing(tmp_path: Path) -> None:
    """``--ray-address`` with the process executor, or an address where nothing answers, is refused
    before the folder is made, so the corrected command runs into the same folder."""
    sweep = _sweep_file(tmp_path, "opt", [20.0])
    out = tmp_path / "o"
    proc = _cli(str(sweep), "--out", str(out), "--ray-address", "auto", "--runner", FAKE)
    assert proc.returncode == 2 and proc.stderr.splitlines() == [
        "hit_sim: error: --ray-address: only with --executor ray (got 'auto'; expected no address)"]
    assert not out.exists()
    started = time.monotonic()
    proc = _cli(str(sweep), "--out", str(out), "--executor", "ray", "--ray-address", "127.0.0.1:1", "--runner", FAKE)
    assert proc.returncode == 2 and proc.stderr.splitlines() == [
        "hit_sim: error: --ray-address: nothing answers at 127.0.0.1:1 (Connection refused; expected the address "
        "of a running Ray cluster, as `ray start --head` prints it)"], proc.stderr
    assert time.monotonic() - started < 60 and not out.exists()  # it hung for minutes, and left a folder
    assert _cli(str(sweep), "--out", str(out), "--workers", "0", "--runner", FAKE).returncode == 0
