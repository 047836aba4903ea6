"""``python -m hit_sim.findings RUN_DIR``: Table I beside the paper's and the paper's findings, for a
sweep's results (:mod:`hit_sim.study.findings`)."""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import sys
from collections.abc import Sequence
from pathlib import Path

from hit_sim.errors import ConfigError
from hit_sim.study.findings import (
    findings_markdown,
    read_rows,
    sensitivity_markdown,
    setting_keys,
    study_table_markdown,
)

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hit_sim.findings RUN_DIR``: the study and findings tables of a sweep, in Markdown."""
    from hit_sim.cli import OneLineParser, fail

    parser = OneLineParser(prog="python -m hit_sim.findings",
                            description="Table I and the paper's findings beside a sweep's results.")
    parser.add_argument("run", type=Path, help="a sweep's output folder (holds results.csv)")
    args = parser.parse_args(argv)
    if not (args.run / "results.csv").is_file():
        if args.run.is_file():
            got = f"a file; give its folder, {args.run.parent}" if args.run.name == "results.csv" else "a file"
        else:
            got = "a folder without results.csv" if args.run.is_dir() else "no such folder"
        return fail(f"{args.run}: not a sweep's output folder (got {got}; expected the folder a sweep wrote, which "
                    "holds results.csv)", 2)
    try:
        rows = read_rows(args.run)
        settings = setting_keys(args.run)
    except ConfigError as exc:
        return fail(exc, 2)
    if settings:
        sys.stdout.write(sensitivity_markdown(rows, settings))
    else:
        sys.stdout.write(study_table_markdown(rows) + "\n" + findings_markdown(rows))
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    raise SystemExit(command(main))
