"""The ``--out DIR`` side of the writing commands: check before the work, write after it,
and say what was replaced, removed or kept (:mod:`bottomfollow.designer.outdir`)."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from ..outdir import check_output_dir, write_output_dir


def input_files(*given: str | os.PathLike[str] | None) -> list[str]:
    """The inputs among ``given`` that are files or folders on disk (a shipped example's
    name, or None, is none)."""
    return [os.fspath(g) for g in given if g is not None and os.path.exists(g)]


def check_out(args: argparse.Namespace, command: str, names: Iterable[str] | None,
              inputs: Sequence[str]) -> None:
    """Refuse a bad ``--out`` before any work (``OutputDirError``: exit 2, one line)."""
    check_output_dir(args.out, force=bool(args.force), names=names, command=command,
                     inputs=inputs)


def write_out(args: argparse.Namespace, files: Mapping[str, str | bytes], command: str,
              inputs: Sequence[str]) -> Path:
    """Write ``files`` into ``--out`` and say on stderr what it replaced, removed or kept."""
    plan = check_output_dir(args.out, force=bool(args.force), names=list(files),
                            command=command, inputs=inputs)
    write_output_dir(args.out, files, command=command, force=bool(args.force), inputs=inputs)
    for line in plan.describe(command):
        print(f"{args.out}: {line}", file=sys.stderr)
    return Path(args.out)
