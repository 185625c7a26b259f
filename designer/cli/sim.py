"""``bottomfollow simulate`` and ``bottomfollow montecarlo`` (``docs/interfaces.md``).

:func:`register` adds both subcommands to the lead's parser
(:mod:`designer.cli`). Each handler returns the exit code (0). Bad input
raises :class:`designer.config.ConfigError` or
:class:`designer.seabed.SeabedError` (the CLI maps them to exit 2 with a
one-line message); a run that cannot be done raises
:class:`designer.simulate.SimulationError` (a ``RuntimeError``: exit 1).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

from ..config import DEFAULT_SENSOR, Config, ConfigError, load_config, shipped_examples
from ..seabed import Seabed, resolve_seabed
from ..sim import (
    BACKENDS,
    CONTROLLERS,
    PLANTS,
    MonteCarloResult,
    Plant,
    Scenario,
    SimOptions,
    SimResult,
    check_dask_address,
    monte_carlo,
    sensors,
    simulate,
    timed_sensors,
)
from ..sim.sixdof import SixDofParams

SEABED_HELP = ("'sinusoid' (the paper's 48 + 5 sin(0.2 x + pi/4)), 'portsmouth', 'bering', "
               "'monterey', 'monterey_flank' (shipped transects), a CSV file with columns "
               "x_m,depth_m, or GRID.npz:X0,Y0:X1,Y1 (a 1 m bilinear cut of a grid between "
               "two points in grid-local metres; a bare name is looked up in the shipped "
               "bathymetry folder)")


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default=None, help="configuration TOML file, or the "
                   "name of a shipped example: " + ", ".join(shipped_examples())
                   + " (default: the paper's, Tables 1 and 2, T_x = 100 m; the sinusoid "
                   "wants paper_sinusoid)")
    p.add_argument("--seabed", required=True, metavar="SEABED", help=SEABED_HELP)
    p.add_argument("--controller", default="regulator", choices=CONTROLLERS,
                   help="regulator (default, the paper's output regulator), simple (the "
                   "paper's simpler controller, Section 5) or pid (conventional altitude hold)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--t-final", type=float, default=1000.0, metavar="S",
                   help="final time t_f (s, default 1000)")
    p.add_argument("--t-ss", type=float, default=None, metavar="S",
                   help="start of the steady-state window (s, default 0.6 t_f)")
    p.add_argument("--z0", type=float, default=None, metavar="M",
                   help="initial depth (m; default: the paper's 30 m where the seabed is deep "
                   "enough, else, and for the sinusoid, the target depth z_s(0) - h_d)")
    p.add_argument("--disturbances", action="store_true",
                   help="add the [disturbance] noise and autopilot-disturbance bounds of the "
                   "config, a 2 cm/s vertical current, 5 %% altimeter dropouts and 1 %% outliers")
    p.add_argument("--plant", default="vertical", choices=PLANTS,
                   help="vertical (default: the vertical-plane model with first-order "
                   "autopilots, eqs. 1, 2, 18) or 6dof (the 6-DOF vehicle of "
                   "designer/sim/sixdof.py with its surge, pitch-rate and heading inner loops, "
                   "REMUS 100 numbers; C "
                   "back end) or 6dof-paper (the same with the paper's autopilot assumptions: "
                   "fin authority, pure pitch moment, fast thrust; see README)")
    p.add_argument("--sensor", default=None, metavar="NAME",
                   help="echo sounder the vehicle flies with, and the design assumes: a real "
                   "instrument, " + ", ".join(n for n in sensors.PRESETS if n != "ideal")
                   + " (body-mounted beam, cone, rate, latency, noise, no-return value; the "
                   "regulator gets the raw range through bf_step_range), or ideal (the "
                   "vertical distance below the vehicle, the paper's assumption). Default: the "
                   f"config's [sensor] preset ({DEFAULT_SENSOR} if it has none); replaces the "
                   "preset and keeps the section's overrides")
    p.add_argument("--allow-unstable", action="store_true",
                   help="fly a design that its own analysis shows unstable (otherwise "
                   "refused, exit 1)")
    p.add_argument("--no-ahrs", action="store_true",
                   help="the vehicle has no attitude sensor: the regulator uses its own pitch "
                   "estimate, the baselines get no tilt compensation")
    g = p.add_argument_group(
        "start and sensor timing/faults (the safety campaign's draws; python -m benchmarks.safety)")
    for flag, metavar, text in _TIMING_OPTIONS:
        g.add_argument(flag, type=float, default=None, metavar=metavar, help=text)


#: The start and the sensor's timing and faults (flag, metavar, help): all numbers,
#: default ``None`` (not given); checked by :func:`_scenario_options` and :func:`_start`.
_TIMING_OPTIONS = (
    ("--altitude0", "M", "initial altitude above the seabed below the vehicle (m, > 0; "
     "instead of --z0)"),
    ("--pitch0", "DEG", "initial pitch (deg, nose up, within +/-80; default 0)"),
    ("--latency", "S", "the echo sounder's processing delay (s, >= 0), known to the design: "
     "replaces the preset's (the [sensor] processing_delay_s)"),
    ("--latency-error", "S", "the instrument delivers its samples S seconds later (negative: "
     "earlier) than the design assumes (the plant's delay stays >= 0)"),
    ("--ping-rate", "HZ", "the echo sounder pings at HZ instead of its rate (the design keeps "
     "its own; 1 / HZ a multiple of the control period)"),
    ("--dropouts", "P", "fraction of pings that hear no echo (the instrument reports its "
     "no-return value), in [0, 1]"),
    ("--dropout-burst", "S", "bursts of pings without echo, each S seconds long (> 0)"),
    ("--burst-interval", "S", "mean interval between the bursts' starts (s, > 0; default 60)"),
    ("--outliers", "P", "fraction of altimeter samples off by U(-size, size), in [0, 1]"),
    ("--outlier-size", "M", "size of the --outliers (m, >= 0; default 10)"),
    ("--current", "M/S", "constant vertical current (m/s, positive down, within +/-1)"),
)


def register(subparsers: Any) -> None:
    """Add ``simulate`` and ``montecarlo`` to the ``bottomfollow`` subparsers."""
    s = subparsers.add_parser(
        "simulate", help="closed-loop simulation of the designed controller",
        description="Closed-loop simulation (vertical plane, first-order autopilots, plant "
        f"1 ms / control 10 ms / the echo sounder at its preset's rate: {DEFAULT_SENSOR} "
        f"{sensors.PRESETS[DEFAULT_SENSOR].echo.rate_hz:g} Hz by default, the paper's ideal "
        "altimeter every 100 ms with --sensor ideal). Metrics on e = z_s(x) - h_d - z over "
        "[t_ss, t_f].")
    _add_common(s)
    s.add_argument("--seed", type=int, default=0, help="seed of the noise (default 0)")
    s.add_argument("--backend", default="auto", choices=BACKENDS,
                   help="c (compiled core), python (slow reference loop) or auto (default)")
    s.set_defaults(func=cmd_simulate)
    m = subparsers.add_parser(
        "montecarlo", help="Monte Carlo runs with perturbed vehicle parameters (Table 4)",
        description="N closed-loop runs with every Table 1 parameter (mass, X_udot, Z_wdot, "
        "Z_w, Z_ww) scaled by 1 + U(-spread, spread); statistics as in Table 4.")
    _add_common(m)
    m.add_argument("--runs", type=int, required=True, metavar="N", help="number of runs")
    m.add_argument("--seed", type=int, default=3, help="seed of the perturbations (default 3)")
    m.add_argument("--workers", type=int, default=None, metavar="W",
                   help="worker processes (default: all cores)")
    m.add_argument("--spread", type=float, default=0.2,
                   help="relative perturbation bound (default 0.2 = +/-20 %%)")
    m.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run the campaign on the dask.distributed scheduler at ADDRESS "
                   "(e.g. tcp://127.0.0.1:8786; --workers is then ignored; needs "
                   "pip install 'dask[distributed]')")
    m.set_defaults(func=cmd_montecarlo)


def with_sensor(cfg: Config, name: str | None, no_ahrs: bool = False,
                latency: float | None = None) -> Config:
    """``cfg`` with its ``[sensor]`` preset replaced by ``name`` (``None``: kept), with
    ``no_ahrs`` no attitude sensor, and with ``latency`` (s) the instrument's
    processing delay; validated (:class:`ConfigError` naming ``--sensor`` or
    ``--latency``)."""
    sec = cfg.sensor
    if name is not None:
        if name not in sensors.PRESETS:
            raise ConfigError("--sensor", f"unknown sensor preset {name!r}; choose one of "
                              + ", ".join(sensors.PRESETS))
        sec = dataclasses.replace(sec, preset=name)
    if no_ahrs:
        sec = dataclasses.replace(sec, ahrs=False)
    if latency is not None:
        _number("--latency", latency, 0.0, MAX_LATENCY_S)
        sec = dataclasses.replace(sec, processing_delay_s=float(latency))
    out = dataclasses.replace(cfg, sensor=sec)
    sensors.from_config(out)
    return out


def _inputs(args: argparse.Namespace, configs: dict[Any, Config] | None = None
            ) -> tuple[Config, Seabed, SimOptions]:
    name = getattr(args, "config", None)
    if configs is None or name not in configs:
        cfg = load_config(name)
        if configs is not None:
            configs[name] = cfg
    else:
        cfg = configs[name]
    controller = getattr(args, "controller", "regulator")
    if controller not in CONTROLLERS:
        raise ConfigError("controller", f"unknown controller {controller!r}; choose one of "
                          + ", ".join(CONTROLLERS))
    seabed = resolve_seabed(str(args.seabed))
    t_final = float(getattr(args, "t_final", 1000.0))
    if not (math.isfinite(t_final) and t_final > 0):
        raise ConfigError("--t-final", f"must be a positive number of seconds, got {t_final!r}")
    scenario = Scenario.from_config(cfg) if getattr(args, "disturbances", False) else Scenario()
    scenario = _scenario_options(args, scenario)
    cfg = with_sensor(cfg, getattr(args, "sensor", None), bool(getattr(args, "no_ahrs", False)),
                      getattr(args, "latency", None))
    sensor = sensors.from_config(cfg)  # the plant's instrument is the design's
    _check_timing(sensor, scenario, cfg.sampling.dt_control)
    z0, theta0 = _start(args, seabed)
    opts = SimOptions(t_final=t_final, t_ss=getattr(args, "t_ss", None),
                      z0=z0, theta0=theta0, scenario=scenario, sensor=sensor,
                      seed=int(getattr(args, "seed", 0) or 0),
                      plant=Plant.parse(_plant_name(args).removesuffix("-paper")),
                      sixdof=SixDofParams.paper_assumptions()
                      if _plant_name(args) == "6dof-paper" else None)
    return cfg, seabed, opts


#: Bounds of the timing options (s): a known latency, and the error of an unknown one.
MAX_LATENCY_S = 2.0
#: Bound of ``--current`` (m/s): a vertical current faster than this is not a current.
MAX_CURRENT_MPS = 1.0


def _number(option: str, value: Any, lo: float, hi: float, *, open_lo: bool = False) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``open_lo``), else
    :class:`ConfigError` naming ``option``."""
    v = float(value)
    if not (math.isfinite(v) and (v > lo if open_lo else v >= lo) and v <= hi):
        raise ConfigError(option, f"must be in {'(' if open_lo else '['}{lo:g}, {hi:g}], "
                          f"got {value!r}")
    return v


