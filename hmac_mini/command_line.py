"""What the book's commands share: an argument parser whose every complaint is one line.

A bad flag or value ends the command with exit code 2 and a single line that names the
problem (and, for an unknown flag, the valid ones), never a usage dump or a traceback.
"""

from __future__ import annotations

import argparse


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line (exit code 2) and names the valid
    flags when it meets an unknown one. Abbreviated flags are refused (``allow_abbrev=False``)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def one_line(self, message: str) -> str:
        """The complaint about a bad argument, as one line."""
        if "unrecognized arguments" in message:
            flags = sorted({o for a in self._actions for o in a.option_strings})
            message += f"; valid flags: {', '.join(flags)}"
        return f"{self.prog}: error: {message} (see --help)"

    def error(self, message: str):
        self.exit(2, self.one_line(message) + "\n")
