"""``python -m hit_sim.trackers RECORDINGS.h5``: the low-level trackers on one benchmark, the
held-out people's recordings, open loop (:mod:`hit_sim.study.trackers`)."""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import json
import sys
from collections.abc import Sequence
from pathlib import Path

from hit_sim.cli import fail
from hit_sim.errors import ConfigError

__all__ = ["build_parser", "main"]


def build_parser():  # noqa: ANN201 - an OneLineParser
    from hit_sim.cli import OneLineParser

    parser = OneLineParser(prog="python -m hit_sim.trackers",
                           description="Score the low-level trackers on held-out people's recordings.")
    parser.add_argument("recordings", type=Path, help="a file python -m hit_sim.record wrote")
    parser.add_argument("--learn-from", type=Path, default=None,
                        help="learn the prior and the HMM from this file's train split (default: the same file's)")
    parser.add_argument("--save-models", type=Path, default=None, metavar="DIR",
                        help="write the learned task_prior.json, hmm.json and hmm_em.json here (for closed-loop sweeps)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m hit_sim.trackers``; returns the exit status."""
    args = build_parser().parse_args(argv)
    from hit_sim.interrupt import exit_status, signal_name, stop_on_signals
    from hit_sim.study.trackers import benchmark, format_report, jsonable

    try:
        with stop_on_signals():
            report = benchmark(args.recordings, learn_from=args.learn_from, save_models=args.save_models)
    except ConfigError as exc:
        return fail(exc, 2)
    except KeyboardInterrupt as exc:
        print(f"hit_sim: interrupted by {signal_name(exc)}", file=sys.stderr)
        return exit_status(exc)
    print(json.dumps(jsonable(report), indent=1, allow_nan=False) if args.json else format_report(report))
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    raise SystemExit(command(main))
