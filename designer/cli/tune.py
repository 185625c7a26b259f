"""``bottomfollow tune SURVEY [--out DIR] [--dask ADDRESS]`` (``docs/interfaces.md``).

:func:`register` adds the subcommand to the lead's parser (:mod:`designer.cli`); the
handler checks ``--out`` before any work, runs :func:`bottomfollow.designer.tune.tune`,
writes ``config.toml``, ``tune.json``, ``report.md`` and the PNGs with
:func:`~bottomfollow.designer.outdir.write_output_dir` and returns 0. Bad input
raises ``ConfigError``/``SeabedError`` (exit 2, one line). No safe candidate on the
training cuts: exit 1, nothing written. The chosen design closer to the seabed than the
clearance on a held-out cut: the report is written without ``config.toml``, exit 1.
SURVEY may be the file name of a shipped grid (``portsmouth_sh2007_grid.npz``, ...).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from ..config import ConfigError, load_config
from ..seabed import SeabedError, bathymetry_dir
from ..sim import sensors
from ..sim.dask import check_dask_address
from ..tune import DEFAULT_SENSOR, Criterion, TuneOptions
from .outputs import check_out, input_files, write_out
from .progress import progress_lines, show_bars

#: The base configuration when ``--config`` is not given.
DEFAULT_BASE = "real_seabed"
#: The files ``tune`` writes (besides the manifest).
TUNE_FILES = ("config.toml", "tune.json", "report.md", "survey_map.png", "spectrum.png",
              "held_out_e_ss_inf.png")


def shipped_grids() -> list[str]:
    """File names of the survey grids shipped with the package."""
    return sorted(q.name for q in bathymetry_dir().glob("*.npz"))


def resolve_survey(survey: str) -> str:
    """``survey`` as given if it exists, else the shipped grid of that file name
    (:class:`SeabedError`, one line listing the shipped grids, if neither)."""
    p = Path(survey)
    if p.exists() or len(p.parts) != 1:
        return survey
    shipped = bathymetry_dir() / survey
    if shipped.is_file():
        return str(shipped)
    raise SeabedError(f"{survey}: no such survey file, nor a shipped grid (shipped: "
                      + ", ".join(shipped_grids()) + ")")


def register(subparsers: Any) -> None:
    """Add ``tune`` to the ``bottomfollow`` subparsers."""
    d = TuneOptions()
    p = subparsers.add_parser(
        "tune", help="design for a surveyed area: pick T_x, N and the box by simulation",
        description="Read a survey grid (BAG, GeoTIFF or a folder of tiles, XYZ/CSV, npz), "
        "draw random straight cuts through its covered cells, propose exo-systems from the "
        "training cuts' spectrum, fly every candidate design over the training cuts (disturbed "
        "scenario, a real echo sounder), choose by the criterion, and report the chosen design "
        "on held-out cuts against the simple and pid baselines.")
    p.add_argument("survey", metavar="SURVEY", help="survey file or folder of GeoTIFF tiles, "
                   "or the file name of a shipped grid: " + ", ".join(shipped_grids()))
    p.add_argument("--out", default="build/tune", help="output folder (default build/tune)")
    p.add_argument("--force", action="store_true", help="write into a folder that holds files "
                   "bottomfollow did not write (same-named files are overwritten)")
    p.add_argument("--config", default=DEFAULT_BASE, metavar="BASE",
                   help=f"base configuration: everything but [exo] and the box (default "
                   f"{DEFAULT_BASE})")
    p.add_argument("--sensor", default=None, metavar="NAME",
                   help="echo sounder of the runs: " + ", ".join(sensors.PRESETS)
                   + f" (default: the base's [sensor] preset if not ideal, else {DEFAULT_SENSOR})")
    p.add_argument("--train-cuts", type=int, default=d.train_cuts, metavar="N",
                   help=f"training cuts (default {d.train_cuts})")
    p.add_argument("--test-cuts", type=int, default=d.test_cuts, metavar="N",
                   help=f"held-out cuts (default {d.test_cuts})")
    p.add_argument("--t-final", type=float, default=d.t_final, metavar="S",
                   help=f"duration of every run (s, default {d.t_final:g}; metrics on the last "
                   "75 %%)")
    p.add_argument("--cut-length", type=float, default=None, metavar="M",
                   help="length of every cut (m; default: 1.05 V_d t_final, rounded up)")
    p.add_argument("--seed", type=int, default=d.seed, help=f"seed of the cuts and the noise "
                   f"(default {d.seed})")
    p.add_argument("--max-candidates", type=int, default=d.max_candidates, metavar="N",
                   help=f"candidates from the survey analysis, besides the base (default "
                   f"{d.max_candidates})")
    p.add_argument("--max-harmonics", type=int, default=d.max_harmonics, metavar="N",
                   help=f"largest N proposed, 1 to 3 (default {d.max_harmonics})")
    p.add_argument("--observer-scales", default=",".join(f"{v:g}" for v in d.observer_scales),
                   metavar="F,F", help="seabed observers tried with every candidate: the "
                   "base's gains.L2_poles times each factor (default "
                   + ",".join(f"{v:g}" for v in d.observer_scales) + ")")
    p.add_argument("--mounts", default=",".join(f"{v:g}" for v in d.mounts_deg),
                   metavar="DEG,DEG", help="echo-sounder mount angles tried with every "
                   "candidate (sensor.mount_deg, deg forward, within +/-45; default "
                   + ",".join(f"{v:g}" for v in d.mounts_deg) + ")")
    p.add_argument("--criterion", default=d.criterion.value,
                   choices=[c.value for c in Criterion],
                   help="statistic of e_ss_inf over the training cuts that ranks the "
                   f"candidates (default {d.criterion.value})")
    p.add_argument("--pitch-budget-deg", type=float, default=None, metavar="DEG",
                   help="largest pitch of a feasible candidate (deg; default: the base's "
                   "limits.theta_max_deg)")
    p.add_argument("--min-altitude", type=float, default=d.min_altitude_m, metavar="M",
                   help=f"smallest altitude of a feasible candidate (m, default "
                   f"{d.min_altitude_m:g}: no seabed contact)")
    p.add_argument("--nominal", action="store_true",
                   help="fly the nominal scenario instead of the disturbed one")
    p.add_argument("--workers", type=int, default=None, metavar="W",
                   help="local worker processes (default: all cores)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="fly the runs on the dask.distributed scheduler at ADDRESS (e.g. "
                   "tcp://127.0.0.1:8786; same results as locally)")
    p.add_argument("-v", "--verbose", action="store_true", help="every progress message on "
                   "stderr (default: on a terminal; otherwise one line per stage)")
    p.set_defaults(func=cmd_tune)


def _options(args: argparse.Namespace) -> TuneOptions:
    try:
        criterion = Criterion(args.criterion)
    except ValueError:
        raise ConfigError("--criterion", f"unknown criterion {args.criterion!r}; choose one "
                          "of " + ", ".join(c.value for c in Criterion)) from None
    try:
        scales = tuple(float(v) for v in str(args.observer_scales).split(","))
    except ValueError:
        raise ConfigError("--observer-scales", f"expected numbers separated by commas, got "
                          f"{args.observer_scales!r}") from None
    try:
        mounts = tuple(float(v) for v in str(args.mounts).split(","))
    except ValueError:
        raise ConfigError("--mounts", f"expected angles (deg) separated by commas, got "
                          f"{args.mounts!r}") from None
    o = TuneOptions(train_cuts=args.train_cuts, test_cuts=args.test_cuts,
                    cut_length_m=args.cut_length, t_final=args.t_final, seed=args.seed,
                    max_candidates=args.max_candidates, max_harmonics=args.max_harmonics,
                    observer_scales=scales, mounts_deg=mounts, criterion=criterion,
                    pitch_budget_deg=args.pitch_budget_deg,
                    min_altitude_m=args.min_altitude, sensor=args.sensor,
                    disturbed=not args.nominal, workers=args.workers, dask=args.dask)
    o.validate()
    if o.dask is not None:
        check_dask_address(o.dask)  # a missing extra or a bad address: before any work
    return o


def command_line(args: argparse.Namespace) -> str:
    """The command as recorded in the files: every option that changes the result, none
    that does not (``--out``, ``--force``, ``-v``, ``--workers``, ``--dask``)."""
    parts = ["bottomfollow", "tune", str(args.survey), "--config", str(args.config)]
    if args.sensor is not None:
        parts += ["--sensor", str(args.sensor)]
    parts += ["--train-cuts", str(args.train_cuts), "--test-cuts", str(args.test_cuts),
              "--t-final", f"{args.t_final:g}"]
    if args.cut_length is not None:
        parts += ["--cut-length", f"{args.cut_length:g}"]
    parts += ["--seed", str(args.seed), "--max-candidates", str(args.max_candidates),
              "--max-harmonics", str(args.max_harmonics), "--observer-scales",
              ",".join(f"{float(v):g}" for v in str(args.observer_scales).split(",")),
              "--mounts", ",".join(f"{float(v):g}" for v in str(args.mounts).split(",")),
              "--criterion", str(args.criterion)]
    if args.pitch_budget_deg is not None:
        parts += ["--pitch-budget-deg", f"{args.pitch_budget_deg:g}"]
    parts += ["--min-altitude", f"{args.min_altitude:g}"]
    if args.nominal:
        parts.append("--nominal")
    return " ".join(shlex.quote(p) for p in parts)


def cmd_tune(args: argparse.Namespace) -> int:
    """``bottomfollow tune SURVEY [--out DIR] ...``."""
    from ..report.tune import count_wins, tune_files
    from ..tune import tune

    base = load_config(args.config)
    options = _options(args)
    survey = resolve_survey(str(args.survey))
    inputs = input_files(survey, args.config)
    check_out(args, "tune", TUNE_FILES, inputs)
    say = progress_lines(bool(args.verbose))
    t0 = time.perf_counter()
    result = tune(survey, base, options, base_source=str(args.config), progress=say,
                  bars=show_bars(bool(args.verbose)))
    command = command_line(args)
    say("writing the report ...")
    files = tune_files(result, command)
    if not result.held_out_clear:
        files.pop("config.toml")  # nothing a user could take for a safe design
    out = write_out(args, files, "tune", inputs)
    c = result.chosen
    wins = count_wins(result.test_runs)
    reg = result.test_runs["regulator"]
    alts = [m.get("altitude_min") for m in reg]
    low = [a for a in alts if a is not None]
    n_close = sum(1 for a in alts if a is None or a < options.min_altitude_m)
    lowest = f"{min(low):.2f} m" if low else "n/a"
    if result.held_out_clear:
        print(f"bottomfollow tune '{args.survey}': clearance kept: lowest altitude {lowest} on "
              f"{len(reg)} held-out cuts (at least {options.min_altitude_m:g} m); chose "
              f"{c.label}, N = {c.N}, T_x = {c.T_x:.4g} m, box {c.half_width:.3g} m")
    else:
        print(f"bottomfollow tune '{args.survey}': NOT SAFE: the chosen design {c.label} came "
              f"below {options.min_altitude_m:g} m on {n_close} of {len(reg)} held-out cuts "
              f"(lowest altitude {lowest}); no config.toml written, see {out}/report.md")
    print(f"  training: {options.criterion.value} e_ss_inf {c.score:.3g} m on "
          f"{options.train_cuts} cuts, clearance and pitch budget kept on every one")
    print(f"  held-out: beats both baselines on {wins['both']} of {wins['n']} cuts (simple "
          f"{wins['simple']}, pid {wins['pid']}); sensor {result.sensor}"
          + (f", dask {options.dask}" if options.dask else ""))
    print(f"  wrote {out}/ ({', '.join(sorted(files))}) in {time.perf_counter() - t0:.1f} s")
    if not result.held_out_clear:
        print(f"error: no safe design: {c.label}, the best on the training cuts, came below "
              f"{options.min_altitude_m:g} m of altitude on {n_close} of {len(reg)} held-out "
              "cuts", file=sys.stderr)
        return 1
    return 0
