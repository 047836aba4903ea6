"""Watch a trial live in MuJoCo's interactive viewer, or take the simulated person's place.

    python -m hit_sim.view SCENARIO.yaml [--seed N] [--set key=value ...] [--drive] [--out DIR]

The scenario's system drives the robot, as in ``hit_sim.run``; the trial runs in real time
(scaled by ``--speed``). Keys: space pauses and resumes, ``-`` halves the speed (slow
motion), ``=`` doubles it, ``0`` returns to real time.

With ``--drive`` a person at the mouse replaces the scripted human: the wrist (the
``human_wrist`` body) is selected at the start; hold Ctrl and drag with the right mouse
button to move it (double-click the hand to select it again). The wrist follows the
dragged point at a hand's speed, the cameras and trackers see it, and the robot responds.
With ``--out DIR`` the run's ``metrics.json`` and ``trace.npz`` are written when the
viewer closes or the trial ends, as ``hit_sim.run`` writes them; a driven run has no
ground truth (intention labels -1, accuracies ``null``).

The viewer needs a display (an X server or Wayland); without one it exits with status 2
and says so.
"""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import argparse
import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hit_sim.cli import OneLineParser, fail, path_arg

PROG = "hit_sim.view"
# The viewer's camera at the start (chosen): looking at the task regions from the human's side.
CAMERA_LOOKAT = (0.0, 0.35, 0.95)  # [m]
CAMERA_DISTANCE = 1.9  # [m]
CAMERA_AZIMUTH = -90.0  # [deg]
CAMERA_ELEVATION = -30.0  # [deg]
SPEEDS = (1 / 16, 1 / 8, 1 / 4, 1 / 2, 1.0, 2.0, 4.0)  # real-time factors the keys step through
# The passive viewer's window lives on a daemon thread; once it is closed the run waits this long
# at most for that thread to finish tearing the window down (chosen). A process that exits while
# it still does can segfault in GLFW's teardown.
VIEWER_CLOSE_TIMEOUT = 10.0  # [s]


class Controls:
    """Pause and speed, changed by the viewer's key callback (GLFW key codes)."""

    SPACE, MINUS, EQUAL, ZERO = 32, 45, 61, 48

    def __init__(self, speed: float = 1.0) -> None:
        self.paused = False
        self.speed = speed

    def key(self, keycode: int) -> None:
        if keycode == self.SPACE:
            self.paused = not self.paused
        elif keycode == self.MINUS:
            self.speed = max(SPEEDS[0], self.speed / 2)
        elif keycode == self.EQUAL:
            self.speed = min(SPEEDS[-1], self.speed * 2)
        elif keycode == self.ZERO:
            self.speed = 1.0


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", type=Path, help="scenario YAML file, or a shipped name such as hit")
    p.add_argument("--seed", type=int, default=None, help="trial seed (overrides the file's)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (repeatable)")
    p.add_argument("--drive", action="store_true", help="drag the human's wrist with the mouse")
    p.add_argument("--out", type=path_arg, default=None, help="write metrics.json and trace.npz here")
    p.add_argument("--speed", type=float, default=1.0, help="real-time factor at the start (default 1)")
    return p


def display_problem() -> str | None:
    """Why no window can open here, or None (GLFW initialises)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display: DISPLAY is not set (run on a desktop, under Xvfb, or render offscreen " \
               "with python -m hit_sim.run --video)"
    import warnings

    import glfw

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ok = glfw.init()
    if not ok:
        return f"no display: cannot open a window on DISPLAY={os.environ.get('DISPLAY', '')!r}"
    glfw.terminate()
    return None


def run_viewer(scenario: Any, *, drive: bool = False, speed: float = 1.0,
               out: Path | None = None) -> dict[str, Any]:
    """Play ``scenario`` in the passive viewer until the trial ends or the window closes.

    Returns the run's metrics (``out``, given, receives ``metrics.json`` and ``trace.npz``).
    """
    import mujoco
    import mujoco.viewer

    from hit_sim.env import CellEnv
    from hit_sim.human.puppet import PuppetHuman
    from hit_sim.study.metrics import STOPPED
    from hit_sim.systems import SystemPolicy

    human = (lambda w: PuppetHuman(w.model, w.scenario.scene.human_shoulder)) if drive else None
    cell = CellEnv(scenario, human=human)
    obs = cell.reset()
    w = cell.world
    m, d = w.model, w.data
    policy = SystemPolicy(w.make_system(), cell.dt_tick)
    controls = Controls(speed)
    ended = False
    threads_before = set(threading.enumerate())
    with mujoco.viewer.launch_passive(m, d, key_callback=controls.key, show_left_ui=False,
                                      show_right_ui=False) as viewer:
        with viewer.lock():
            # The work cell from the human's side, slightly above: the regions in the middle.
            viewer.cam.lookat[:] = CAMERA_LOOKAT
            viewer.cam.distance, viewer.cam.azimuth, viewer.cam.elevation = CAMERA_DISTANCE, CAMERA_AZIMUTH, \
                CAMERA_ELEVATION
            if drive:
                viewer.perturb.select = w.human.hand_body  # ready to drag: Ctrl + right mouse button
        sim_t0, wall_t0, speed_now = d.time, time.perf_counter(), controls.speed
        while viewer.is_running() and not ended:
            if controls.paused or controls.speed != speed_now:
                sim_t0, wall_t0, speed_now = d.time, time.perf_counter(), controls.speed
            if controls.paused:
                viewer.sync()
                time.sleep(0.02)
                continue
            with viewer.lock():
                pert = viewer.perturb
                if drive and pert.active and pert.select == w.human.hand_body:
                    w.human.set_target(pert.refpos)
                step = cell.step(policy(obs))
                obs = step.observation
                ended = step.terminated or step.truncated
            viewer.sync()
            lag = (d.time - sim_t0) / speed_now - (time.perf_counter() - wall_t0)
            if lag > 0:
                time.sleep(lag)
    for thread in set(threading.enumerate()) - threads_before:  # the window's thread, closing
        thread.join(timeout=VIEWER_CLOSE_TIMEOUT)
    if cell.termination is None:
        cell.termination = STOPPED
    trace = cell.trace()
    metrics = cell.metrics(trace)
    if out is not None:
        from hit_sim.study.results import atomic_write_json, staged_dir, write_trace_npz

        with staged_dir(out) as tmp:
            atomic_write_json(tmp / "metrics.json", metrics)
            write_trace_npz(tmp / "trace.npz", trace)
    return metrics


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m hit_sim.view``; returns the exit status."""
    args = _parser().parse_args(argv)
    from hit_sim.errors import HitSimError
    from hit_sim.scenario import load_scenario

    try:
        overrides = list(args.overrides) + ([f"seed={args.seed}"] if args.seed is not None else [])
        scenario = load_scenario(args.scenario, overrides)
    except HitSimError as exc:
        return fail(str(exc))
    if not 0.0 < args.speed <= SPEEDS[-1]:
        return fail(f"--speed: must be in (0, {SPEEDS[-1]}], got {args.speed}")
    problem = display_problem()
    if problem is not None:
        return fail(problem)
    try:
        metrics = run_viewer(scenario, drive=args.drive, speed=args.speed, out=args.out)
    except KeyboardInterrupt:
        return fail("interrupted", 130)
    print(f"{metrics['system']} / {metrics['subject']} / seed {metrics['seed']}: {metrics['termination']} "
          f"at {metrics['sim_time']:.1f} s" + (f"; wrote {args.out}" if args.out else ""))
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    sys.exit(command(main))