def _scenario_options(args: argparse.Namespace, scn: Scenario) -> Scenario:
    """``scn`` with the timing and fault options given on the command line (validated,
    each error naming its option)."""
    kw: dict[str, float] = {}
    rate = getattr(args, "ping_rate", None)
    if rate is not None:
        kw["ping_rate_hz"] = _number("--ping-rate", rate, 0.0, 1000.0, open_lo=True)
    err = getattr(args, "latency_error", None)
    if err is not None:
        kw["latency_error_s"] = _number("--latency-error", err, -MAX_LATENCY_S, MAX_LATENCY_S)
    for option, attr, key, lo, hi, open_lo in (
            ("--dropouts", "dropouts", "echo_loss_prob", 0.0, 1.0, False),
            ("--dropout-burst", "dropout_burst", "burst_s", 0.0, 3600.0, True),
            ("--burst-interval", "burst_interval", "burst_every_s", 0.0, 1e6, True),
            ("--outliers", "outliers", "outlier_prob", 0.0, 1.0, False),
            ("--outlier-size", "outlier_size", "outlier_size", 0.0, 1000.0, False),
            ("--current", "current", "current_mean", -MAX_CURRENT_MPS, MAX_CURRENT_MPS, False)):
        v = getattr(args, attr, None)
        if v is not None:
            kw[key] = _number(option, v, lo, hi, open_lo=open_lo)
    if "outlier_prob" in kw and "outlier_size" not in kw:
        kw["outlier_size"] = 10.0
    if "burst_every_s" in kw and "burst_s" not in kw:
        raise ConfigError("--burst-interval", "needs --dropout-burst")
    return dataclasses.replace(scn, **kw)


