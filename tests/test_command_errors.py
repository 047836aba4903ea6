"""The small commands (``scenario``, ``bench``, ``view``) answer bad input with one line and exit
status 2, and ``scenario -o`` writes its file whole or not at all."""

from __future__ import annotations

from pathlib import Path

import pytest

from hit_sim import bench, scenario, view


@pytest.mark.parametrize(("main", "argv"), [
    (scenario.main, ["--bogus"]),
    (scenario.main, []),  # neither a file nor --reference
    (bench.main, ["--bogus"]),
    (view.main, ["--bogus"]),
    (view.main, []),  # no scenario
], ids=["scenario-flag", "scenario-nothing", "bench-flag", "view-flag", "view-nothing"])
def test_a_usage_error_is_one_line_and_status_2(main, argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:  # noqa: ANN001
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hit_sim: error: ")


def test_scenario_output_into_a_missing_folder_is_refused_in_one_line(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "missing" / "reference.yaml"
    assert scenario.main(["--reference", "-o", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and str(out) in err[0] and "No such file or directory" in err[0]
    assert not (tmp_path / "missing").exists()


def test_scenario_output_is_written_whole(tmp_path: Path) -> None:
    out = tmp_path / "reference.yaml"
    assert scenario.main(["--reference", "-o", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == scenario.reference_yaml()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reference.yaml"]  # no partial file left


def test_a_scenario_file_is_read_no_further_than_its_size_limit(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """A file larger than MAX_YAML_BYTES is refused in one line before it is parsed (``/dev/zero``
    used to be read until the memory ran out)."""
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * scenario.MAX_YAML_BYTES + "\n", encoding="utf-8")
    sources = [big] + ([Path("/dev/zero")] if Path("/dev/zero").exists() else [])
    for source in sources:
        assert scenario.main([str(source)]) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and "too large" in err[0] and str(source) in err[0]


def _sweep_folder(tmp_path: Path, results: bytes | str, sweep: str | None = None) -> Path:
    folder = tmp_path / "run"
    folder.mkdir()
    raw = results.encode("utf-8") if isinstance(results, str) else results
    (folder / "results.csv").write_bytes(raw)
    if sweep is not None:
        (folder / "sweep.json").write_text(sweep, encoding="utf-8")
    return folder


_ROW = {"system": "hit", "human.subject": "s1", "seed": "0", "completion_time": "80.0", "automated_path": "3.0",
        "guided_path": "0.5", "human_force": "0.4", "human_energy": "5.0", "failures": "0"}


def _csv(rows: list[dict[str, str]]) -> str:
    head = list(rows[0])
    return "\n".join([",".join(head), *(",".join(r[k] for k in head) for r in rows)]) + "\n"


@pytest.mark.parametrize("case", ["binary", "garbage", "non-numeric", "sweep.json a list", "sweep.json broken"])
def test_findings_refuses_a_damaged_sweep_folder_in_one_line(case: str, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    from hit_sim import findings

    if case == "binary":
        folder = _sweep_folder(tmp_path, bytes(range(256)) * 8)
    elif case == "garbage":
        folder = _sweep_folder(tmp_path, "a,b\n1,2\n")
    elif case == "non-numeric":
        folder = _sweep_folder(tmp_path, _csv([_ROW, {**_ROW, "seed": "1", "human_force": "strong"}]))
    elif case == "sweep.json a list":
        folder = _sweep_folder(tmp_path, _csv([_ROW]), "[1, 2]")
    else:
        folder = _sweep_folder(tmp_path, _csv([_ROW]), '{"trials": [')
    assert findings.main([str(folder)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hit_sim: error: ")
    if case == "non-numeric":
        assert "line 3" in err[0] and "human_force" in err[0] and "strong" in err[0]


def test_findings_reads_a_sweep_that_has_a_failed_trial(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Empty metric cells (a trial that failed) are a sweep's own: read, not refused."""
    from hit_sim import findings

    failed = {**_ROW, "seed": "1", **{k: "" for k in ("completion_time", "automated_path", "guided_path",
                                                        "human_force", "human_energy", "failures")}}
    folder = _sweep_folder(tmp_path, _csv([_ROW, failed]))
    assert findings.main([str(folder)]) == 0
    assert "HIT System" in capsys.readouterr().out


def test_scenario_output_under_a_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "afile").write_text("x")
    out = tmp_path / "afile" / "x.yaml"
    assert scenario.main(["--reference", "-o", str(out)]) == 2  # was a 27-line NotADirectoryError
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"hit_sim: error: -o: cannot write '{out}' (got "), err


def test_a_sweep_read_as_a_scenario_and_back_says_which_it_is(capsys: pytest.CaptureFixture[str]) -> None:
    from hit_sim import sweep

    assert scenario.main(["ablation"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "grid: unknown key; this is a sweep file: run it with python -m hit_sim.sweep" in err[0]
    assert sweep.main(["hit", "--out", "/nonexistent/never"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "unknown key; this is a scenario file: run it with python -m hit_sim.run" in err[0], err


def _sweep_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(("text", "message"), [
    ("base: hit\nseeds: {start: 0, count: 100000000}\n",
     "seeds.count: too many trials (got 100000000; expected at most 100000 trials in one sweep)"),
    ("base: hit\ngrid:\n  human.variation: [" + ", ".join(f"0.{i:03d}" for i in range(400)) + "]\n"
     "  time_limit: [" + ", ".join(str(10 + i) for i in range(300)) + "]\nseeds: [0, 1]\n",
     "grid: too many trials (got '240000 trials (grid x list x seeds)'; expected at most 100000"),
    ("base: hit\ntime_limit: 30\ngrid: {seed: [0, 1]}\n",
     "time_limit: unknown key; a scenario key at a sweep's top level: put it under base: (or sweep it in grid:)"),
], ids=["seeds", "grid", "scenario-key"])
def test_a_sweep_too_large_or_misshapen_is_refused_before_it_expands(text: str, message: str, tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """10^8 seeds expanded for minutes and then ran out of memory; the limit is checked on the counts."""
    from hit_sim import sweep

    assert sweep.main([str(_sweep_file(tmp_path, text)), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("runner", "message"), [
    ("nomod:f", "--runner: cannot import module 'nomod'"),
    ("garbage", "--runner: malformed import path 'garbage'"),
    ("os:sep", "--runner: 'os:sep' cannot be called as f(scenario, progress=None)"),
    ("os:getcwd", "--runner: 'os:getcwd' cannot be called as f(scenario, progress=None)"),
])
def test_a_bad_runner_is_refused_before_the_sweep_writes(runner: str, message: str, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    """It wrote a whole sweep of error rows and exited 1."""
    from hit_sim import sweep

    path = _sweep_file(tmp_path, "base: {base: hit, time_limit: 1}\nseeds: [0, 1]\n")
    assert sweep.main([str(path), "--out", str(tmp_path / "out"), "--workers", "0", "--runner", runner]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hit_sim: error: " + message), err
    assert not (tmp_path / "out").exists()


def test_resume_into_a_folder_that_does_not_exist_is_refused(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    """A typo in --out started a fresh sweep."""
    from hit_sim import sweep

    path = _sweep_file(tmp_path, "base: {base: hit, time_limit: 1}\nseeds: [0]\n")
    out = tmp_path / "nosuch"
    assert sweep.main([str(path), "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--resume: nothing to resume" in err[0] and "no such folder" in err[0], err
    assert not out.exists()


@pytest.mark.parametrize("argv", [["--reference", "hit"], ["--reference", "--set", "time_limit=5"]],
                         ids=["file", "set"])
def test_scenario_reference_with_a_file_or_an_override_is_refused(argv: list[str],
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """Both were ignored: the plain reference was printed with exit status 0."""
    with pytest.raises(SystemExit) as exc:
        scenario.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--reference prints the defaults and takes no FILE or --set (got " in err[0], err


@pytest.mark.parametrize("command", ["run", "sweep", "record", "render"])
def test_an_empty_out_path_is_refused(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    """``--out ""`` was the current folder."""
    import importlib

    main = importlib.import_module(f"hit_sim.{command}").main
    with pytest.raises(SystemExit) as exc:
        main(["hit", "--out", ""])
    assert exc.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert err == ["hit_sim: error: argument --out: empty path (got ''; expected a file or folder name)"], err


def test_findings_names_what_it_was_given(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A results.csv named itself was 'results.csv: file not found'; a header-only one was '0 rows without
    the columns' that it had."""
    from hit_sim import findings

    folder = tmp_path / "sw"
    folder.mkdir()
    (folder / "results.csv").write_text("trial_id,system,completion_time,automated_path,guided_path,human_force,"
                                        "human_energy,failures\n", encoding="utf-8")
    cases = {
        str(folder / "results.csv"): f"not a sweep's output folder (got a file; give its folder, {folder};",
        str(tmp_path / "nosuch"): "not a sweep's output folder (got no such folder;",
        str(tmp_path): "not a sweep's output folder (got a folder without results.csv;",
        str(folder): "results.csv: no trials (got the header only; expected a row per finished trial)",
    }
    for arg, message in cases.items():
        assert findings.main([arg]) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and message in err[0], (arg, err)
