"""What every command line shares: a parser that reports a usage error as one line, exit status 2."""

from __future__ import annotations

import argparse
from typing import NoReturn

__all__ = ["PROG", "OneLineParser"]

PROG = "hit_sim"  # the name every command's error lines start with


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{PROG}: error: {message}\n")
