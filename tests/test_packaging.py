"""The built wheel works from anywhere: it carries the assets and the shipped scenarios, and a trial,
a user's scenario that inherits a shipped one by name, and the Gymnasium face run from a folder
outside the clone, with hit_sim imported from the wheel."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _copy_source(dst: Path) -> None:
    """The clone's tracked files (or, outside git, its tree without build outputs) into ``dst``."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True)
    if listed.returncode == 0 and listed.stdout:
        for name in listed.stdout.decode().split("\0"):
            if name and (REPO / name).is_file():
                (dst / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(REPO / name, dst / name)
    else:
        shutil.copytree(REPO, dst, dirs_exist_ok=True, ignore=shutil.ignore_patterns(
            ".git", "runs", "build", "dist", "*.egg-info", "__pycache__", ".venv*"))


@pytest.mark.slow
def test_wheel_runs_a_trial_outside_the_clone(tmp_path: Path) -> None:
    pytest.importorskip("pip", reason="builds and installs the wheel with this environment's pip (the README's "
                                      "python -m venv has it; a uv-made environment may not)")
    src, dist, venv, work = (tmp_path / n for n in ("src", "dist", "venv", "work"))
    for folder in (src, work):
        folder.mkdir()
    _copy_source(src)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", dist, src],
                   check=True, capture_output=True)
    (wheel,) = dist.glob("hit_sim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for shipped in ("hit_sim/_data/assets/ur5e_handE/ur5e_handE.xml", "hit_sim/_data/assets/connectors/male.obj",
                    "hit_sim/_data/scenarios/hit.yaml", "hit_sim/_data/scenarios/ablation.yaml"):
        assert shipped in names, f"{shipped} missing from {wheel.name}"

    # A fresh environment holding the wheel alone; its dependencies are this environment's, seen through a
    # path file (which does not run this environment's own path files, so an editable hit_sim stays out).
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", venv], check=True)
    py = venv / "bin" / "python"
    inner = Path(subprocess.run([py, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                                check=True, capture_output=True, text=True).stdout.strip())
    (inner / "outer_deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index", "-q", wheel],
                   check=True, capture_output=True)

    (work / "mine.yaml").write_text("base: hit.yaml\ntime_limit: 3.0\noutput: {figures: false}\n")
    env = {"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin"}
    run = subprocess.run([py, "-m", "hit_sim.run", "mine.yaml", "--out", "out"], cwd=work, env=env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    metrics = json.loads((work / "out" / "metrics.json").read_text())
    assert metrics["system"] == "hit" and metrics["sim_time"] == pytest.approx(3.0, abs=0.01)

    probe = ("import gymnasium, hit_sim.env; "
             "env = gymnasium.make('hit_sim/Assembly-v0', scenario='cooperation', overrides=['time_limit=1.0']); "
             "obs, info = env.reset(seed=0); print(hit_sim.__file__); print(env.unwrapped.scenario.system)")
    face = subprocess.run([py, "-c", probe], cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert face.returncode == 0, face.stderr
    where, system = face.stdout.split()[-2:]
    assert Path(where).is_relative_to(inner) and system == "cooperation"
    named = subprocess.run([py, "-m", "hit_sim.run", "hit", "--out", "named", "--set", "time_limit=1.0",
                            "--set", "output.figures=false"], cwd=work, env=env, capture_output=True, text=True,
                           timeout=600)
    assert named.returncode == 0, named.stderr


def test_ci_runs_the_readmes_test_command_verbatim() -> None:
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    quickstart = readme.split("## Quickstart", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    run_main, run_tests = quickstart.strip().splitlines()  # exactly two commands
    assert "hit_sim.run default" in run_main and "python -m venv .venv" in run_main
    assert "pip check" in run_tests and run_tests.endswith("python -m pytest -q")
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert run_tests in ci and ci[ci.index(run_tests) - 1] == "rm -rf .venv"  # a fresh environment


def test_the_readme_is_a_users_document_under_16_kb() -> None:
    """The README stays the users' document: under 16 kB, with the sections a user reads in order;
    the study tables and the modelling notes live in docs/."""
    readme = (REPO / "README.md").read_bytes()
    assert len(readme) < 16_000, f"README.md is {len(readme)} bytes"
    headings = [line[3:] for line in readme.decode("utf-8").splitlines() if line.startswith("## ")]
    assert headings[:2] == ["Quickstart", "What a trial is"] and "What hit_sim promises" in headings
    assert headings[-2].startswith("Results") and headings[-1] == "Layout"
