"""Progress messages of the long commands (``design``, ``paper``) on stderr."""

from __future__ import annotations

import sys
from collections.abc import Callable


def progress_lines(verbose: bool) -> Callable[[str], None]:
    """Progress on stderr: every message on a terminal or with ``-v``; otherwise one line
    per stage (the messages that end a stage; those that open one end with ``...``)."""
    every = verbose or sys.stderr.isatty()

    def say(msg: str) -> None:
        if every or not msg.endswith("..."):
            print(msg, file=sys.stderr, flush=True)

    return say
