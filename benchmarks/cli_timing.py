"""Start-up time of the command line: ``bottomfollow --version`` and ``bottomfollow design``.

Run ``python -m benchmarks.cli_timing [--quick]``. Each command is started as a
fresh process (the console script beside ``sys.executable``, else ``python -m
bottomfollow``) from a temporary folder, after one warm-up run that fills the
byte-code and disk caches; the figure is the median wall time of the repeats.
The byte code goes to a temporary ``PYTHONPYCACHEPREFIX`` (also when
``PYTHONDONTWRITEBYTECODE`` is set, as an installed package has its byte code),
and ``BOTTOMFOLLOW_CACHE`` is a temporary folder of the benchmark's own.
Targets (issue 22, item 3): ``--version`` under 0.5 s (it imports nothing of
the design), ``design`` (the default configuration, written to a temporary
folder) under 1.5 s, imports and the design itself included: python-control,
matplotlib, ``scipy.signal`` and ``scipy.stats`` are imported only by the
commands that use them. ``design`` is timed twice: with the design cache warm
(:mod:`bottomfollow.designer.cache`, filled by the warm-up run: the clearance
table, the stability integral and critical bandwidth, the compiled templates;
the output is the same) and cold (an empty cache folder for each run, the
first design on a machine or after an upgrade).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import Section, fmt_s, load_average, run, timing_verdict

TARGET_VERSION_S = 0.5
TARGET_DESIGN_S = 1.5
#: Repeats (after the warm-up) of each command: full run / ``--quick``.
REPEATS = {False: 7, True: 3}


def command() -> list[str]:
    """The console script installed beside the interpreter, else ``python -m bottomfollow``."""
    script = Path(sys.executable).parent / "bottomfollow"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "bottomfollow"]


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def environment(cache: Path, pycache: Path) -> dict[str, str]:
    """This process's environment with the byte code written to ``pycache`` and the
    design cache in ``cache``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(PYTHONPYCACHEPREFIX=str(pycache), BOTTOMFOLLOW_CACHE=str(cache))
    return env


def wall_times(args: list[str], repeats: int, cwd: Path, cold: bool = False
               ) -> tuple[list[float], list[float]]:
    """Wall and CPU (user + system) times (s) of ``repeats`` runs of the CLI with ``args``,
    after one warm-up run; with ``cold``, each timed run starts with an empty
    ``BOTTOMFOLLOW_CACHE`` (the byte code stays warm). On a loaded machine the CPU time
    is the steadier figure."""
    cmd = [*command(), *args]
    warm = environment(cwd / "cache", cwd / "pycache")
    run(cmd, cwd=cwd, timeout=120.0, env=warm)
    walls, cpus = [], []
    for i in range(repeats):
        env = environment(cwd / f"cold-cache-{i}", cwd / "pycache") if cold else warm
        c0, t0 = _children_cpu_s(), time.perf_counter()
        run(cmd, cwd=cwd, timeout=120.0, env=env)
        walls.append(time.perf_counter() - t0)
        cpus.append(_children_cpu_s() - c0)
    return walls, cpus


def run_section(quick: bool = False) -> Section:
    """The start-up figures as one section (``cli``)."""
    sec = Section("cli")
    reps = REPEATS[quick]
    with tempfile.TemporaryDirectory(prefix="bf_cli_") as tmp:
        work = Path(tmp)
        design = ["design", "--out", str(work / "design")]
        cases = [("bottomfollow --version", ["--version"], TARGET_VERSION_S, False),
                 ("bottomfollow design (default configuration, design cache warm)", design,
                  TARGET_DESIGN_S, False),
                 ("bottomfollow design (default configuration, design cache cold)", design,
                  TARGET_DESIGN_S, True)]
        for label, args, target, cold in cases:
            walls, cpus = wall_times(args, reps, work, cold)
            med = statistics.median(walls)
            sec.data[label] = {"walls_s": walls, "cpu_s": cpus, "median_s": med,
                               "command": command() + args, "design_cache": "cold" if cold
                               else "warm"}
            sec.add(f"{label}: wall time, fresh process (median of {reps}; min "
                    f"{min(walls):.2f} s, max {max(walls):.2f} s; CPU time median "
                    f"{statistics.median(cpus):.2f} s; load average before {load_average():.1f})",
                    fmt_s(med), f"< {target:g} s", timing_verdict(med < target))
    return sec


def main(argv: list[str] | None = None) -> int:
    """Print the figures."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.cli_timing", description=__doc__)
    ap.add_argument("--quick", action="store_true", help=f"{REPEATS[True]} repeats, not "
                    f"{REPEATS[False]}")
    args = ap.parse_args(argv)
    for r in run_section(args.quick).rows:
        print(f"{r.metric}: {r.value} (target {r.target}: {r.status})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
