"""``python -m benchmarks.baselines_table``: the regulator against the tuned baselines.

The default echo sounder (:data:`~bottomfollow.designer.config.DEFAULT_SENSOR`, with an
AHRS) and the disturbed scenario (``--disturbances``), 1000 s runs, each seabed flown
with every seed of :data:`benchmarks.seeds.REPORT_SEEDS` (the noise seed; seeds no
tuning looked at): a flat seabed, Bering, the Monterey flank and Portsmouth on
``real_seabed.toml``, the paper's sinusoid on ``paper_sinusoid.toml``. For each
controller (the regulator, ``simple``, ``pid`` with its preset's tuned gains) prints the
mean over the seeds of ``e_ss_rms`` (m) and of the fraction of the window ``q_ref`` is
at its limit, with their range, as a markdown table, and writes it with the raw figures
to ``benchmarks/results/baselines_table.{md,json}``. ``--t-final`` shortens the runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.seeds import REPORT_SEEDS
from bottomfollow.designer.cli.sim import with_sensor
from bottomfollow.designer.config import DEFAULT_SENSOR, load_config
from bottomfollow.designer.design import run_design
from bottomfollow.designer.sim import SimOptions, simulate
from bottomfollow.designer.sim.scenario import Scenario

RESULTS = Path(__file__).resolve().parent / "results"
CASES = (("real_seabed", "family:flat"), ("real_seabed", "bering"),
         ("real_seabed", "monterey_flank"), ("real_seabed", "portsmouth"),
         ("paper_sinusoid", "sinusoid"))
CONTROLLERS = ("regulator", "simple", "pid")


def run(t_final: float = 1000.0, controllers: tuple[str, ...] = CONTROLLERS
        ) -> list[dict[str, Any]]:
    """Every (case, controller, seed) run; a row each."""
    rows: list[dict[str, Any]] = []
    for cfg_name, seabed in CASES:
        cfg = with_sensor(load_config(cfg_name), DEFAULT_SENSOR)
        design = run_design(cfg) if "regulator" in controllers else None
        for ctrl in controllers:
            for seed in REPORT_SEEDS:
                opts = SimOptions(t_final=t_final, log_dt=None, sensor=None, seed=seed,
                                  scenario=Scenario.from_config(cfg))
                m = simulate(cfg, seabed, ctrl, opts, design=design).metrics
                rows.append({"config": cfg_name, "seabed": seabed, "controller": ctrl,
                             "seed": seed, "e_ss_rms": m["e_ss_rms"],
                             "q_sat": m["q_saturated_fraction"],
                             "altitude_min": m["altitude_min"],
                             "q_ref_rms": m["q_ref_rms"]})
            sel = [r for r in rows if r["seabed"] == seabed and r["controller"] == ctrl]
            print(f"{seabed:15s} {ctrl:9s} e_ss_rms "
                  + " ".join(f"{r['e_ss_rms']:.3f}" for r in sel), flush=True)
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    """The markdown table: mean (min-max) over the seeds."""
    ctrls = [c for c in CONTROLLERS if any(r["controller"] == c for r in rows)]
    head = "| seabed | " + " | ".join(f"{c} e_ss_rms (m) | {c} q_sat" for c in ctrls)
    out = [head + " |", "|---" * (1 + 2 * len(ctrls)) + "|"]
    for _cfg, seabed in CASES:
        cells = [seabed]
        for ctrl in ctrls:
            sel = [r for r in rows if r["seabed"] == seabed and r["controller"] == ctrl]
            for key, fmt in (("e_ss_rms", ".3f"), ("q_sat", ".3f")):
                v = np.array([r[key] for r in sel], dtype=float)
                cells.append(f"{np.mean(v):{fmt}} ({np.min(v):{fmt}}-{np.max(v):{fmt}})")
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.baselines_table",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--t-final", type=float, default=1000.0, help="run length (s)")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS),
                    help="comma-separated controllers (default: all)")
    a = ap.parse_args(argv)
    ctrls = tuple(c for c in a.controllers.split(",") if c)
    if not ctrls or any(c not in CONTROLLERS for c in ctrls):
        print(f"error: --controllers: choose among {', '.join(CONTROLLERS)}", file=sys.stderr)
        return 2
    rows = run(a.t_final, ctrls)
    md = table(rows)
    print(md)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "baselines_table.md").write_text(md + "\n", encoding="utf-8")
    (RESULTS / "baselines_table.json").write_text(json.dumps(
        {"t_final": a.t_final, "seeds": list(REPORT_SEEDS), "sensor": DEFAULT_SENSOR,
         "rows": rows}, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
