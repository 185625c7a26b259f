"""``python -m benchmarks.sensor_table``: the echo-sounder table of the README (issue 12).

Every sensor preset, with and without an AHRS, on the paper's sinusoid
(``paper_sinusoid``) and the shipped seabeds (``real_seabed``), for the regulator
(``bf_step_range`` with the Kalman seabed observer; ``bf_step`` for ``ideal``) and
the two baselines (with the firmware tilt compensation when there is an AHRS).
"Before" is today's regulator design fed the raw range as if it were the vertical
altitude (the design assumes ``ideal`` while the vehicle flies the instrument).

Prints a markdown table of ``e_ss_inf`` (m) / minimum altitude (m) per run, and a
second one for the disturbed scenario (``Scenario.from_config``) with the default
preset: Bering, the Monterey flank and 16 random Monterey cuts per report seed
(:data:`benchmarks.seeds.REPORT_SEEDS`, ``random_transects(grid, 16, 600, seed)``,
starting 5 m above the target), with ``q_ref_rms`` and the pitch on the window and
the win count per seed and over all of them, and, nominal, the regulator's lowest
altitude and largest pitch over the same cuts with every preset with and without an
AHRS; writes them with the raw figures to ``benchmarks/results/sensor_table.{md,json}``.
``--quick``: the sinusoid and Bering only, 600 s, no disturbed table. ``--only
PART`` (``sensors``, ``disturbed``, ``cuts``) runs one of the three tables and
writes ``sensor_table_PART.{md,json}``. ``--seeds tuning`` draws the cuts from
:data:`benchmarks.seeds.TUNING_SEEDS` instead (for tuning; never for the README).

Seed protocol (:mod:`benchmarks.seeds`): the README's figures are from the report
seeds; the noise of each run is ``SimOptions``' default seed, the same for every
controller.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

from benchmarks.seeds import REPORT_SEEDS, TUNING_SEEDS
from bottomfollow.designer.cli.sim import with_sensor
from bottomfollow.designer.config import DEFAULT_SENSOR, load_config
from bottomfollow.designer.design import run_design
from bottomfollow.designer.instruments import from_config
from bottomfollow.designer.seabed.catalogue import bathymetry_dir
from bottomfollow.designer.seabed.grid import load_grid, random_transects
from bottomfollow.designer.sim import SimOptions, simulate
from bottomfollow.designer.sim.scenario import Scenario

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


def random_cuts(seeds: tuple[int, ...], count: int = 16) -> list[tuple[int, Any]]:
    """``(seed, cut)`` pairs: ``count`` random 600-m Monterey cuts per seed."""
    grid = load_grid(bathymetry_dir() / "monterey_canyon_grid.npz")
    return [(seed, sb) for seed in seeds for sb in random_transects(grid, count, 600.0, seed)]


def cut_name(seed: int | None, sb: Any) -> str:
    """The table's name of a cut: its seed and its index (``s1001/cut3``)."""
    return f"s{seed}/{sb.name}"


def disturbed(seeds: tuple[int, ...] = REPORT_SEEDS, count: int = 16) -> list[dict[str, Any]]:
    """Regulator, simple and pid with the default preset and the disturbed scenario."""
    cfg = with_sensor(load_config("real_seabed"), DEFAULT_SENSOR)
    seabeds: list[tuple[int | None, Any]] = [(None, "bering"), (None, "monterey_flank")]
    seabeds += random_cuts(seeds, count)
    d = run_design(cfg)
    rows = []
    for seed, sb in seabeds:
        name = sb if isinstance(sb, str) else cut_name(seed, sb)
        z0 = None if isinstance(sb, str) else float(sb.depth_at(0.0)) - cfg.mission.h_d - 5.0
        for ctrl in ("regulator", "simple", "pid"):
            opts = SimOptions(t_final=1000.0, log_dt=None, sensor=None, z0=z0,
                              scenario=Scenario.from_config(cfg))
            m = simulate(cfg, sb, ctrl, opts, design=d).metrics
            r = _row("real_seabed", name, DEFAULT_SENSOR + " disturbed", ctrl, m)
            r["theta_max_ss_deg"] = float(m["theta_max_ss_deg"])
            r["cut_seed"] = seed
            rows.append(r)
        print(name, "  ".join(f"{r['controller']}: {r['e_ss_inf']:.3f}" for r in rows[-3:]),
              flush=True)
    return rows


