"""The live viewer, used as a person would: under a virtual X display, with synthetic mouse input."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def test_viewer_without_display_exits_2_with_one_line(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "hit_sim.view", "scenarios/hit.yaml", "--out", str(tmp_path / "o")],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "hit_sim: error: no display: DISPLAY is not set (run on a desktop, under Xvfb, or render offscreen "
        "with python -m hit_sim.run --video)"]
    assert not (tmp_path / "o").exists()


def test_viewer_rejects_a_bad_scenario_before_opening(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "hit_sim.view", "scenarios/hit.yaml", "--set", "time_limit=-1"],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "time_limit" in proc.stderr


def _free_display() -> int:
    for n in range(60, 100):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists():
            return n
    pytest.skip("no free X display number")


def _wait_for_window(env: dict[str, str], timeout_s: float) -> str:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        out = subprocess.run(["xdotool", "search", "--name", "MuJoCo"], env=env, capture_output=True, text=True)
        if out.stdout.strip():
            return out.stdout.split()[0]
        time.sleep(0.2)
    raise AssertionError("the viewer window did not appear")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("Xvfb") is None or shutil.which("xdotool") is None,
                    reason="needs Xvfb and xdotool (Debian packages xvfb, xdotool; .ci/run installs them)")
def test_viewer_shows_the_cell_and_the_dragged_wrist_is_recorded(tmp_path: Path) -> None:
    from PIL import ImageGrab

    n = _free_display()
    xvfb = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    env = {**os.environ, "DISPLAY": f":{n}"}
    out = tmp_path / "run"
    viewer = None
    try:
        time.sleep(1.0)
        viewer = subprocess.Popen([sys.executable, "-m", "hit_sim.view", "scenarios/hit.yaml", "--drive",
                                   "--set", "time_limit=8", "--out", str(out)], cwd=REPO, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        window = _wait_for_window(env, 60.0)
        time.sleep(2.0)  # a few frames drawn
        geometry = subprocess.run(["xdotool", "getwindowgeometry", "--shell", window], env=env,
                                  capture_output=True, text=True).stdout
        g = dict(line.split("=") for line in geometry.split())
        x, y, w, h = int(g["X"]), int(g["Y"]), int(g["WIDTH"]), int(g["HEIGHT"])
        shot = np.asarray(ImageGrab.grab(xdisplay=f":{n}"))[y:y + h, x:x + w, :3].astype(int)
        # The cell is there: the wooden table top covers a good part of the view, and the view is not blank.
        r, gr, b = shot[..., 0], shot[..., 1], shot[..., 2]
        table = (r > 150) & (r - b > 40) & (gr > 110) & (gr < r)
        assert table.mean() > 0.1, f"table covers {table.mean():.3f} of the window"
        assert shot.std() > 20.0
        # Drag the (preselected) wrist: Ctrl + right button, 200 px to the right.
        xdo = ["xdotool"]
        subprocess.run([*xdo, "mousemove", str(x + w // 2), str(y + h // 2)], env=env, check=True)
        subprocess.run([*xdo, "keydown", "ctrl", "mousedown", "3"], env=env, check=True)
        for _ in range(20):
            subprocess.run([*xdo, "mousemove_relative", "--", "10", "0"], env=env, check=True)
            time.sleep(0.05)
        time.sleep(0.5)
        subprocess.run([*xdo, "mouseup", "3", "keyup", "ctrl"], env=env, check=True)
        stdout, stderr = viewer.communicate(timeout=60)
        assert viewer.returncode == 0, stderr
    finally:
        if viewer is not None and viewer.poll() is None:
            viewer.kill()
        xvfb.terminate()
        xvfb.wait(timeout=10)
    trace = np.load(out / "trace.npz")
    wrist = trace["wrist_true"]
    moved = np.linalg.norm(wrist - wrist[0], axis=1)
    assert moved[0] == 0.0 and moved.max() > 0.1  # the recorded wrist followed the mouse
    # ... smoothly: at most the puppet's speed limit per 30 Hz tick.
    from hit_sim.human.puppet import MAX_WRIST_SPEED

    assert np.linalg.norm(np.diff(wrist, axis=0), axis=1).max() <= MAX_WRIST_SPEED / 30.0 + 1e-9
    # The trackers saw it: the tracked wrist moved too.
    tracked = trace["wrist_tracked"][np.isfinite(trace["wrist_tracked"]).all(axis=1)]
    assert np.ptp(tracked, axis=0).max() > 0.05
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["tracking_accuracy_low"] is None  # a person at the mouse has no ground truth
    assert set(trace["gt_low"].tolist()) == {-1}


def test_keys_pause_and_change_the_speed_within_bounds() -> None:
    from hit_sim.view import SPEEDS, Controls

    c = Controls()
    c.key(Controls.SPACE)
    assert c.paused
    c.key(Controls.SPACE)
    assert not c.paused
    c.key(Controls.MINUS)
    assert c.speed == 0.5
    for _ in range(10):
        c.key(Controls.MINUS)
    assert c.speed == SPEEDS[0]  # slow motion bottoms out
    for _ in range(20):
        c.key(Controls.EQUAL)
    assert c.speed == SPEEDS[-1]
    c.key(Controls.ZERO)
    assert c.speed == 1.0
    c.key(ord("A"))  # other keys belong to the viewer
    assert c.speed == 1.0 and not c.paused