def _check_timing(sensor: sensors.Sensors, scn: Scenario, dt_control: float) -> None:
    """The plant's ping rate and latency are possible (errors naming the option)."""
    options = {"scenario.ping_rate_hz": "--ping-rate",
               "scenario.latency_error_s": "--latency-error"}
    try:
        timed_sensors(sensor, scn, dt_control)
    except ConfigError as exc:
        if exc.field not in options:
            raise
        raise ConfigError(options[exc.field], exc.why) from None


def _start(args: argparse.Namespace, seabed: Seabed) -> tuple[float | None, float]:
    """Initial depth (``--z0`` or ``--altitude0``; ``None``: the default) and pitch (rad)."""
    z0 = getattr(args, "z0", None)
    h0 = getattr(args, "altitude0", None)
    if h0 is not None:
        if z0 is not None:
            raise ConfigError("--altitude0", "give --z0 or --altitude0, not both")
        z0 = float(seabed.depth_at(0.0)) - _number("--altitude0", h0, 0.0, 1e4, open_lo=True)
    pitch = getattr(args, "pitch0", None)
    theta0 = 0.0 if pitch is None else math.radians(_number("--pitch0", pitch, -80.0, 80.0))
    return z0, theta0


def simulate_inputs(argv: Sequence[str], configs: dict[Any, Config] | None = None
                    ) -> tuple[Config, Seabed, SimOptions, str]:
    """What ``bottomfollow simulate ARGV`` runs: the configuration (with its sensor),
    the seabed, the run options and the controller, through the command's own parser
    and :func:`_inputs` (so a campaign that builds its runs here replays exactly
    from the command line).

    ``configs``: configurations already read, by their CONFIG argument (a campaign
    passes one dictionary for all its runs, so each file is read once); it is filled
    with the ones read here.

    Raises
    ------
    ConfigError
        Bad arguments (naming the option).
    """
    args = _simulate_parser().parse_args(["simulate", *argv])
    cfg, seabed, opts = _inputs(args, configs)
    return cfg, seabed, opts, str(args.controller)


