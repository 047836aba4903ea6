"""`python -m hit_sim.run ... --video`: the mp4 of a real trial, and video never changes results."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

pytestmark = pytest.mark.slow  # whole trials

REPO = Path(__file__).resolve().parents[1]
ARGS = ["--seed", "2", "--set", "time_limit=2.0", "--set", "output.width=160", "--set", "output.height=120"]


def _run(out: Path, *extra: str) -> dict:
    cmd = [sys.executable, "-m", "hit_sim.run", str(REPO / "scenarios" / "hit.yaml"), "--out", str(out), *ARGS,
           *extra]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "metrics.json").read_text())


def test_video_has_the_expected_frames_and_leaves_metrics_alone(tmp_path: Path) -> None:
    with_video = _run(tmp_path / "v", "--video")
    without = _run(tmp_path / "n")
    assert with_video == without
    frames = np.stack(list(iio.imiter(tmp_path / "v" / "video.mp4")))
    assert abs(len(frames) - 2.0 * 30) <= 1
    assert frames.shape[1:] == (120, 320, 3)  # top and side views side by side
    assert frames.std() > 5.0  # not blank
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.5  # the scene moves
    assert not (tmp_path / "n" / "video.mp4").exists()
