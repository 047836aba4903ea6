"""``python -m hit_sim.sweep SWEEP.yaml``: run a sweep of trials (:mod:`hit_sim.study.sweep`) and write
``results.csv`` and the Table I summary."""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import argparse
import os
import sys
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from hit_sim.cli import PROG, fail
from hit_sim.errors import ConfigError, HitSimError
from hit_sim.study.sweep import (
    DEFAULT_RUNNER,
    TRIALS_DIR,
    TrialSpec,
    _slug,
    expand,
    load_sweep,
    run_sweep,
)

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m hit_sim.sweep``."""
    from hit_sim.cli import OneLineParser, path_arg

    parser = OneLineParser(prog="python -m hit_sim.sweep",
                            description="Run a sweep of hit_sim trials and write results.csv and the Table I summary.")
    parser.add_argument("sweep", help="sweep YAML file, or a shipped name such as ablation (see scenarios/ablation.yaml)")
    parser.add_argument("--out", type=path_arg, default=None, help="output folder (default runs/<name>-<timestamp>/)")
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: all CPUs; 0 = run in this process); with ray, trials in flight")
    parser.add_argument("--executor", choices=("process", "ray"), default="process")
    parser.add_argument("--ray-address", default=None, help="existing Ray cluster (e.g. auto); default a local instance")
    parser.add_argument("--resume", action="store_true", help="continue the sweep in --out, skipping finished trials")
    parser.add_argument("--runner", default=DEFAULT_RUNNER, metavar="MODULE:FUNC",
                        help=f"trial function (default {DEFAULT_RUNNER})")
    return parser


def check_runner(path: str) -> None:
    """Refuse a ``--runner`` that is not a trial function before anything is written.

    Raises:
        ConfigError: one line: the path does not import, or names something that cannot be called
            as ``f(scenario, progress=None)``.
    """
    import inspect

    from hit_sim.interrupt import held_signals
    from hit_sim.registry import import_object

    expected = "MODULE:FUNC, a trial function f(scenario, progress=None)"
    try:
        with held_signals():  # a stop signal acts after the import, not as a failed import inside it
            fn = import_object(path)
    except ConfigError as exc:
        text = str(exc)
        raise ConfigError(f"--runner: {text}" + ("" if "expected" in text else f" (expected {expected})")) from None
    try:
        inspect.signature(fn).bind(None, progress=None)
    except TypeError:
        raise ConfigError(f"--runner: {path!r} cannot be called as f(scenario, progress=None) (expected "
                          f"{expected})") from None
    except ValueError:  # a builtin without a signature: let the trial report it
        return


def _resume_hint(out: Path) -> str:
    """Where the finished trials are, for a sweep that stopped (nothing where none was written)."""
    trials = Path(out) / TRIALS_DIR
    if trials.is_dir() and any(trials.iterdir()):
        return f"; finished trials are in {trials}, continue with --resume --out {out}"
    return ""


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m hit_sim.sweep``; returns the exit status."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # only matters if a trial renders
    args = build_parser().parse_args(argv)
    try:
        spec = load_sweep(args.sweep)
        if args.resume and args.out is None:
            raise ConfigError("--resume: needs the folder to resume (got no --out; expected --out DIR)")
        if args.resume and not args.out.is_dir():
            raise ConfigError(f"--resume: nothing to resume (got {str(args.out)!r}, no such folder; expected the "
                              "folder of a sweep that stopped)")
        check_runner(args.runner)
        out = args.out
        if out is None:
            stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
            out = Path("runs") / f"{_slug(spec.name)}-{stamp}"
        n_total = len(expand(spec))
    except ConfigError as exc:
        return fail(exc, 2)

    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=n_total, unit="trial", desc=spec.name, file=sys.stderr)

    def tick(trial: TrialSpec, record: dict[str, Any]) -> None:
        if bar is not None:
            bar.update(1)

    from hit_sim.errors import OutputError
    from hit_sim.interrupt import exit_status, quiet_signals, signal_name, stop_on_signals

    try:
        with stop_on_signals():
            rows = run_sweep(spec, out, workers=args.workers, executor=args.executor,
                             ray_address=args.ray_address, resume=args.resume, runner=args.runner,
                             on_trial=tick)
    except (ConfigError, OutputError) as exc:
        return fail(exc, 2)
    except HitSimError as exc:
        return fail(f"{exc}{_resume_hint(out)}", 1)
    except OSError as exc:  # a full disk, a file size limit, the folder deleted meanwhile
        where = exc.filename or out
        return fail(f"the sweep cannot write {where} ({exc.strerror or exc}){_resume_hint(out)}", 1)
    except Exception as exc:  # a bug, not the trials (theirs are error rows): one line, not a traceback
        return fail(f"the sweep stopped: {type(exc).__name__}: {' '.join(str(exc).split())[:300]}{_resume_hint(out)}", 1)
    except KeyboardInterrupt as exc:
        quiet_signals()
        if bar is not None:
            bar.close()
            bar = None
        print(f"{PROG}: interrupted by {signal_name(exc)}; finished trials are in {out / TRIALS_DIR}, "
              f"continue with --resume --out {out}", file=sys.stderr)
        return exit_status(exc)
    finally:
        if bar is not None:
            bar.close()
    n_err = sum(1 for r in rows if r.get("error"))
    print(f"{len(rows)} trials ({n_err} with errors); wrote {out / 'results.csv'}, {out / 'summary.md'}")
    sys.stdout.write((out / "summary.md").read_text(encoding="utf-8"))
    if rows and n_err == len(rows):
        # Every trial failed: most likely the environment (an import error, say), not the trials.
        first = next(r["error"] for r in rows if r.get("error"))
        return fail(f"every trial failed; the first: {first}", 1)
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    raise SystemExit(command(main))