def cut_safety(seeds: tuple[int, ...] = REPORT_SEEDS, count: int = 16) -> str:
    """Nominal runs of the regulator over the random Monterey cuts, every preset with and
    without an AHRS: the lowest altitude and the largest pitch (markdown)."""
    base = load_config("real_seabed")
    cuts = [sb for _, sb in random_cuts(seeds, count)]
    out = [f"| preset | AHRS | lowest altitude over {len(cuts)} cuts (m) | largest pitch (deg) |",
           "|---|---|---|---|"]
    for preset in PRESETS:
        for ahrs in (True, False):
            cfg = with_sensor(base, preset, no_ahrs=not ahrs)
            d = run_design(cfg)
            alt, pitch = [], []
            for sb in cuts:
                z0 = float(sb.depth_at(0.0)) - cfg.mission.h_d - 5.0
                m = simulate(cfg, sb, "regulator", SimOptions(t_final=1000.0, log_dt=None,
                                                              sensor=None, z0=z0),
                             design=d).metrics
                alt.append(float(m["altitude_min"]))
                pitch.append(float(m["theta_max_deg"]))
            out.append(f"| {preset} | {'yes' if ahrs else 'no'} | {min(alt):.2f} | "
                       f"{max(pitch):.1f} |")
            print(out[-1], flush=True)
    return "\n".join(out) + "\n"


def disturbed_table(rows: list[dict[str, Any]]) -> str:
    """Markdown, a line per seabed, and the win count over the random cuts, per seed and
    in all."""
    out = ["| seabed | regulator | simple | pid | regulator wins both | q_ref_rms reg / pid "
           "(rad/s) | pitch on the window reg (deg) |", "|---|---|---|---|---|---|---|"]
    names = list(dict.fromkeys(r["seabed"] for r in rows))
    wins: dict[int, list[bool]] = {}
    for name in names:
        by = {r["controller"]: r for r in rows if r["seabed"] == name}
        reg, sim_, pid = by["regulator"], by["simple"], by["pid"]
        win = reg["e_ss_inf"] < sim_["e_ss_inf"] and reg["e_ss_inf"] < pid["e_ss_inf"]
        if reg.get("cut_seed") is not None:
            wins.setdefault(int(reg["cut_seed"]), []).append(win)
        contact = "" if reg["altitude_min"] >= 1.0 else " **contact**"
        out.append(f"| {name} | {reg['e_ss_inf']:.3f}{contact} | {sim_['e_ss_inf']:.3f} | "
                   f"{pid['e_ss_inf']:.3f} | {'yes' if win else 'no'} | "
                   f"{reg['q_ref_rms']:.3f} / {pid['q_ref_rms']:.3f} | "
                   f"{reg['theta_max_ss_deg']:.1f} |")
    out.append("")
    per_seed = ", ".join(f"seed {seed}: {sum(w)} of {len(w)}" for seed, w in wins.items())
    total = [w for ws in wins.values() for w in ws]
    out.append(f"Random Monterey cuts: the regulator is below both baselines on {sum(total)} of "
               f"{len(total)} ({per_seed}).")
    return "\n".join(out) + "\n"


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
    ap.add_argument("--only", choices=("sensors", "disturbed", "cuts"),
                    help="one of the three tables (writes sensor_table_PART.{md,json})")
    ap.add_argument("--seeds", choices=("report", "tuning"), default="report",
                    help="draws of the random cuts: benchmarks.seeds.REPORT_SEEDS (default, "
                         "the README's) or TUNING_SEEDS")
    args = ap.parse_args(argv)
    seeds = REPORT_SEEDS if args.seeds == "report" else TUNING_SEEDS
    parts = ("sensors",) if args.quick else (args.only,) if args.only else (
        "sensors", "disturbed", "cuts")
    rows: list[dict[str, Any]] = []
    md = f"Random cuts drawn with the {args.seeds} seeds {', '.join(map(str, seeds))}\n\n"
    if "sensors" in parts:
        rows += run(args.quick)
        md += ("e_ss_inf (m) / minimum altitude (m) over the whole run; window [0.6 t_f, t_f]"
               "\n\n" + table(rows))
    if "disturbed" in parts:
        drows = disturbed(seeds)
        rows += drows
        md += "\nDisturbed scenario, default preset (real_seabed.toml)\n\n" + disturbed_table(drows)
    if "cuts" in parts:
        md += "\nRegulator, nominal, random Monterey cuts\n\n" + cut_safety(seeds)
    print(md)
    RESULTS.mkdir(exist_ok=True)
    stem = "sensor_table" + (f"_{args.only}" if args.only else "")
    (RESULTS / f"{stem}.md").write_text(md)
    (RESULTS / f"{stem}.json").write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
