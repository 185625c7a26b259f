"""The stability and echo-loop stages on one BLAS thread and on all cores, idle and busy.

Run ``python -m benchmarks.blas_threads``. The design's matrices are small (9 x 9
for the paper's design), and a multi-threaded BLAS spends its time handing
them between threads: while another process holds a core it waits for it
(issue 22, item 6: a tune candidate's stability stage took 3.8 s idle and
95-161 s with the other core busy). :func:`designer.design.run_design` therefore
runs under ``threadpoolctl.threadpool_limits(1, "blas")``. This benchmark times
:func:`designer.design.stability.analyse` and
:func:`designer.design.range_observer.echo_loop_margins` of the default design
(which are not limited by themselves) four ways: BLAS limited to one thread or allowed every core,
each with the machine as it is and with ``cores - 1`` busy-loop processes
started beside it (stopped afterwards). The figure is the median of the
repeats; the load average before each case is printed with it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

from threadpoolctl import threadpool_limits

from benchmarks.common import Section, fmt_s, load_average
from bottomfollow.designer.config import default_config
from bottomfollow.designer.design import run_design
from bottomfollow.designer.design.pipeline import regulator_hessian_q
from bottomfollow.designer.design.range_observer import echo_loop_margins
from bottomfollow.designer.design.stability import analyse

#: Repeats of each case: full run / ``--quick``.
REPEATS = {False: 3, True: 1}


@contextmanager
def busy_cores(n: int) -> Iterator[None]:
    """``n`` busy-loop Python processes for the duration of the block."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        time.sleep(0.5)  # let them start spinning
        yield
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def run_section(quick: bool = False) -> Section:
    """The four cases for both stages as one section (``BLAS threads``)."""
    sec = Section("BLAS threads")
    d = run_design(default_config())
    hq = regulator_hessian_q(d.table, d.model, d.gains.K)
    cores = os.cpu_count() or 1
    reps = REPEATS[quick]
    stages = {"stability": lambda: analyse(d.cfg, d.model, d.gains, hq),
              "echo loop": lambda: echo_loop_margins(d.cfg, d.model, d.gains)}
    for busy in (0, cores - 1):
        for threads in (1, cores):
            with busy_cores(busy):
                load = load_average()
                with threadpool_limits(limits=threads, user_api="blas"):
                    for name, fn in stages.items():
                        walls = []
                        for _ in range(reps):
                            t0 = time.perf_counter()
                            fn()
                            walls.append(time.perf_counter() - t0)
                        med = statistics.median(walls)
                        sec.data[f"{name}: blas{threads}_busy{busy}"] = {
                            "walls_s": walls, "median_s": med, "load_average_before": load}
                        sec.add(f"{name} stage of the default design, BLAS on {threads} "
                                f"thread(s), {busy} busy-loop process(es) beside it on {cores} "
                                f"cores (median of {reps}; load average before {load:.1f})",
                                fmt_s(med))
    sec.notes.append("run_design limits BLAS to one thread (threadpoolctl): the 1-thread "
                     "rows are what a design gets")
    return sec


def main(argv: list[str] | None = None) -> int:
    """Print the four figures."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.blas_threads", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="one repeat per case")
    args = ap.parse_args(argv)
    sec = run_section(args.quick)
    for r in sec.rows:
        print(f"{r.metric}: {r.value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
