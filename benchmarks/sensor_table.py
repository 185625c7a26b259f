"""``python -m benchmarks.sensor_table``: the echo-sounder table of the README (issue 12).

Every sensor preset, with and without an AHRS, on the paper's sinusoid
(``paper_sinusoid``) and the shipped seabeds (``real_seabed``), for the regulator
(``bf_step_range`` with the Kalman seabed observer; ``bf_step`` for ``ideal``) and
the two baselines (with the firmware tilt compensation when there is an AHRS).
"Before" is today's regulator design fed the raw range as if it were the vertical
altitude (the design assumes ``ideal`` while the vehicle flies the instrument).

Prints a markdown table of ``e_ss_inf`` (m) / minimum altitude (m) / maximum pitch
(deg, over the window) per run, and writes it with the raw figures to
``benchmarks/results/sensor_table.{md,json}``. ``--quick``: the sinusoid and Bering
only, 600 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

from bottomfollow.designer.cli.sim import with_sensor
from bottomfollow.designer.config import load_config
from bottomfollow.designer.instruments import from_config
from bottomfollow.designer.sim import SimOptions, simulate

RESULTS = Path(__file__).resolve().parent / "results"
PRESETS = ("imagenex852", "ping2", "psa916")
CASES = (("paper_sinusoid", "sinusoid"), ("real_seabed", "bering"),
         ("real_seabed", "monterey_flank"), ("real_seabed", "monterey"),
         ("real_seabed", "portsmouth"))


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Every (case, sensor, AHRS, controller) run; a row each."""
    rows: list[dict[str, Any]] = []
    cases = CASES[:2] if quick else CASES
    t_final = 600.0 if quick else 1000.0
    for cfg_name, seabed in cases:
        base = load_config(cfg_name)
        variants: list[tuple[str, bool, str]] = [("ideal", True, "ideal")]
        for p in PRESETS:
            variants += [(p, True, p), (p, False, f"{p} no AHRS")]
        for preset, ahrs, label in variants:
            cfg = with_sensor(base, preset, no_ahrs=not ahrs)
            opts = SimOptions(t_final=t_final, log_dt=None, sensor=None)
            ctrls = ["regulator", "simple", "pid"]
            for ctrl in ctrls:
                m = simulate(cfg, seabed, ctrl, opts).metrics
                rows.append(_row(cfg_name, seabed, label, ctrl, m))
            if preset != "ideal":  # before: firmware built for the ideal altimeter
                before = dataclasses.replace(cfg, sensor=dataclasses.replace(
                    cfg.sensor, preset="ideal"))
                m = simulate(before, seabed, "regulator",
                             dataclasses.replace(opts, sensor=from_config(cfg))).metrics
                rows.append(_row(cfg_name, seabed, label, "regulator (before)", m))
            print(f"{seabed:15s} {label:22s} " + "  ".join(
                f"{r['controller']}: {r['e_ss_inf']:.3f}/{r['altitude_min']:.2f}"
                for r in rows if r["seabed"] == seabed and r["sensor"] == label), flush=True)
    return rows


def _row(cfg: str, seabed: str, sensor: str, ctrl: str, m: dict[str, Any]) -> dict[str, Any]:
    return {"config": cfg, "seabed": seabed, "sensor": sensor, "controller": ctrl,
            "e_ss_inf": float(m["e_ss_inf"]), "altitude_min": float(m["altitude_min"]),
            "theta_max_deg": float(m["theta_max_deg"]), "q_ref_rms": float(m["q_ref_rms"]),
            "theta_rms_deg": float(m["theta_rms_deg"]), "converged": bool(m["converged"])}


def table(rows: list[dict[str, Any]]) -> str:
    """Markdown: a line per (seabed, sensor), a column per controller."""
    ctrls = ["regulator (before)", "regulator", "simple", "pid"]
    out = ["| seabed | sensor | " + " | ".join(ctrls) + " |",
           "|---|---|" + "---|" * len(ctrls)]
    keys = list(dict.fromkeys((r["seabed"], r["sensor"]) for r in rows))
    for sb, sn in keys:
        cells = []
        for c in ctrls:
            hit = [r for r in rows if (r["seabed"], r["sensor"], r["controller"]) == (sb, sn, c)]
            cells.append("" if not hit else
                         f"{hit[0]['e_ss_inf']:.3f} / {hit[0]['altitude_min']:.2f}"
                         + ("" if hit[0]["altitude_min"] >= 1.0 else " **contact**"))
        out.append(f"| {sb} | {sn} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run, print and write the table."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sensor_table")
    ap.add_argument("--quick", action="store_true", help="sinusoid and Bering, 600 s")
    args = ap.parse_args(argv)
    rows = run(args.quick)
    md = ("e_ss_inf (m) / minimum altitude (m) over the whole run; window [0.6 t_f, t_f]\n\n"
          + table(rows))
    print(md)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "sensor_table.md").write_text(md)
    (RESULTS / "sensor_table.json").write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
