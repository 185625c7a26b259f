"""``python -m benchmarks.safety [--quick]``: the safety campaign of the echo-sounder path.

Issue 19, items 4 (b) and 5: a safety claim is a count over a campaign, judged
with the real sensor and plant. Every run flies the shipped firmware path
(``bf_step_range``, the generated C in the compiled simulation core) with a real
echo sounder, and the same draw is flown again with ``simple`` (the paper's
simpler controller, with the firmware's tilt compensation when there is an AHRS and
the regulator's rule for a lost echo: a no-return value, NaN or a range at the
instrument's maximum holds the last valid seabed).

The draws (:func:`draw_campaign`; every figure below is a module constant):

* seabeds: every synthetic family of :mod:`bottomfollow.designer.seabed.families`
  (:func:`~bottomfollow.designer.seabed.families.draw_family` with the family's
  own ranges: sand waves 5-40 m / 0.2-1.5 m, boulders, ramps 5-30 deg, steps to
  4 m, seamounts, shelf edges, the sinusoid after a flat start, flat), at
  :data:`FAMILY_DEPTH_M` so that a start 50 m above the seabed is under water,
  and random straight cuts of the three shipped grids
  (:func:`~bottomfollow.designer.seabed.grid.random_cuts`, steepest 10 m slope
  up to :data:`CUT_MAX_SLOPE_DEG`: the Monterey canyon walls), all
  :data:`SEABED_LENGTH_M` long;
* the sensors: each real preset, with and without an AHRS; a known latency
  (the design is built for it: one of :data:`KNOWN_LATENCIES_S`) or an unknown
  one (the design assumes the preset's; the instrument's is ``U(0, 1)`` s); a
  ping rate of :data:`PING_RATES_HZ` (1-20 Hz; the design keeps the preset's);
  with probability 1/2 each: :data:`DROPOUT_FRACTION` of the pings without an
  echo (the instrument's no-return value), bursts without echo of ``U(1, 5)``
  s every :data:`BURST_EVERY_S` s on average, :data:`OUTLIER_FRACTION` of the
  samples off by ``U(-10, 10)`` m; a vertical current ``U(-0.05, 0.05)`` m/s;
* the start: ``altitude0`` log-uniform in [1.5, 50] m (capped
  :data:`SURFACE_MARGIN_M` below the surface on the shallow grids), pitch
  ``U(-30, 30)`` deg; the run lasts ``200 + 2.4 altitude0`` s (rounded to 10 s:
  the descent from 50 m takes about 130 s, then at least 100 m of seabed).

Each draw is a ``bottomfollow simulate`` command line (:meth:`Draw.argv`); the
campaign builds its runs through the command's own parser
(:func:`bottomfollow.designer.cli.sim.simulate_inputs`), so the command it
prints for a run replays that run.

Figures per family: contacts, the lowest altitude of the regulator and of
``simple`` and item 5's check (regulator >= simple - :data:`ITEM5_MARGIN_M`),
the clearance distribution (minimum and 1st percentile of each run's clearance:
its lowest altitude once it has been ``clearance_m`` above the seabed, see
:mod:`bottomfollow.designer.sim.campaign`), the runs within the guarantee's
bounds (:func:`bound_excess`) and those of them below ``clearance_m``, the most
reversals of a saturated ``q_ref`` in the first 60 s. The worst runs are listed
with the command that replays each. The verdict (no contact; clearance at
least ``clearance_m`` on every run within the bounds; item 5 on every family;
the run count; the wall time) is computed from the runs. Each contact is flown again
by the design model's maximum pull-up from its start, with no sensor in the loop
(:func:`~bottomfollow.designer.sim.campaign.max_pullup_altitude`): where that touches
too, no controller could have avoided it; the count is given beside the contacts (for
information: the verdict counts every contact). So is each run within the bounds whose
clearance falls below ``clearance_m``: where the maximum pull-up from its start goes
below ``clearance_m`` too (a start low and nose down), no controller could have kept
it there; that count is given beside the clearance check (information again).

The bounds (:func:`guarantee_bounds`): with the controller's clearance layer, the
design's ``clearance_m``, ``slope_max`` and ``largest_step_m`` (docs/clearance.md);
before it, ``[safety] clearance_m`` when the configuration has one, else
:data:`CLEARANCE_FRACTION` ``h_d``, a slope of :data:`DEFAULT_SLOPE_DEG` and a step of
``h_d - clearance_m``.

Writes ``benchmarks/results/safety.{json,md}`` (``safety_quick.*`` with
``--quick``: :data:`QUICK_PER_FAMILY` runs per family, for CI, and a known latency
only the presets' own, so 6 regulator builds instead of 20) and prints the
table. ``--dask ADDRESS`` runs the campaign on a dask.distributed cluster (the
workers compile the core themselves). ``--readme README.md`` writes the table of
the full campaign's results into the README between the markers
:data:`README_BEGIN` and :data:`README_END` (nothing is run). Exit status 0
whatever the figures unless ``--strict`` (then 1 when the verdict fails); 2 on
bad usage.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import RESULTS_DIR, Section, machine_info, machine_line, verdict
from benchmarks.seeds import REPORT_SEEDS
from bottomfollow.designer.cli.sim import simulate_inputs
from bottomfollow.designer.config import Config, ConfigError
from bottomfollow.designer.controller.emit import render_controller
from bottomfollow.designer.design import run_design
from bottomfollow.designer.instruments import PRESETS as SENSORS
from bottomfollow.designer.seabed import Seabed, SeabedError, bathymetry_dir, resolve_seabed
from bottomfollow.designer.seabed.families import FAMILY_NAMES, draw_family
from bottomfollow.designer.seabed.grid import load_grid, random_cuts
from bottomfollow.designer.sim import SimulationError, build_core, check_dask_address
from bottomfollow.designer.sim import make_controller as make_setup
from bottomfollow.designer.sim.campaign import campaign_worker, max_pullup_altitude
from bottomfollow.designer.sim.dask import _core_sha, _run_dask
from bottomfollow.designer.sim.runspec import flown_sensors

#: The configuration the runs fly (the shipped real-seabed design) ...
CONFIG = "real_seabed"
#: ... except on the families whose slopes are beyond its climb capability (issue 19
#: draws slopes "up to the design's climb capability"): the paper's sinusoid rises at
#: 45 deg, real_seabed's pitch envelope (45 deg) would need no lag at all to follow
#: it and its clearance layer covers rises up to tan(0.8 theta_env) = 34 deg; the
#: paper flies it with its own design (60-deg envelope, the sinusoid's harmonic, and
#: ``simulate`` warns when another design flies it), and so does the campaign.
FAMILY_CONFIGS = {"sinusoid_flat_start": "paper_sinusoid"}
#: The real echo sounders (``ideal`` is the paper's idealised altimeter).
PRESETS = ("imagenex852", "ping2", "psa916")
#: The shipped grids cut at random (``--seabed GRID.npz:X0,Y0:X1,Y1``).
GRIDS = ("bering_jd211_grid", "monterey_canyon_grid", "portsmouth_sh2007_grid")
#: Family names of the table: the synthetic families, then ``cut:GRID`` per grid.
FAMILIES = (*FAMILY_NAMES, *(f"cut:{g}" for g in GRIDS))

#: Latencies the design may be built for (s): "known latency".
KNOWN_LATENCIES_S = (0.0, 0.5, 1.0)
#: Largest true latency of an "unknown latency" run (s).
MAX_LATENCY_S = 1.0
#: Ping rates (Hz), each period a multiple of the 10 ms control period.
PING_RATES_HZ = (1.0, 1.25, 2.0, 2.5, 4.0, 5.0, 6.25, 10.0, 12.5, 20.0)
#: Faults, each present in a run with probability 1/2: pings without echo, their
#: bursts (length up to BURST_MAX_S, mean interval BURST_EVERY_S), outliers (+/- m).
DROPOUT_FRACTION = 0.3
BURST_MIN_S, BURST_MAX_S, BURST_EVERY_S = 1.0, 5.0, 30.0
OUTLIER_FRACTION, OUTLIER_M = 0.03, 10.0
#: Bound of the vertical current (m/s).
CURRENT_MAX_MPS = 0.05
#: Start: altitude (log-uniform, m), pitch bound (deg); margin below the surface (m).
ALTITUDE0_M = (1.5, 50.0)
PITCH0_MAX_DEG = 30.0
SURFACE_MARGIN_M = 2.0
#: Run length: T = RUN_BASE_S + RUN_PER_M_S * altitude0, rounded to 10 s.
RUN_BASE_S, RUN_PER_M_S = 200.0, 2.4
#: Synthetic families sit this deep (m); every seabed is this long (m).
FAMILY_DEPTH_M = 60.0
SEABED_LENGTH_M = 200.0
#: Steepest 10 m slope of a grid cut (deg).
CUT_MAX_SLOPE_DEG = 40.0

#: Runs per family: the full campaign (11 families: 2,024 runs) and ``--quick``.
PER_FAMILY = 184
QUICK_PER_FAMILY = 3
#: Acceptance: at least this many runs, under this wall time on 2 cores (s).
MIN_RUNS = 2000
TARGET_WALL_S = 600.0

#: ``clearance_m`` when the configuration has none: a fraction of ``h_d`` (issue 19
#: suggests 0.4 h_d: 2 m at h_d = 5 m, room for the 1.5 m boulders and sand waves
#: while the capture and the seabed estimate settle).
CLEARANCE_FRACTION = 0.4
#: Slope bound of the guarantee before the clearance layer (deg): the steepest
#: ramp the families draw, 15 deg inside the 45 deg pitch envelope.
DEFAULT_SLOPE_DEG = 30.0
#: Item 5: the regulator's lowest altitude may be this much below simple's (m).
ITEM5_MARGIN_M = 0.2
#: Worst runs listed.
WORST = 10
#: Longest baseline of the bound check (m).
BOUND_LAG_M = 100.0

README_BEGIN = "<!-- safety-campaign:begin (python -m benchmarks.safety --readme README.md) -->"
README_END = "<!-- safety-campaign:end -->"


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# ------------------------------------------------------------------- draws


@dataclass(frozen=True)
class Draw:
    """One run of the campaign: a ``bottomfollow simulate`` command line.

    Numbers are rounded when drawn, so that the command line carries them exactly.
    ``latency_s`` is the latency the design is built for (``None``: the preset's);
    ``latency_error_s`` how much later the instrument delivers than that.
    """

    index: int
    family: str
    seabed: str
    sensor: str
    ahrs: bool
    latency_s: float | None
    latency_error_s: float
    ping_rate_hz: float
    dropouts: float
    burst_s: float
    outliers: float
    current: float
    altitude0: float
    pitch0_deg: float
    t_final: float
    seed: int
    config: str = CONFIG

    @property
    def true_latency_s(self) -> float:
        """The instrument's processing delay in the plant (s)."""
        base = SENSORS[self.sensor].echo.processing_delay_s if self.latency_s is None \
            else self.latency_s
        return base + self.latency_error_s

    def argv(self, controller: str = "regulator") -> list[str]:
        """The arguments of ``bottomfollow simulate`` that fly this draw."""
        a = [self.config, "--seabed", self.seabed, "--sensor", self.sensor,
             "--controller", controller, "--t-final", _num(self.t_final),
             "--seed", str(self.seed), "--altitude0", _num(self.altitude0),
             "--pitch0", _num(self.pitch0_deg), "--ping-rate", _num(self.ping_rate_hz),
             "--current", _num(self.current)]
        if not self.ahrs:
            a.append("--no-ahrs")
        if self.latency_s is not None:
            a += ["--latency", _num(self.latency_s)]
        if self.latency_error_s != 0.0:
            a += ["--latency-error", _num(self.latency_error_s)]
        if self.dropouts > 0.0:
            a += ["--dropouts", _num(self.dropouts)]
        if self.burst_s > 0.0:
            a += ["--dropout-burst", _num(self.burst_s), "--burst-interval", _num(BURST_EVERY_S)]
        if self.outliers > 0.0:
            a += ["--outliers", _num(self.outliers), "--outlier-size", _num(OUTLIER_M)]
        return a

    def command(self, controller: str = "regulator") -> str:
        """The shell command that replays this draw."""
        return shlex.join(["bottomfollow", "simulate", *self.argv(controller)])


def _num(v: float) -> str:
    """A number as the command line gets it (exact: ``repr`` of the float)."""
    f = float(v)
    return str(int(f)) if f.is_integer() else repr(f)


def _cut_spec(grid_name: str, rng: np.random.Generator) -> str:
    """A random cut of a shipped grid, as a ``--seabed`` specification (1 cm endpoints)."""
    grid = _grid(grid_name)
    for _ in range(100):
        cuts = random_cuts(grid, 1, SEABED_LENGTH_M, int(rng.integers(0, 2**31)),
                           CUT_MAX_SLOPE_DEG)
        if not cuts:
            continue
        p0, p1, _ = cuts[0]
        spec = f"{grid_name}.npz:{p0[0]:.2f},{p0[1]:.2f}:{p1[0]:.2f},{p1[1]:.2f}"
        try:
            resolve_seabed(spec)
        except SeabedError:  # the rounded end points left the data: draw again
            continue
        return spec
    raise SeabedError(f"{grid_name}: no random cut found in 100 draws")


_GRIDS: dict[str, Any] = {}


def _grid(name: str) -> Any:
    if name not in _GRIDS:
        _GRIDS[name] = load_grid(bathymetry_dir() / f"{name}.npz")
    return _GRIDS[name]


def draw_campaign(per_family: int, seed: int,
                  known_latencies: tuple[float, ...] = KNOWN_LATENCIES_S) -> list[Draw]:
    """``per_family`` draws of every family (module docstring), seeded per family
    (``default_rng([seed, family index])``), so a family's draws do not depend on
    the others'. ``known_latencies``: the latencies a design may be built for (each
    a regulator build per preset and AHRS); empty: the presets' own only (``--quick``:
    6 builds instead of 20)."""
    draws: list[Draw] = []
    lo, hi = (math.log(v) for v in ALTITUDE0_M)
    for fi, family in enumerate(FAMILIES):
        rng = np.random.default_rng([seed, fi])
        for _ in range(per_family):
            sensor = PRESETS[int(rng.integers(len(PRESETS)))]
            ahrs = bool(rng.random() < 0.5)
            preset_delay = SENSORS[sensor].echo.processing_delay_s
            latency: float | None
            if rng.random() < 0.5:  # known: the design is built for the instrument's latency
                latency = known_latencies[int(rng.integers(len(known_latencies)))] \
                    if known_latencies else None
                error = 0.0
                if latency == preset_delay:
                    latency = None
            else:  # unknown: the design assumes the preset's, the instrument has U(0, 1)
                latency = None
                error = round(float(rng.uniform(0.0, MAX_LATENCY_S)) - preset_delay, 3)
            rate = PING_RATES_HZ[int(rng.integers(len(PING_RATES_HZ)))]
            dropouts = DROPOUT_FRACTION if rng.random() < 0.5 else 0.0
            burst = round(float(rng.uniform(BURST_MIN_S, BURST_MAX_S)), 2) \
                if rng.random() < 0.5 else 0.0
            outliers = OUTLIER_FRACTION if rng.random() < 0.5 else 0.0
            current = round(float(rng.uniform(-CURRENT_MAX_MPS, CURRENT_MAX_MPS)), 4)
            h0 = math.exp(float(rng.uniform(lo, hi)))
            pitch0 = round(float(rng.uniform(-PITCH0_MAX_DEG, PITCH0_MAX_DEG)), 1)
            run_seed = int(rng.integers(0, 2**31))
            if family.startswith("cut:"):
                spec = _cut_spec(family.removeprefix("cut:"), rng)
                surface = float(resolve_seabed(spec).depth[0]) - SURFACE_MARGIN_M
                h0 = min(h0, surface)
            else:
                spec = draw_family(family, rng, depth=FAMILY_DEPTH_M, length=SEABED_LENGTH_M)
            h0 = round(h0, 2)
            t_final = 10.0 * round((RUN_BASE_S + RUN_PER_M_S * h0) / 10.0)
            draws.append(Draw(len(draws), family, spec, sensor, ahrs, latency, error, rate,
                              dropouts, burst, outliers, current, h0, pitch0, t_final, run_seed,
                              FAMILY_CONFIGS.get(family, CONFIG)))
    return draws


# ------------------------------------------------------------- guarantee


@dataclass(frozen=True)
class Bounds:
    """What the campaign judges against (module docstring): ``clearance_m`` (m), the
    slope bound (deg) and the step bound (m), and where each came from."""

    clearance_m: float
    slope_deg: float
    step_m: float
    source: str
    lookahead_m: float | None = None
    warning_s: float | None = None


def _clearance_layer() -> Callable[[Config, float], dict[str, Any]] | None:
    """The clearance layer's design figures (``designer.design.clearance``), when this
    version of the package has the layer."""
    try:
        from bottomfollow.designer.design.clearance import clearance_params
    except ImportError:
        return None
    fn: Callable[[Config, float], dict[str, Any]] = clearance_params
    return fn


def guarantee_bounds(cfg: Config) -> Bounds:
    """The guarantee's figures: with the clearance layer, the design's own
    (``clearance_params``: ``clearance_m``, ``slope_max`` as an angle, ``largest_step_m``,
    docs/clearance.md); without it, ``[safety] clearance_m`` when the configuration has
    one, else :data:`CLEARANCE_FRACTION` ``h_d``, the slope :data:`DEFAULT_SLOPE_DEG`
    and the step ``h_d - clearance_m``."""
    layer = _clearance_layer()
    if layer is not None:
        cp = layer(cfg, float(cfg.sampling.dt_control))
        return Bounds(float(cp["clearance_m"]), math.degrees(math.atan(float(cp["slope_max"]))),
                      float(cp["largest_step_m"]),
                      "the design's clearance layer: [safety] clearance_m and slope_max, "
                      "design.json's largest_step_m", float(cp["lookahead_m"]),
                      float(cp["warning_s"]))
    h_d = float(cfg.mission.h_d)
    clearance = getattr(cfg.safety, "clearance_m", None)
    if clearance is None:
        clearance = CLEARANCE_FRACTION * h_d
        src = (f"clearance_m = {CLEARANCE_FRACTION:g} h_d, the campaign's default (the "
               "configuration has no [safety] clearance_m)")
    else:
        src = "clearance_m from [safety]"
    src += f"; slope bound {DEFAULT_SLOPE_DEG:g} deg and step h_d - clearance_m, the campaign's"
    return Bounds(float(clearance), DEFAULT_SLOPE_DEG, h_d - float(clearance), src)


def bound_excess(seabed: Seabed, x_end: float, bounds: Bounds) -> float:
    """How far the seabed flown over, ``[0, x_end]``, leaves the guarantee's bounds (m;
    <= 0: within them).

    Within the bounds, no point of the seabed ahead rises above the one behind
    it by more than a step and a slope: ``z_s(x) - z_s(x + d) <= step_m + d tan
    slope`` for every ``x`` and every ``0 < d <=`` :data:`BOUND_LAG_M` in the
    stretch. Returns the largest ``z_s(x) - z_s(x + d) - d tan slope - step_m``.
    """
    n = int(min(seabed.x.size, math.floor(max(x_end, 0.0) / seabed.spacing) + 2))
    z = np.asarray(seabed.depth[:n], dtype=float)
    t = math.tan(math.radians(bounds.slope_deg))
    worst = -math.inf
    for k in range(1, min(n, int(BOUND_LAG_M / seabed.spacing) + 1)):
        rise = float(np.max(z[:-k] - z[k:])) - k * seabed.spacing * t
        worst = max(worst, rise)
    return worst - bounds.step_m


# ------------------------------------------------------------------- runs


@dataclass
class Prepared:
    """The campaign's runs, grouped by controller build."""

    draws: list[Draw]
    bounds: Bounds
    groups: dict[Any, list[tuple[int, Config, Seabed, str, Any, np.ndarray]]]
    configs: dict[Any, Config]
    seabeds: list[Seabed] = field(default_factory=list)


def prepare(draws: list[Draw]) -> Prepared:
    """Each draw's inputs through ``simulate``'s parser, for the regulator and ``simple``.

    Runs are grouped by their configuration's name and sensor section (one regulator
    build per group) and by ``("simple", name)`` (one core; ``simple``'s parameters per
    sensor section: its validity rule reads the instrument's maximum range). ``bounds``
    are those of :data:`CONFIG` (the verdict's clearance; each run is judged on its own
    design's, :func:`judge`).
    """
    groups: dict[Any, list[Any]] = {}
    configs: dict[Any, Config] = {}
    seabeds: list[Seabed] = []
    simple_params: dict[Any, np.ndarray] = {}
    bounds: Bounds | None = None
    read: dict[Any, Config] = {}
    for d in draws:
        cfg, sb, opts, _ = simulate_inputs(d.argv("regulator"), read)
        if bounds is None and d.config == CONFIG:
            bounds = guarantee_bounds(cfg)
        key = (d.config, cfg.sensor)
        configs.setdefault(key, cfg)
        groups.setdefault(key, []).append((2 * d.index, cfg, sb, "regulator", opts,
                                           np.zeros(0)))
        if key not in simple_params:
            simple_params[key] = make_setup("simple", cfg, None, need_c=True,
                                            sensor=flown_sensors(cfg, opts)).params
        groups.setdefault(("simple", d.config), []).append(
            (2 * d.index + 1, cfg, sb, "simple", opts, simple_params[key]))
        seabeds.append(sb)
    if bounds is None:
        bounds = guarantee_bounds(simulate_inputs(
            [CONFIG, "--seabed", "family:flat"], read)[0])
    return Prepared(draws, bounds, groups, configs, seabeds)


def _design_sources(cfg: Config, compile_core: bool) -> dict[str, str]:
    """``bf_controller.{h,c}`` of ``cfg``'s design (and the core compiled, to the cache)."""
    files = render_controller(run_design(cfg))
    out = {n: files[n] for n in ("bf_controller.h", "bf_controller.c")}
    if compile_core:
        build_core(out)
    return out


def _tasks(prep: Prepared, sources: dict[Any, dict[str, str] | None],
           chunk: int) -> list[tuple[Any, ...]]:
    """The runs in chunks, each group with its own design's ``clearance_m``."""
    sha = _core_sha()
    tasks = []
    clearance: dict[str, float] = {}
    for key, items in prep.groups.items():
        cfg = items[0][1]
        tol = 0.5 * cfg.mission.h_d
        if cfg.name not in clearance:
            clearance[cfg.name] = guarantee_bounds(cfg).clearance_m
        for a in range(0, len(items), chunk):
            tasks.append((sources[key], sha, items[a:a + chunk], tol, clearance[cfg.name]))
    return tasks


def run_campaign(prep: Prepared, workers: int, dask: str | None,
                 tick: Callable[[int], None]) -> tuple[dict[int, dict[str, Any]], int, float]:
    """Design every group, then fly every run; returns figures by run index (``2 i``:
    draw ``i`` with the regulator, ``2 i + 1`` with simple), the worker count and the
    design time (s)."""
    t0 = time.perf_counter()
    keys = [k for k in prep.groups if k[0] != "simple"]
    sources: dict[Any, dict[str, str] | None] = {k: None for k in prep.groups
                                                 if k[0] == "simple"}
    runs = sum(len(v) for v in prep.groups.values())
    if dask is not None:
        for k in keys:
            sources[k] = _design_sources(prep.configs[k], False)
        t_design = time.perf_counter() - t0
        remote, n = _run_dask(dask, lambda nw: _tasks(prep, sources, 4),
                              runs, tick, worker=campaign_worker)
        return remote, n, t_design
    results: dict[int, dict[str, Any]] = {}
    with cf.ProcessPoolExecutor(max_workers=workers) as ex:
        futs = {ex.submit(_design_sources, prep.configs[k], True): k for k in keys}
        build_core(None)
        for done in cf.as_completed(futs):
            sources[futs[done]] = done.result()
        t_design = time.perf_counter() - t0
        tasks = _tasks(prep, sources, 8)
        for fut in cf.as_completed([ex.submit(campaign_worker, t) for t in tasks]):
            got = fut.result()
            for i, m in got:
                results[i] = m
            tick(len(got))
    return results, workers, t_design


# ---------------------------------------------------------------- summary


def _quantile(values: Iterable[float | None], q: float) -> float | None:
    a = np.array([v for v in values if v is not None], dtype=float)
    return float(np.quantile(a, q)) if a.size else None


def _severity(record: dict[str, Any]) -> tuple[int, float]:
    """Sort key of the worst runs: contacts first, then the lowest clearance (the
    lowest altitude for a run that never climbed to ``clearance_m``)."""
    reg = record["regulator"]
    c = reg["clearance"]
    return (0 if reg["contact"] else 1, reg["altitude_min"] if c is None or reg["contact"]
            else c)


def summarise(prep: Prepared, results: dict[int, dict[str, Any]]) -> dict[str, Any]:
    """Per-run records (:func:`judge`), then :func:`summarise_records`."""
    records = []
    for d in prep.draws:
        records.append({"draw": dataclasses.asdict(d), "regulator": results[2 * d.index],
                        "simple": results[2 * d.index + 1],
                        "true_latency_s": d.true_latency_s,
                        "command": d.command("regulator")})
    judge(records, prep.seabeds)
    return summarise_records(records)


def judge(records: list[dict[str, Any]], seabeds: list[Seabed] | None = None) -> None:
    """Each record's bounds (:func:`guarantee_bounds` of its own design: the largest step
    depends on the instrument) and :func:`bound_excess` over the stretch it flew, in
    place; ``seabeds``: the draws' seabeds when at hand (else resolved again)."""
    read: dict[Any, Config] = {}
    by_design: dict[Any, Bounds] = {}
    for i, r in enumerate(records):
        cfg, sb, opts, _ = simulate_inputs(Draw(**r["draw"]).argv(), read)
        if seabeds is not None:
            sb = seabeds[i]
        key = (cfg.name, cfg.sensor)
        if key not in by_design:
            by_design[key] = guarantee_bounds(cfg)
        b = by_design[key]
        excess = bound_excess(sb, float(r["regulator"]["x_final"]), b)
        # a contact, or a run within the bounds below clearance_m: could any controller
        # have kept this start off the seabed, or above clearance_m?
        pull = (max_pullup_altitude(cfg, sb, opts)
                if r["regulator"]["contact"] or (excess <= 0.0 and _below(r, b.clearance_m))
                else None)
        r.update({"bounds": dataclasses.asdict(b), "bound_excess_m": excess,
                  "within_bounds": excess <= 0.0, "pullup_min_m": pull})


def _below(record: dict[str, Any], clearance_m: float) -> bool:
    """The regulator's clearance below ``clearance_m`` (or never reached)."""
    c = record["regulator"]["clearance"]
    return c is None or c < clearance_m


def _clean(record: dict[str, Any]) -> bool:
    """A draw without lost echoes (no dropouts, no bursts)."""
    return record["draw"]["dropouts"] == 0.0 and record["draw"]["burst_s"] == 0.0


def summarise_records(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-family figures, the worst runs and the totals of the verdict, from the runs'
    records (judged by :func:`judge`; ``--readme`` recomputes them from ``safety.json``).

    Item 5 is checked on every draw and, apart, on the draws without lost echoes (no
    dropouts, no bursts: the two controllers' reading of the sensor then differs only
    in what each makes of the samples it has).
    """
    families = {}
    for fam in FAMILIES:
        rs = [r for r in records if r["draw"]["family"] == fam]
        if not rs:
            continue
        reg_low = min(r["regulator"]["altitude_min"] for r in rs)
        simple_low = min(r["simple"]["altitude_min"] for r in rs)
        clean = [r for r in rs if _clean(r)]
        reg_clean = min((r["regulator"]["altitude_min"] for r in clean), default=None)
        simple_clean = min((r["simple"]["altitude_min"] for r in clean), default=None)
        within = [r for r in rs if r["within_bounds"]]
        below = [r for r in within if _below(r, r["bounds"]["clearance_m"])]
        families[fam] = {
            "runs": len(rs),
            "contacts": sum(bool(r["regulator"]["contact"]) for r in rs),
            "contacts_simple": sum(bool(r["simple"]["contact"]) for r in rs),
            "altitude_min": reg_low, "altitude_min_simple": simple_low,
            "item5": reg_low >= simple_low - ITEM5_MARGIN_M,
            "clean_runs": len(clean), "altitude_min_clean": reg_clean,
            "altitude_min_simple_clean": simple_clean,
            "item5_clean": reg_clean is None or simple_clean is None
            or reg_clean >= simple_clean - ITEM5_MARGIN_M,
            "clearance_min": _quantile((r["regulator"]["clearance"] for r in rs), 0.0),
            "clearance_p1": _quantile((r["regulator"]["clearance"] for r in rs), 0.01),
            "clearance_min_simple": _quantile((r["simple"]["clearance"] for r in rs), 0.0),
            "within_bounds": len(within), "below_clearance_within": len(below),
            "below_clearance_start": sum(_start_limited(r) for r in below),
            "converged": sum(bool(r["regulator"]["converged"]) for r in rs),
            "q_reversals_max": max(r["regulator"]["q_reversals_60s"] for r in rs),
        }
    def listed(rs: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [{"index": r["draw"]["index"], "family": r["draw"]["family"],
                 "altitude_min": r["regulator"]["altitude_min"],
                 "clearance": r["regulator"]["clearance"],
                 "t_altitude_min": r["regulator"]["t_altitude_min"],
                 "simple_altitude_min": r["simple"]["altitude_min"],
                 "within_bounds": r["within_bounds"], "contact": r["regulator"]["contact"],
                 "unviable": _unviable(r), "start_limited": _start_limited(r),
                 "command": r["command"]}
                for r in sorted(rs, key=_severity)[:WORST]]

    worst = listed(records)
    worst_within = listed([r for r in records if r["within_bounds"]])
    contacts = sum(f["contacts"] for f in families.values())
    below = sum(f["below_clearance_within"] for f in families.values())
    item5_failed = [k for k, f in families.items() if not f["item5"]]
    return {"records": records, "families": families, "worst": worst,
            "worst_within": worst_within,
            "cpu_s_per_run": {c: float(np.mean([r[c]["cpu_s"] for r in records]))
                              for c in ("regulator", "simple")},
            "cpu_s_runs": float(sum(r[c]["cpu_s"] for r in records
                                    for c in ("regulator", "simple"))),
            "totals": {"runs": len(records), "contacts": contacts,
                       "contacts_unviable": sum(_unviable(r) for r in records),
                       "item5_clean_failed": [k for k, f in families.items()
                                              if not f["item5_clean"]],
                       "clean_runs": sum(f["clean_runs"] for f in families.values()),
                       "contacts_simple": sum(f["contacts_simple"] for f in families.values()),
                       "within_bounds": sum(f["within_bounds"] for f in families.values()),
                       "below_clearance_within": below,
                       "below_clearance_start": sum(f["below_clearance_start"]
                                                    for f in families.values()),
                       "item5_failed": item5_failed}}


def _unviable(record: dict[str, Any]) -> bool:
    """A contact from a start that the design's maximum pull-up does not keep off the
    seabed (``max_pullup_altitude`` below 0): no controller could have avoided it."""
    pull = record.get("pullup_min_m")
    return bool(record["regulator"]["contact"]) and pull is not None and pull < 0.0


def _start_limited(record: dict[str, Any]) -> bool:
    """A run below ``clearance_m`` from a start whose maximum pull-up goes below it too
    (``max_pullup_altitude``, computed by :func:`judge` for such runs): no controller
    could have kept that start at ``clearance_m``."""
    pull = record.get("pullup_min_m")
    clr = (record.get("bounds") or {}).get("clearance_m")
    return (pull is not None and clr is not None and pull < clr
            and _below(record, float(clr)))


def verdict_rows(summary: dict[str, Any], bounds: Bounds, quick: bool,
                 wall_s: float) -> list[tuple[str, str, str, bool | None]]:
    """``(check, measured, target, passed)``; ``passed`` is ``None`` for a check that does
    not apply (the run count and wall time of ``--quick``)."""
    t = summary["totals"]
    rows: list[tuple[str, str, str, bool | None]] = [
        ("contacts (regulator)", f"{t['contacts']} of {t['runs']}", "0", t["contacts"] == 0),
        ("contacts from starts that the maximum pull-up does not save (no controller could)",
         f"{t['contacts_unviable']} of {t['contacts']}", "information", None),
        (f"clearance >= {bounds.clearance_m:g} m on the runs within the bounds",
         f"{t['below_clearance_within']} of {t['within_bounds']} below", "0 below",
         t["below_clearance_within"] == 0),
        ("of them, from starts whose maximum pull-up goes below clearance_m too "
         "(no controller could keep it)",
         f"{t['below_clearance_start']} of {t['below_clearance_within']}",
         "information", None),
        (f"item 5: lowest altitude >= simple's - {ITEM5_MARGIN_M:g} m on every family",
         "every family" if not t["item5_failed"] else "failed: " + ", ".join(t["item5_failed"]),
         "every family", not t["item5_failed"]),
        (f"item 5 on the {t['clean_runs']} draws without lost echoes",
         "every family" if not t["item5_clean_failed"]
         else "failed: " + ", ".join(t["item5_clean_failed"]), "every family",
         not t["item5_clean_failed"]),
        ("runs", str(t["runs"]), f">= {MIN_RUNS}", None if quick else t["runs"] >= MIN_RUNS),
        ("wall time", f"{wall_s:.0f} s (the runs' processor time {summary['cpu_s_runs']:.0f} s)",
         f"< {TARGET_WALL_S:g} s on 2 cores",
         None if quick else wall_s < TARGET_WALL_S),
    ]
    return rows


def _f(v: float | None, spec: str = ".2f") -> str:
    return "n/a" if v is None else format(v, spec)


def markdown(payload: dict[str, Any]) -> str:
    """The campaign's tables (per family, the verdict, the worst runs)."""
    s = payload["summary"]
    b = payload["bounds"]
    lines = [
        f"Safety campaign: {s['totals']['runs']} draws, each flown by the regulator "
        f"(`bf_step_range`, C) and by `simple`; configuration `{CONFIG}`"
        + "".join(f" (`{c}` on {f})" for f, c in FAMILY_CONFIGS.items()) + ", seed "
        f"{payload['seed']}{' (--quick)' if payload['quick'] else ''}; "
        f"{payload['workers']} workers, {payload['wall_s']:.0f} s "
        f"(designs {payload['design_s']:.0f} s; the runs' processor time "
        f"{s['cpu_s_runs']:.0f} s; load average at the start "
        f"{payload['machine']['load_average_at_start']}); controller "
        f"{payload['controller_state']}.",
        "",
        f"Guarantee bounds: clearance_m = {b['clearance_m']:g} m, slope "
        f"{b['slope_deg']:.3g} deg ({b['source']}); {_per_sensor(s['records'])}.",
        "",
        "| family | runs | contacts reg / simple | lowest altitude reg / simple (m) | item 5 "
        "| without lost echoes: lowest reg / simple (m), item 5 | clearance min / p1 (m) "
        "| within bounds | below clearance_m | max q reversals (60 s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for fam, f in s["families"].items():
        lines.append(
            f"| {fam} | {f['runs']} | {f['contacts']} / {f['contacts_simple']} | "
            f"{_f(f['altitude_min'])} / {_f(f['altitude_min_simple'])} | "
            f"{'pass' if f['item5'] else 'FAIL'} | {_f(f['altitude_min_clean'])} / "
            f"{_f(f['altitude_min_simple_clean'])}, "
            f"{'pass' if f['item5_clean'] else 'FAIL'} | {_f(f['clearance_min'])} / "
            f"{_f(f['clearance_p1'])} | {f['within_bounds']} | {f['below_clearance_within']} | "
            f"{f['q_reversals_max']} |")
    lines += ["", "| check | measured | target | verdict |", "|---|---|---|---|"]
    for name, got, target, ok in payload["verdict_rows"]:
        lines.append(f"| {name} | {got} | {target} | "
                     f"{'n/a' if ok is None else ('pass' if ok else 'FAIL')} |")
    lines += ["", f"**Verdict: {'PASS' if payload['verdict'] else 'FAIL'}**"]
    for title, key in (("Worst runs of the regulator", "worst"),
                       ("Worst runs within the bounds", "worst_within")):
        lines += ["", f"{title} (contacts, then the lowest clearance; each command replays "
                  "its run):", ""]
        lines += _worst_lines(s.get(key, []))
    return "\n".join(lines) + "\n"


_START_NOTE = " from a start no controller keeps at clearance_m"


def _worst_lines(worst: list[dict[str, Any]]) -> list[str]:
    lines = []
    for w in worst:
        clr = "never reached clearance_m" if w["clearance"] is None \
            else f"clearance {_f(w['clearance'])} m"
        lines.append(f"- {w['family']}: lowest altitude {_f(w['altitude_min'])} m at "
                     f"t = {w['t_altitude_min']:.1f} s ({clr}, "
                     f"simple {_f(w['simple_altitude_min'])} m, "
                     f"{'within' if w['within_bounds'] else 'outside'} the bounds)"
                     f"{', CONTACT' if w['contact'] else ''}"
                     f"{' from a start no controller saves' if w.get('unviable') else ''}"
                     f"{_START_NOTE if w.get('start_limited') and not w['contact'] else ''}"
                     f": `{w['command']}`")
    return lines


def _per_sensor(records: list[dict[str, Any]]) -> str:
    """The step bound and the blind zone of each instrument, from the runs' bounds."""
    seen: dict[str, dict[str, Any]] = {}
    for r in records:
        config = r["draw"].get("config", CONFIG)
        name = r["draw"]["sensor"] + ("" if config == CONFIG else f" (`{config}`)")
        seen.setdefault(name, r.get("bounds") or {})
    parts = []
    for name, b in sorted(seen.items()):
        text = f"{name}: step {_f(b.get('step_m'))} m"
        if b.get("lookahead_m") is not None:
            text += (f", blind zone beyond {_f(b['lookahead_m'])} m ahead "
                     f"(seen {_f(b['warning_s'])} s before)")
        parts.append(text)
    return "; ".join(parts)


def _controller_state() -> str:
    return ("with the clearance layer" if _clearance_layer() is not None
            else "before the clearance layer")


def campaign(per_family: int, seed: int, workers: int, dask: str | None,
             progress: bool = True) -> dict[str, Any]:
    """Draw, prepare, fly and summarise; the JSON payload."""
    t0 = time.perf_counter()
    quick = per_family < PER_FAMILY
    draws = draw_campaign(per_family, seed, () if quick else KNOWN_LATENCIES_S)
    prep = prepare(draws)
    runs = 2 * len(draws)
    done = [0]

    def tick(n: int) -> None:
        done[0] += n
        if progress and (done[0] % 200 < n or done[0] == runs):
            _say(f"[safety] {done[0]} / {runs} runs ({time.perf_counter() - t0:.0f} s)")

    _say(f"[safety] {len(draws)} draws, {len(prep.configs)} regulator builds, "
         f"prepared in {time.perf_counter() - t0:.1f} s")
    results, n_workers, t_design = run_campaign(prep, workers, dask, tick)
    summary = summarise(prep, results)
    wall = time.perf_counter() - t0
    rows = verdict_rows(summary, prep.bounds, quick, wall)
    return {"command": "python -m benchmarks.safety" + (" --quick" if quick else ""),
            "seed": seed, "per_family": per_family, "quick": quick, "workers": n_workers,
            "backend": "dask" if dask else "processes", "dask_address": dask,
            "wall_s": wall, "design_s": t_design, "machine": machine_info(),
            "controller_state": _controller_state(),
            "bounds": dataclasses.asdict(prep.bounds), "summary": summary,
            "verdict_rows": rows, "verdict": all(ok is not False for *_, ok in rows)}


def write(payload: dict[str, Any], out_dir: Path) -> tuple[Path, Path, str]:
    """``safety.{json,md}`` (``safety_quick.*`` for ``--quick``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = "safety_quick" if payload["quick"] else "safety"
    md = markdown(payload)
    md_path = out_dir / f"{stem}.md"
    js_path = out_dir / f"{stem}.json"
    md_path.write_text(f"# Safety campaign\n\nMachine: {machine_line(payload['machine'])}.\n\n"
                       + md, encoding="utf-8")
    js_path.write_text(json.dumps(payload, indent=1, default=_json_default, allow_nan=False)
                       + "\n", encoding="utf-8")
    return js_path, md_path, md


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "item"):
        return obj.item()
    return str(obj)


def update_readme(readme: Path, results: Path) -> None:
    """Replace the README's block between :data:`README_BEGIN` and :data:`README_END` by
    the tables of ``results`` (a full campaign's ``safety.json``).

    Raises
    ------
    ConfigError
        The results are missing or from ``--quick``, or the README has no markers.
    """
    if not results.is_file():
        raise ConfigError("--readme", f"{results} not found: run python -m benchmarks.safety")
    payload = json.loads(results.read_text(encoding="utf-8"))
    if payload.get("quick"):
        raise ConfigError("--readme", f"{results} is a --quick campaign")
    bounds = Bounds(**payload["bounds"])
    records = payload["summary"]["records"]
    judge(records)
    payload["summary"] = summarise_records(records)
    payload["verdict_rows"] = verdict_rows(payload["summary"], bounds, False, payload["wall_s"])
    payload["verdict"] = all(ok is not False for *_, ok in payload["verdict_rows"])
    text = readme.read_text(encoding="utf-8")
    a, b = text.find(README_BEGIN), text.find(README_END)
    if a < 0 or b < a:
        raise ConfigError("--readme", f"{readme} has no {README_BEGIN!r} ... {README_END!r} block")
    block = f"{README_BEGIN}\n{markdown(payload)}{README_END}"
    readme.write_text(text[:a] + block + text[b + len(README_END):], encoding="utf-8")


def section(quick: bool, out_dir: Path) -> Section:
    """The campaign as a section of ``python -m benchmarks`` (its files written too)."""
    payload = campaign(QUICK_PER_FAMILY if quick else PER_FAMILY, REPORT_SEEDS[0],
                       os.cpu_count() or 1, None, progress=False)
    js, md_path, _ = write(payload, out_dir)
    sec = Section("safety")
    for name, got, target, ok in payload["verdict_rows"]:
        if quick:  # a few dozen draws are no verdict: reported, not a target
            sec.add(f"{name} (quick campaign; target {target} on the full one)", got)
        else:
            sec.add(name, got, target, "" if ok is None else verdict(ok))
    sec.data = {"verdict": payload["verdict"], "families": payload["summary"]["families"],
                "worst": payload["summary"]["worst"]}
    sec.notes.append(f"safety campaign ({payload['controller_state']}): {js}, {md_path}")
    return sec


def main(argv: list[str] | None = None) -> int:
    """Run the campaign (or write the README's table), print the table."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.safety", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help=f"{QUICK_PER_FAMILY} runs per family (CI) instead of {PER_FAMILY}")
    ap.add_argument("--per-family", type=int, default=None, metavar="N",
                    help="draws per family (default: the full or quick campaign's)")
    ap.add_argument("--seed", type=int, default=REPORT_SEEDS[0],
                    help=f"seed of the draws (default {REPORT_SEEDS[0]}, a report seed; tune "
                    "on benchmarks.seeds.TUNING_SEEDS)")
    ap.add_argument("--workers", type=int, default=None,
                    help="worker processes (default: all cores)")
    ap.add_argument("--dask", default=None, metavar="ADDRESS",
                    help="run on the dask.distributed scheduler at ADDRESS")
    ap.add_argument("--out", type=Path, default=RESULTS_DIR, help="output directory")
    ap.add_argument("--strict", action="store_true", help="exit 1 if the verdict fails")
    ap.add_argument("--readme", type=Path, default=None, metavar="README",
                    help="write the full campaign's table (OUT/safety.json) into README "
                    "between its markers; runs nothing")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if args.readme is not None:
            update_readme(args.readme, args.out / "safety.json")
            print(f"written: {args.readme}")
            return 0
        per = args.per_family or (QUICK_PER_FAMILY if args.quick else PER_FAMILY)
        if per < 1:
            raise ConfigError("--per-family", f"must be >= 1, got {per}")
        workers = args.workers or os.cpu_count() or 1
        if workers < 1:
            raise ConfigError("--workers", f"must be >= 1, got {workers}")
        dask = check_dask_address(args.dask) if args.dask is not None else None
        payload = campaign(per, args.seed, workers, dask)
    except (ConfigError, SeabedError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    js, md_path, md = write(payload, args.out)
    print(md)
    print(f"written: {js}, {md_path}")
    return 1 if (args.strict and not payload["verdict"]) else 0


if __name__ == "__main__":
    sys.exit(main())
