"""Closed-loop simulation speed: real-time factor and Monte Carlo throughput.

Uses the public API of :mod:`designer.simulate` (``simulate``,
``make_controller``, ``monte_carlo``, C back end) on the default design and
the shipped Bering Sea transect, nominal scenario, ``t_f = 1000 s``:

* one run: wall time (median of 3 after a warm-up run that builds the C
  core) and real-time factor ``t_f / wall``; target under 2 s; the same on
  the 6-DOF plant (``6dof-paper``);
* Monte Carlo: 100 runs with perturbed vehicles on 1 and 2 processes (wall
  time, runs per second); target 100 runs under 50 s. ``--quick`` runs 4 runs
  per setting and extrapolates to 100 (marked as such).

If a run raises, its row says so (``CRASHED``, which fails ``--strict``) instead
of giving a number; the other parts still run.
"""

from __future__ import annotations

import os
import statistics
import time
import traceback
from typing import Any

from benchmarks.common import Section, fmt_s, load_average, timing_verdict
from benchmarks.seeds import INPUT_SEEDS
from bottomfollow.designer import sim
from bottomfollow.designer.sim.sixdof import SixDofParams

SEABED = "bering"
T_FINAL = 1000.0
TARGET_RUN_S = 2.0
TARGET_MC_S = 50.0
MC_RUNS = 100
MC_RUNS_QUICK = 4
WORKERS = (1, 2)


def _timed_runs(sim: Any, design: Any, opts: Any, setup: Any, reps: int
                ) -> tuple[list[float], Any]:
    """Wall times of ``reps`` 1000 s runs (after the caller's warm-up) and the last result."""
    walls, res = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        res = sim.simulate(design.cfg, SEABED, "regulator", opts, design=design, backend="c",
                           setup=setup)
        walls.append(time.perf_counter() - t0)
    return walls, res


def run(design: Any, quick: bool = False) -> Section:
    """Both measurements for ``design`` (a :class:`designer.design.Design`)."""
    sec = Section("simulation")
    cfg = design.cfg
    opts = sim.SimOptions(t_final=T_FINAL, log_dt=None)
    sec.data = {"seabed": SEABED, "t_final_s": T_FINAL}
    # one run
    try:
        setup = sim.make_controller("regulator", cfg, design)
        t0 = time.perf_counter()
        first = sim.simulate(cfg, SEABED, "regulator", opts, design=design, backend="c",
                             setup=setup)
        cold = time.perf_counter() - t0
        walls, res = _timed_runs(sim, design, opts, setup, 1 if quick else 3)
        wall = statistics.median(walls)
        sec.data["single_run"] = {"first_s": cold, "walls_s": walls, "median_s": wall,
                                  "backend": res.backend, "converged": res.metrics["converged"],
                                  "e_ss_inf": res.metrics["e_ss_inf"],
                                  "warnings": list(first.warnings)}
        sec.add(f"1000 s closed loop ({SEABED}, C back end), wall time (median of "
                f"{len(walls)}; first run {cold:.2f} s)", fmt_s(wall),
                f"< {TARGET_RUN_S:g} s", timing_verdict(wall < TARGET_RUN_S))
        sec.add("1000 s closed loop: real-time factor (simulated s per wall s)",
                f"{T_FINAL / wall:,.0f}x", f"> {T_FINAL / TARGET_RUN_S:,.0f}x",
                timing_verdict(wall < TARGET_RUN_S))
        sec.add("1000 s closed loop: converged / e_ss_inf",
                f"{res.metrics['converged']} / {res.metrics['e_ss_inf']:.3f} m")
    except Exception as exc:  # the simulator is work in progress: report it
        traceback.print_exc()
        sec.crash("1000 s closed-loop run", exc, f"< {TARGET_RUN_S:g} s")
    # the same run on the 6-DOF plant (paper's autopilot assumptions)
    if hasattr(sim, "Plant"):
        try:
            o6 = sim.SimOptions(t_final=T_FINAL, log_dt=None, plant=sim.Plant.SIXDOF,
                                sixdof=SixDofParams.paper_assumptions())
            sim.simulate(cfg, SEABED, "regulator", o6, design=design, backend="c", setup=setup)
            walls6, r6 = _timed_runs(sim, design, o6, setup, 1 if quick else 3)
            w6 = statistics.median(walls6)
            sec.data["single_run_6dof"] = {"walls_s": walls6, "median_s": w6,
                                           "e_ss_inf": r6.metrics["e_ss_inf"]}
            sec.add(f"1000 s closed loop on the 6-DOF plant (6dof-paper, {SEABED}), wall "
                    f"time (median of {len(walls6)}); e_ss_inf {r6.metrics['e_ss_inf']:.3f} m",
                    fmt_s(w6), f"< {TARGET_RUN_S:g} s", timing_verdict(w6 < TARGET_RUN_S))
        except Exception as exc:
            traceback.print_exc()
            sec.crash("1000 s 6-DOF closed-loop run", exc, f"< {TARGET_RUN_S:g} s")
    # Monte Carlo
    runs = MC_RUNS_QUICK if quick else MC_RUNS
    mc: dict[str, Any] = {}
    sec.data["monte_carlo"] = mc
    for w in WORKERS:
        load = load_average()
        try:
            t0 = time.perf_counter()
            r = sim.monte_carlo(cfg, SEABED, runs=runs, seed=INPUT_SEEDS["timed_monte_carlo"],
                                controller="regulator", options=opts, design=design,
                                workers=w, progress=False)
            wall = time.perf_counter() - t0
        except Exception as exc:
            traceback.print_exc()
            sec.crash(f"Monte Carlo, {w} process(es)", exc, f"100 runs < {TARGET_MC_S:g} s")
            continue
        per100 = wall * MC_RUNS / runs
        conv = r.to_json().get("converged_fraction")
        mc[str(w)] = {"runs": runs, "workers": r.workers, "wall_s": wall,
                      "runs_per_s": runs / wall, "converged_fraction": conv,
                      "projected_100_s": per100, "load_average_before": load}
        what = (f"{runs} runs, extrapolated to 100" if runs != MC_RUNS else "100 runs")
        sec.add(f"Monte Carlo x 1000 s, {w} process(es): wall time for 100 runs ({what}); "
                f"{runs / wall:.2f} runs/s, converged {conv:.0%}; load average before "
                f"{load:.1f} on {os.cpu_count()} cores", fmt_s(per100),
                f"< {TARGET_MC_S:g} s", timing_verdict(per100 < TARGET_MC_S))
    if "1" in mc and "2" in mc:
        sec.add("Monte Carlo speed-up 2 processes vs 1",
                f"{mc['1']['wall_s'] / mc['2']['wall_s']:.2f}x")
    return sec
