"""``bottomfollow bound [CONFIG] --seabed S [--preview full|sensor|DISTANCE_M] [--json]
[--out DIR]`` (``docs/interfaces.md``): the physical limit (:mod:`..bound`).

Without ``--preview`` both limits are computed: the JSON's top level is the full-preview
limit and ``sensor_preview`` the sensor-preview reference. With ``--preview full`` only
the first; with ``sensor`` or a distance (m ahead of the vehicle) only the second, at the
top level. ``--out DIR`` also flies the regulator (nominal, the configuration's echo
sounder) on the same window and writes ``bound.json`` and ``bound.png`` (the bounds
beside the regulator's run). Exit 2 on bad input (one line naming the option), 1 when a
solve does not converge.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from ..bound import BoundOptions, BoundResult, bound
from ..config import Config, ConfigError, load_config
from ..outdir import check_output_dir, write_output_dir
from ..seabed import resolve_seabed
from ..sim import SimOptions, SimResult, sensors, simulate
from ..strictjson import clean
from .sim import SEABED_HELP, with_sensor


def register(subparsers: Any) -> None:
    """Add ``bound`` to the ``bottomfollow`` subparsers."""
    d = BoundOptions()
    p = subparsers.add_parser(
        "bound", help="the physical limit: trajectory optimisation knowing the seabed",
        description="The best tracking any controller could reach on SEABED with the "
        "design's vehicle (kinematics, heave, first-order autopilots) and limits (q_max, "
        "u_max, theta_max, the survey speed held): min int e^2 dt by direct multiple "
        "shooting (RK4) and IPOPT, with the whole seabed known (full preview), and a "
        "receding horizon that knows only the seabed behind the vehicle and what its beam "
        "reaches ahead at h_d (sensor preview; the better of chasing it and flying the "
        "mean). Metrics on e = z_s(x) - h_d - z over [t_ss, t_f], as simulate.")
    p.add_argument("config", nargs="?", default=None, help="configuration TOML file "
                   "(default: the paper's, Tables 1 and 2, T_x = 100 m)")
    p.add_argument("--seabed", required=True, metavar="SEABED", help=SEABED_HELP)
    p.add_argument("--preview", default=None, metavar="full|sensor|DISTANCE_M",
                   help="full (the whole seabed known), sensor (what the configured beam "
                   "reaches ahead at h_d) or a distance ahead in metres; default: full and "
                   "sensor")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", default=None, metavar="DIR", help="also fly the regulator and "
                   "write DIR/bound.json and DIR/bound.png")
    p.add_argument("--force", action="store_true", help="write into a folder that holds files "
                   "bottomfollow did not write (same-named files are overwritten)")
    p.add_argument("--t-final", type=float, default=d.t_final, metavar="S",
                   help=f"final time t_f (s, default {d.t_final:g})")
    p.add_argument("--t-ss", type=float, default=None, metavar="S",
                   help="start of the window (s, default 0.6 t_f)")
    p.add_argument("--sensor", default=None, metavar="NAME",
                   help="echo sounder whose beam gives the sensor preview (and that the "
                   "regulator flies with --out): " + ", ".join(sensors.PRESETS)
                   + "; default: the config's [sensor] preset")
    p.add_argument("--workers", type=int, default=None, metavar="W",
                   help="processes (default: all cores)")
    p.set_defaults(func=cmd_bound)


def parse_preview(text: str | None) -> tuple[bool, bool, float | None]:
    """``--preview``: (full, sensor, preview_m); :class:`ConfigError` naming it."""
    if text is None:
        return True, True, None
    key = str(text).strip().lower()
    if key == "full":
        return True, False, None
    if key == "sensor":
        return False, True, None
    try:
        dist = float(key)
    except ValueError:
        raise ConfigError("--preview", f"expected full, sensor or a distance in metres, got "
                          f"{text!r}") from None
    if not (math.isfinite(dist) and abs(dist) <= 100.0):
        raise ConfigError("--preview", f"a distance must be finite and within +/-100 m, got "
                          f"{text!r}")
    return False, True, dist


def bound_json(cfg: Config, seabed_name: str, res: BoundResult, preview: str | None
               ) -> dict[str, Any]:
    """The ``bound --json`` object (``docs/interfaces.md`` keys at the top level)."""
    sensor = res.sensor_json()
    if res.full is not None:
        out: dict[str, Any] = dict(res.full.metrics)
        out["limit"] = "full preview"
        if sensor is not None:
            out["sensor_preview"] = sensor
    elif sensor is not None:
        out = dict(sensor)
        out["limit"] = "sensor preview"
    else:
        raise ConfigError("--preview", "nothing was computed")
    out.update({"preview": preview or "full,sensor", "preview_m": res.preview_m,
                "config": cfg.name, "seabed": seabed_name, "wall_s": round(res.wall_s, 3),
                "workers": res.workers})
    cleaned: dict[str, Any] = clean(out)
    return cleaned


def _regulator(cfg: Config, seabed: Any, o: BoundOptions) -> SimResult:
    from ..design import run_design

    opts = SimOptions(t_final=o.t_final, t_ss=o.t_ss, sensor=sensors.from_config(cfg))
    return simulate(cfg, seabed, "regulator", opts, design=run_design(cfg))


def cmd_bound(args: argparse.Namespace) -> int:
    """``bottomfollow bound [CONFIG] --seabed S [--preview ...] [--json] [--out DIR]``."""
    from ..report.bound import bound_figure

    cfg = with_sensor(load_config(args.config), args.sensor)
    full, sensor, dist = parse_preview(args.preview)
    seabed = resolve_seabed(str(args.seabed))
    o = BoundOptions(t_final=float(args.t_final), t_ss=args.t_ss, full=full, sensor=sensor,
                     preview_m=dist, workers=args.workers)
    o.validate(seabed, cfg.mission.V_d)
    if args.out is not None:
        check_output_dir(args.out, force=args.force, names=["bound.json", "bound.png"],
                         command="bound")
    res = bound(cfg, seabed, o)
    out = bound_json(cfg, seabed.name, res, args.preview)
    if args.out is not None:
        reg = _regulator(cfg, seabed, o)
        out["regulator"] = clean({k: reg.metrics[k] for k in (
            "e_ss_rms", "e_ss_inf", "altitude_min", "theta_max_deg", "converged")})
        files: dict[str, str | bytes] = {
            "bound.json": json.dumps(out, indent=2, allow_nan=False) + "\n",
            "bound.png": bound_figure(res, seabed, cfg, reg)}
        write_output_dir(args.out, files, command="bound", force=args.force)
    if args.json:
        print(json.dumps(out, allow_nan=False))
    else:
        print(_summary(cfg, seabed.name, res, out, args.out))
    return 0


def _line(label: str, m: dict[str, Any]) -> str:
    return (f"  {label}: e_ss_rms {m['e_ss_rms']:.4g} m, e_ss_inf {m['e_ss_inf']:.4g} m, "
            f"altitude min {m['altitude_min']:.3f} m, |pitch| max {m['theta_max_deg']:.1f} deg "
            f"({m['solver_status']}, {m['solves']} solves)")


def _summary(cfg: Config, name: str, res: BoundResult, out: dict[str, Any],
             folder: str | None) -> str:
    lines = [f"bottomfollow bound '{cfg.name}': seabed {name}, window [{out['t_ss']:g}, "
             f"{out['t_f']:g}] s ({res.wall_s:.1f} s, {res.workers} processes)"]
    if res.full is not None:
        lines.append(_line("full preview", res.full.metrics))
    if res.chase is not None and res.mean is not None and res.sensor is not None:
        lines.append(f"  sensor preview ({res.preview_m:.3g} m ahead): the better of")
        lines.append(_line("  chasing the seen seabed", res.chase.metrics))
        lines.append(_line("  flying its mean", res.mean.metrics))
    if "regulator" in out:
        r = out["regulator"]
        lines.append(f"  regulator (nominal, {cfg.sensor.preset}): e_ss_rms {r['e_ss_rms']:.4g} "
                     f"m, e_ss_inf {r['e_ss_inf']:.4g} m")
    if folder is not None:
        lines.append(f"  wrote {Path(folder)}/ (bound.json, bound.png)")
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return "\n".join(lines)
