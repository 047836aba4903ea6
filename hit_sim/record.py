"""``python -m hit_sim.record SWEEP.yaml --out recordings.h5``: a sweep's trials, tick by tick, as one
HDF5 dataset (:mod:`hit_sim.study.recordings`)."""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import os
import sys
from collections.abc import Sequence

from hit_sim.cli import fail
from hit_sim.errors import ConfigError, HitSimError, OutputError

__all__ = ["build_parser", "main"]


def build_parser():  # noqa: ANN201 - an OneLineParser
    """The parser of ``python -m hit_sim.record``."""
    from hit_sim.cli import OneLineParser, path_arg

    parser = OneLineParser(prog="python -m hit_sim.record",
                           description="Record a sweep's trials, tick by tick, as one HDF5 dataset.")
    parser.add_argument("sweep", help="sweep YAML file, or a shipped name such as ablation")
    parser.add_argument("--out", type=path_arg, required=True, help="the new .h5 file")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: all CPUs; 0: here)")
    parser.add_argument("--executor", choices=("process", "ray"), default="process")
    parser.add_argument("--ray-address", default=None, help="existing Ray cluster (e.g. auto)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m hit_sim.record``; returns the exit status."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # only matters if a trial renders
    args = build_parser().parse_args(argv)
    from hit_sim.interrupt import exit_status, quiet_signals, signal_name, stop_on_signals
    from hit_sim.study.recordings import record_sweep

    try:
        with stop_on_signals():
            n = record_sweep(args.sweep, args.out, workers=args.workers, executor=args.executor,
                             ray_address=args.ray_address)
    except (ConfigError, OutputError) as exc:
        return fail(exc, 2)
    except HitSimError as exc:
        return fail(exc, 1)
    except OSError as exc:
        return fail(f"cannot write {exc.filename or args.out} ({exc.strerror or exc})", 1)
    except KeyboardInterrupt as exc:  # (record_sweep removed its partial file)
        quiet_signals()
        print(f"hit_sim: interrupted by {signal_name(exc)}; nothing written", file=sys.stderr)
        return exit_status(exc)
    print(f"{args.out}: {n} trials recorded")
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    raise SystemExit(command(main))
