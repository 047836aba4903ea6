"""``python -m hit_sim.run SCENARIO.yaml``: run one trial and write its folder.

Writes ``metrics.json``, ``trace.npz``, ``scenario.resolved.yaml`` (rerunnable
as is), ``version.json``, the figures (``output.figures``) and, with
``--video`` or ``output.video``, ``video.mp4``. Everything is written into a
hidden staging folder beside the target, created and locked before the trial
starts, and renamed at the end, so a run that fails or is stopped leaves
nothing half-written, and a second run into the same folder while the first is
alive is refused.

Checked before the trial (exit status 2, one line ``hit_sim: error: <message>``
on stderr, nothing created): the scenario (a file that does not validate, a
missing file, an unknown key, a bad option), the output folder (writable, not
under a file, names that fit, and either new, empty or a previous run's folder:
one holding only what a run writes), the plug-ins' interfaces
(:mod:`hit_sim.plugins`), and the OpenGL backend when a video is asked for.

A failure after the trial (a figure or the video) keeps the trial's results:
the folder is written without the failed file and the message says where
(exit 1). A trial that raises is one line with exit 1. SIGINT or SIGTERM stop
the run with one line (exit 130 / 143) and remove the staging folder. A
simulation that diverges is not an error of the command: its metrics record it.
"""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import argparse
import dataclasses
import importlib
import os
import platform
import re
import sys
import time
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from hit_sim.cli import PROG, OneLineParser, fail, path_arg
from hit_sim.errors import ConfigError, HitSimError, OutputError

__all__ = ["RUN_FILES", "AfterTrialError", "build_parser", "default_out_dir", "is_run_folder", "main",
           "run_scenario"]

# Everything a run writes: a folder holding only these (and a valid version.json) is a previous run's.
RUN_FILES = frozenset({"metrics.json", "trace.npz", "scenario.resolved.yaml", "version.json", "video.mp4",
                       "tracking.png", "trajectory_force.png", "separation.png"})


class AfterTrialError(HitSimError):
    """The trial ran and its results were written, but a later step (a figure, the video) failed."""


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser of ``python -m hit_sim.run``."""
    parser = OneLineParser(
        prog="python -m hit_sim.run",
        description="Run one hit_sim trial and write metrics, trace, figures and optionally a video.",
    )
    parser.add_argument("scenario", help="scenario YAML file, or a shipped name such as hit or cooperation "
                        "(see scenarios/reference.yaml)")
    parser.add_argument("--out", type=path_arg, default=None,
                        help="output folder (default: runs/<name>-<timestamp>-seed<N>/)")
    parser.add_argument("--seed", type=int, default=None, help="trial seed (overrides the file)")
    parser.add_argument("--video", action="store_true", help="also write video.mp4")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario key by dotted path, e.g. --set human.subject=s3")
    return parser


# A default folder takes at most this much of the scenario's name (chosen: with the time stamp and
# the seed, well inside any file system's 255-byte name).
SLUG_CHARS = 80


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._")[:SLUG_CHARS].strip("._") or "scenario"


def default_out_dir(name: str, seed: int, root: Path = Path("runs")) -> Path:
    """A fresh ``runs/<name>-<YYYYmmdd-HHMMSS>-seed<N>`` folder path (not created)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = root / f"{_slug(name)}-{stamp}-seed{seed}"
    candidate, k = base, 2
    while candidate.exists():
        candidate = base.with_name(f"{base.name}-{k}")
        k += 1
    return candidate