@functools.cache
def _simulate_parser() -> argparse.ArgumentParser:
    parser = _ArgParser(prog="bottomfollow")
    register(parser.add_subparsers(dest="command", required=True, parser_class=_ArgParser))
    return parser


class _ArgParser(argparse.ArgumentParser):
    """A parser that raises :class:`ConfigError` instead of exiting."""

    def error(self, message: str) -> Any:
        raise ConfigError("arguments", message)


def _plant_name(args: argparse.Namespace) -> str:
    name = str(getattr(args, "plant", "vertical"))
    if name not in PLANTS:
        raise ConfigError("--plant", f"unknown plant {name!r}; choose one of " + ", ".join(PLANTS))
    return name


def _design_if_needed(cfg: Config, controller: str, allow_unstable: bool = False) -> Any:
    """The regulator's design (None for a baseline); an unstable one is refused
    (:class:`UnstableDesignError`, exit 1) unless ``allow_unstable``."""
    if controller != "regulator":
        return None
    from ..design import run_design

    design = run_design(cfg)
    if not allow_unstable:
        design.require_stable()
    return design


def cmd_simulate(args: argparse.Namespace) -> int:
    """``bottomfollow simulate [CONFIG] --seabed SEABED [--controller NAME] [--json]``."""
    cfg, seabed, opts = _inputs(args)
    controller = getattr(args, "controller", "regulator")
    design = _design_if_needed(cfg, controller, bool(getattr(args, "allow_unstable", False)))
    res = simulate(cfg, seabed, controller, opts, design=design,
                   backend=getattr(args, "backend", "auto"))
    _emit(args, res, lambda: _summary(cfg, res))
    return 0


