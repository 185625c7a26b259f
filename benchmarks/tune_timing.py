"""Wall time of ``bottomfollow tune`` on the Portsmouth BAG survey (``sh2007.bag``).

Run ``python -m benchmarks.tune_timing``. One ``tune`` with its default options
(the run of ``tests/test_tune.py::test_portsmouth_bag``, which checks what it
writes) into a temporary folder, in this process; target under 300 s on the
2-core reference machine (the limit the test used to assert, issue 22 item 3).
Minutes long: part of the full ``python -m benchmarks``, not of ``--quick``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import Section, fmt_s, load_average, timing_verdict
from bottomfollow.designer.cli import main as cli_main

SURVEY = Path(__file__).resolve().parents[1] / "tests" / "data" / "bathymetry_raw" / "sh2007.bag"
TARGET_S = 300.0


def run_section() -> Section:
    """The one figure as a section (``tune``)."""
    sec = Section("tune")
    if not SURVEY.is_file():
        sec.skip("tune on sh2007.bag", f"{SURVEY} not found (a checkout without tests/)",
                 f"< {TARGET_S:g} s")
        return sec
    load = load_average()
    with tempfile.TemporaryDirectory(prefix="bf_tune_") as tmp:
        t0 = time.perf_counter()
        code = cli_main(["tune", str(SURVEY), "--out", str(Path(tmp) / "T")])
        wall = time.perf_counter() - t0
    if code != 0:
        raise RuntimeError(f"bottomfollow tune exited {code}")
    sec.data = {"wall_s": wall, "load_average_before": load}
    sec.add(f"bottomfollow tune {SURVEY.name} (default options, {os.cpu_count()} cores; load "
            f"average before {load:.1f}): wall time", fmt_s(wall), f"< {TARGET_S:g} s",
            timing_verdict(wall < TARGET_S))
    return sec


def main() -> int:
    """Print the figure."""
    for r in run_section().rows:
        print(f"{r.metric}: {r.value} (target {r.target}: {r.status})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