def is_run_folder(folder: Path) -> bool:
    """Whether ``folder`` is empty or a previous run's: only files a run writes, and its ``version.json``."""
    import json

    entries = list(folder.iterdir())
    if not entries:
        return True
    if any(e.name not in RUN_FILES or e.is_symlink() or not e.is_file() for e in entries):
        return False
    try:
        version = json.loads((folder / "version.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(version, dict) and "hit_sim" in version and (folder / "metrics.json").is_file()


def _check_out_dir(out: Path) -> None:
    """An output folder may be new, empty, or a previous run's folder (then it is replaced)."""
    from hit_sim.study.results import check_out_path

    final = check_out_path(out)
    if final.is_dir() and not is_run_folder(final):
        others = sorted(e.name + ("/" if e.is_dir() else "") for e in final.iterdir() if e.name not in RUN_FILES)
        listed = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
        raise OutputError(
            f"--out: folder exists and is not a hit_sim run (got {out} holding {listed or 'an invalid version.json'}; "
            "expected a new or empty folder, or a previous run's folder, which is replaced)"
        )


def _optional(module: str, attr: str, what: str, key: str) -> Callable[..., Any]:
    try:
        return getattr(importlib.import_module(module), attr)  # type: ignore[no-any-return]
    except (ImportError, AttributeError) as exc:
        raise ConfigError(
            f"{key}: {what} need {module}.{attr}, which is not available "
            f"({type(exc).__name__}: {exc}) (got true; expected false until it is installed)"
        ) from None


def _trial_runner() -> Callable[..., Any]:
    try:
        module = importlib.import_module("hit_sim.trial")
    except ModuleNotFoundError as exc:
        if exc.name != "hit_sim.trial":
            raise
        raise HitSimError("hit_sim.trial is not available in this installation") from None
    return module.run_trial  # type: ignore[no-any-return]


def _progress_bar(total_s: float) -> tuple[Callable[[float], None] | None, Callable[[], None]]:
    """A tqdm bar over simulated seconds on a TTY; nothing otherwise."""
    if not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=total_s, unit="s", unit_scale=False, desc="simulating", file=sys.stderr,
               bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s sim [{elapsed}<{remaining}]")

    def update(t_sim_s: float) -> None:
        bar.n = min(float(t_sim_s), total_s)
        bar.refresh()

    return update, bar.close


def _versions(argv: Sequence[str], started: datetime, wall_s: float) -> dict[str, Any]:
    from hit_sim import __version__
    from hit_sim.versions import machine, result_versions

    return {
        "hit_sim": __version__,
        **result_versions(),
        "platform": platform.platform(),
        "machine": machine(),
        "command": [Path(sys.executable).name, "-m", "hit_sim.run", *argv],
        "started_utc": started.isoformat(timespec="seconds"),
        "wall_time_s": round(wall_s, 3),
    }


def run_scenario(
    scenario: Any,
    out: Path,
    *,
    argv: Sequence[str] = (),
    progress: Callable[[float], None] | None = None,
) -> tuple[Any, Path]:
    """Run ``scenario`` and write its folder ``out`` atomically.

    The output folder is checked and its staging folder created before the trial
    starts; a problem there raises :class:`~hit_sim.errors.OutputError` having run
    nothing. The trial's own exceptions propagate with the staging folder removed.

    Args:
        scenario: a validated :class:`hit_sim.config.Scenario`.
        out: target folder: new, empty or a previous run's (then replaced).
        argv: the command line, recorded in ``version.json``.
        progress: called with the simulated time [s] as the trial advances.

    Returns:
        ``(TrialResult, out)``.

    Raises:
        AfterTrialError: a figure or the video failed after the trial; ``out``
            holds everything else (the message says what is missing).
    """
    from hit_sim.plugins import check_plugins
    from hit_sim.scenario import dump_scenario
    from hit_sim.study.results import (
        StagedFolder,
        atomic_write_json,
        atomic_write_text,
        write_trace_npz,
    )

    write_figures = (
        _optional("hit_sim.study.figures", "write_trial_figures", "figures", "output.figures")
        if scenario.output.figures else None
    )
    write_video = (
        _optional("hit_sim.render", "write_video", "videos", "output.video")
        if scenario.output.video else None
    )
    run_trial = _trial_runner()
    check_plugins(scenario)
    _check_out_dir(out)
    staged = StagedFolder(out, is_run_folder)
    tmp = staged.open()
    try:
        started = datetime.now(UTC)
        t0 = time.perf_counter()
        result = run_trial(scenario, progress=progress)
        atomic_write_json(tmp / "metrics.json", result.metrics)
        write_trace_npz(tmp / "trace.npz", result.trace)
        atomic_write_text(
            tmp / "scenario.resolved.yaml",
            "# Resolved by hit_sim.run: rerun with python -m hit_sim.run scenario.resolved.yaml\n"
            + dump_scenario(scenario),
        )
        failed: list[tuple[str, str, str]] = []
        if write_figures is not None:
            try:
                write_figures(result.trace, result.metrics, tmp)
            except Exception as exc:  # the results are written; a plotting bug must not lose them
                for png in tmp.glob("*.png"):
                    png.unlink()
                failed.append(("the figures", _describe(exc), ""))
        if write_video is not None:
            try:
                from hit_sim.cell.scene import build_model

                write_video(build_model(scenario.scene), result.trace, tmp / "video.mp4", cfg=scenario.output)
            except Exception as exc:
                failed.append(("the video", _describe(exc), "; render it with python -m hit_sim.render {out}"))
        atomic_write_json(tmp / "version.json", _versions(argv, started, time.perf_counter() - t0))
    except BaseException:
        staged.abort()
        raise
    final = staged.commit()
    if failed:
        what = " and ".join(f"{name} ({detail})" for name, detail, _ in failed)
        hints = "".join(hint.format(out=final) for _, _, hint in failed)
        raise AfterTrialError(f"{what} failed; the trial's results are in {final} without "
                              f"{'them' if len(failed) > 1 else 'it'}{hints}")
    return result, out


def _describe(exc: BaseException) -> str:
    """``Type: message [at file:line]``, one line, for an unexpected exception."""
    import traceback

    text = f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:300]
    frames = traceback.extract_tb(exc.__traceback__)
    if frames:
        text += f" [at {Path(frames[-1].filename).name}:{frames[-1].lineno}]"
    return text


def _fmt_metric(value: Any, unit: str = "") -> str:
    if value is None:
        return "N/A"
    if isinstance(value, float):
        return f"{value:.2f}{unit}"
    return f"{value}{unit}"


def _summary(metrics: dict[str, Any], out: Path) -> str:
    get = metrics.get
    if get("completed"):
        outcome = f"completed in {_fmt_metric(get('completion_time'), ' s')}"
    elif get("termination") == "gave_up":
        outcome = (f"not completed (the human gave up; the task ended at "
                   f"{_fmt_metric(get('completion_time'), ' s')} with {_fmt_metric(get('failures'))} failures)")
    else:
        outcome = (f"not completed ({get('termination', '?')} at {_fmt_metric(get('sim_time'), ' s')}; "
                   f"completion time counted as the {_fmt_metric(get('completion_time'), ' s')} limit)")
    lines = [
        f"{get('system')} / {get('subject')} / seed {get('seed')}: {outcome}",
        f"  pairs not assembled {_fmt_metric(get('failures'))}, pushes {_fmt_metric(get('push_attempts'))} "
        f"({_fmt_metric(get('failed_pushes'))} failed), automated path {_fmt_metric(get('automated_path'), ' m')}, "
        f"guided path {_fmt_metric(get('guided_path'), ' m')}",
        f"  human force {_fmt_metric(get('human_force'), ' N')}, energy {_fmt_metric(get('human_energy'), ' J')}, "
        f"tracking accuracy low {_fmt_metric(get('tracking_accuracy_low'))} "
        f"high {_fmt_metric(get('tracking_accuracy_high'))}",
        f"  wrote {out}",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m hit_sim.run``; returns the exit status."""
    from hit_sim.interrupt import exit_status, quiet_signals, signal_name, stop_on_signals

    os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports an OpenGL backend
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    out: Path | None = None
    try:
        with stop_on_signals():
            from hit_sim.scenario import apply_overrides, load_scenario

            try:
                scenario = load_scenario(args.scenario, args.overrides)
                if args.seed is not None:
                    scenario = apply_overrides(scenario, {"seed": args.seed}, source="--seed")
                if args.video:
                    scenario = dataclasses.replace(
                        scenario, output=dataclasses.replace(scenario.output, video=True)
                    )
                out = args.out if args.out is not None else default_out_dir(scenario.name, scenario.seed)
                _check_out_dir(out)
                if scenario.output.video:
                    from hit_sim.render import ensure_gl_backend

                    ensure_gl_backend()  # a video needs a working GL backend: find out before the trial
            except HitSimError as exc:  # nothing has run or been written
                return fail(str(exc), 2)

            update, close = _progress_bar(scenario.time_limit)
            if scenario.output.video:  # the video takes far longer than the trial on a CPU: say so up front
                print(f"{PROG}: running {scenario.name} (seed {scenario.seed}), then rendering its video "
                      f"into {out} (about a minute per minute of trial on a CPU)", file=sys.stderr)
            try:
                result, out = run_scenario(scenario, out, argv=argv, progress=update)
            except (ConfigError, OutputError) as exc:  # found before the trial ran
                return fail(str(exc), 2)
            except AfterTrialError as exc:
                return fail(str(exc), 1)
            except HitSimError as exc:
                return fail(f"{type(exc).__name__}: {exc}", 1)
            except Exception as exc:  # a bug in the trial or a plug-in: one line, not a traceback
                return fail(f"the trial failed: {_describe(exc)}; nothing was written", 1)
            finally:
                close()
    except KeyboardInterrupt as exc:
        quiet_signals()
        where = f"; nothing was written to {out}" if out is not None else ""
        print(f"{PROG}: interrupted by {signal_name(exc)}{where}", file=sys.stderr)
        return exit_status(exc)
    print(_summary(dict(result.metrics), out))
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    raise SystemExit(command(main))
