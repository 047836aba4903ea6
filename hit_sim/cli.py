"""What every command line shares: a parser that reports a usage error as one line, exit status 2."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn

__all__ = ["PROG", "OneLineParser", "fail", "path_arg"]

PROG = "hit_sim"  # the name every command's error lines start with


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{PROG}: error: {message}\n")


def path_arg(text: str) -> Path:
    """An argument that names a file or folder: refuses an empty one (``Path("")`` is the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"empty path (got {text!r}; expected a file or folder name)")
    return Path(text)


def fail(message: object, status: int = 2) -> int:
    """Print a command's error as its one line, ``hit_sim: error: MESSAGE`` on stderr (whitespace and
    line breaks in the message folded to single spaces); returns ``status``, the exit status."""
    print(f"{PROG}: error: {' '.join(str(message).split())}", file=sys.stderr)
    return status
