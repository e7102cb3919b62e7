"""The argument parser of every ``dmgrasp`` command and subcommand.

Two differences from :class:`argparse.ArgumentParser`:

* a usage error is one line (no usage block) raised as :class:`UsageError`, which
  :func:`planner.cli.main` prints — with a JSON object on stdout when ``--json`` was given;
* a negative number is a value in every notation (``-2e-2``, ``-1E+3``, ``-.5``, ``-5.``,
  ``-inf``): argparse's own pattern takes only ``-5`` and ``-0.5`` for numbers and reads
  ``--object-position -2e-2 0.07`` as a flag followed by one value.  No dmgrasp option
  looks like a negative number, so every such token is a value.
"""

from __future__ import annotations

import argparse
import re

# a token that is a (negative) number, not an option: decimal with optional exponent, inf, nan
NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf|infinity|nan)$",
                             re.IGNORECASE)


class UsageError(Exception):
    """A command line argparse refuses: ``prog`` (e.g. "dmgrasp solve") and the reason."""

    def __init__(self, prog: str, message: str):
        super().__init__(message)
        self.prog = prog
        self.message = message

    def line(self) -> str:
        return f"{self.prog}: error: {self.message} (see {self.prog} --help)"


class Parser(argparse.ArgumentParser):
    """An argparse parser with one-line usage errors and negative numbers in any notation
    (module docstring)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse decides "negative number or option?" with this pattern (the only hook)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str):
        raise UsageError(self.prog, message)
