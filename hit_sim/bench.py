"""``python -m hit_sim.bench [--json] [--quick]``: how fast the testbed runs, against the physics it is
built on (:mod:`hit_sim.study.bench`: what it measures and the targets)."""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import json
import os
import sys
from collections.abc import Sequence

from hit_sim.cli import OneLineParser
from hit_sim.study.bench import format_report, run_all

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = OneLineParser(prog="python -m hit_sim.bench", description="How fast the testbed runs, against the physics it is built on.")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--quick", action="store_true", help="fewer repeats and shorter trials")
    args = parser.parse_args(argv)
    report = run_all(quick=args.quick, progress=lambda m: print(f"[bench] {m}", file=sys.stderr))
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    raise SystemExit(command(main))
