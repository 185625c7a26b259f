"""``python -m benchmarks [--quick]``: every benchmark, figures printed."""

from __future__ import annotations

import sys

from benchmarks import design_timing


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks in turn; ``--quick`` is passed to each."""
    args = list(sys.argv[1:] if argv is None else argv)
    return design_timing.main(args)


if __name__ == "__main__":
    sys.exit(main())