def _emit(args: argparse.Namespace, res: SimResult | MonteCarloResult,
          summary: Callable[[], str]) -> None:
    """The run's warnings on stderr, then its JSON (``--json``) or its summary on stdout."""
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if getattr(args, "json", False):
        out = res.to_json()
        out["plant"] = _plant_name(args)
        print(json.dumps(out, allow_nan=False))
    else:
        print(summary())


def _fmt(v: Any, spec: str = ".4g") -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) \
        else format(v, spec)


def _summary(cfg: Config, res: SimResult) -> str:
    m = res.metrics
    lines = [
        f"bottomfollow simulate '{cfg.name}': controller {res.controller}, seabed "
        f"{res.seabed}, z(0) = {res.z0:.2f} m, plant {res.plant}, sensor {res.sensor}, "
        f"backend {res.backend} "
        f"({res.wall_s:.2f} s)",
        f"  window [{m['t_ss']:g}, {m['t_f']:g}] s: ||e||_2 = {_fmt(m['e_ss_2'])} m s^0.5, "
        f"||e||_inf = {_fmt(m['e_ss_inf'])} m, rms = {_fmt(m['e_ss_rms'])} m",
        f"  altitude min {_fmt(m['altitude_min'])} m, |pitch| max "
        f"{_fmt(m['theta_max_deg'], '.1f')} deg, q_ref saturated "
        f"{100 * m['q_saturated_fraction']:.1f} % of the time",
        f"  pitch activity on the window: q_ref rms {_fmt(m['q_ref_rms'])} rad/s, "
        f"pitch rms {_fmt(m['theta_rms_deg'], '.2f')} deg",
        f"  converged: {'yes' if m['converged'] else 'NO'}"
        + (" (seabed contact)" if m["contact"] else "")
        + (" (diverged)" if m["diverged"] else ""),
    ]
    return "\n".join(lines)


def cmd_montecarlo(args: argparse.Namespace) -> int:
    """``bottomfollow montecarlo [CONFIG] --seabed SEABED --runs N [--seed S] [--json]``."""
    cfg, seabed, opts = _inputs(args)
    runs = getattr(args, "runs", None)
    if runs is None or runs < 1:
        raise ConfigError("--runs", f"must be an integer >= 1, got {runs!r}")
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        raise ConfigError("--workers", f"must be an integer >= 1, got {workers!r}")
    dask = getattr(args, "dask", None)
    if dask is not None:
        dask = check_dask_address(dask)  # before the (slow) design
    controller = getattr(args, "controller", "regulator")
    design = _design_if_needed(cfg, controller, bool(getattr(args, "allow_unstable", False)))
    seed = int(getattr(args, "seed", 3))
    spread = float(getattr(args, "spread", 0.2))
    if not (math.isfinite(spread) and 0.0 <= spread < 1.0):
        raise ConfigError("--spread", f"must be in [0, 1), got {spread!r}")
    res = monte_carlo(cfg, seabed, runs, seed, controller, opts, design=design,
                      workers=workers, spread=spread, dask=dask)
    _emit(args, res, lambda: _mc_summary(cfg, res) + f"\n  plant: {_plant_name(args)}")
    return 0


def _mc_summary(cfg: Config, res: MonteCarloResult) -> str:
    j = res.to_json()
    lines = [f"bottomfollow montecarlo '{cfg.name}': {res.runs} runs, controller "
             f"{res.controller}, seabed {res.seabed}, sensor {res.sensor}, "
             f"+/-{100 * res.spread:g} %, seed "
             f"{res.seed}, {res.workers} workers"
             + (f" on dask {res.dask_address}" if res.backend == "dask" else "")
             + f", {res.wall_s:.1f} s",
             f"  converged: {100 * j['converged_fraction']:.1f} %",
             "  index          mean       var        min        max"]
    for key, label in (("e_ss_2", "||e_ss||_2  "), ("e_ss_inf", "||e_ss||_inf"),
                       ("q_ref_rms", "q_ref rms   "), ("theta_rms_deg", "pitch rms   ")):
        s = j[key]
        lines.append(f"  {label} " + " ".join(f"{_fmt(s[k]):>10}" for k in
                                              ("mean", "var", "min", "max")))
    if j["not_converged"]:
        lines.append(f"  not converged: runs {j['not_converged'][:20]}")
    return "\n".join(lines)
