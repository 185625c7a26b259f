"""``bottomfollow paper [--out DIR] [--runs N]``: the paper's Tables 2-4 and Figs. 2-5.

:func:`register` adds the subcommand to the lead's parser (:mod:`designer.cli`);
the handler writes ``report.md``, ``tables.json`` and four PNG figures into
``DIR`` atomically (:func:`bottomfollow.designer.outdir.write_output_dir`) and returns 0.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from ..config import ConfigError
from .outputs import check_out, write_out
from .progress import progress_lines, show_bars

#: Files ``paper`` writes whose names are known before the work (and its figures).
PAPER_FILES = ("report.md", "tables.json")


def register(subparsers: Any) -> None:
    """Add ``paper`` to the ``bottomfollow`` subparsers."""
    p = subparsers.add_parser(
        "paper", help="reproduce the paper's Tables 2-4 and Figs. 2-5",
        description="Design, simulate and Monte Carlo the paper's cases; write report.md "
        "(paper's numbers beside ours), tables.json and the figures.")
    p.add_argument("--out", default="build/paper", help="output folder (default build/paper)")
    p.add_argument("--runs", type=int, default=100, metavar="N",
                   help="Monte Carlo runs per row of Table 4 (default 100)")
    p.add_argument("--seed", type=int, default=3, help="Monte Carlo seed (default 3)")
    p.add_argument("--force", action="store_true", help="write into a folder that holds files "
                   "bottomfollow did not write (same-named files are overwritten)")
    p.add_argument("-v", "--verbose", action="store_true", help="progress on stderr")
    p.set_defaults(func=cmd_paper)


def cmd_paper(args: argparse.Namespace) -> int:
    """``bottomfollow paper [--out DIR] [--runs N]``."""
    from ..report.paper import paper_files

    runs = int(args.runs)
    if runs < 1:
        raise ConfigError("--runs", f"must be an integer >= 1, got {runs}")
    check_out(args, "paper", PAPER_FILES, [])
    say = progress_lines(bool(getattr(args, "verbose", False)))
    t0 = time.perf_counter()
    files = paper_files(runs=runs, seed=int(args.seed), progress=say,
                        bars=show_bars(bool(getattr(args, "verbose", False))))
    out = write_out(args, files, "paper", [])
    print(f"bottomfollow paper: wrote {out}/ ({', '.join(sorted(files))}) in "
          f"{time.perf_counter() - t0:.1f} s")
    return 0
