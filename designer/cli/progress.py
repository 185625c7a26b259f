"""Progress messages of the long commands (``design``, ``paper``, ``tune``) on stderr."""

from __future__ import annotations

import sys
from collections.abc import Callable


def progress_lines(verbose: bool) -> Callable[[str], None]:
    """Progress on stderr.

    A message that opens a stage ends with ``...``; one about a single item of a stage (a
    candidate of ``tune``) starts with two spaces. With ``-v`` every message is shown; on a
    terminal every message but the per-item ones (a progress bar shows those,
    :func:`show_bars`); otherwise one line per stage (the messages that end a stage).
    """
    tty = sys.stderr.isatty()

    def say(msg: str) -> None:
        if msg.startswith("  "):
            show = verbose
        else:
            show = verbose or tty or not msg.endswith("...")
        if show:
            print(msg, file=sys.stderr, flush=True)

    return say


def show_bars(verbose: bool) -> bool:
    """A progress bar per stage: on a terminal, unless ``-v`` prints a line per item."""
    return sys.stderr.isatty() and not verbose
