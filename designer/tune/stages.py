"""The stages of ``bottomfollow tune``: plan, design, fly, choose (module docstring of
:mod:`bottomfollow.designer.tune` for the rules).

:func:`plan_tune` reads the survey, draws the cuts, analyses the training cuts and turns
the proposals into candidate configurations; :func:`design_candidates` designs them;
:func:`fly_training` flies every design over the training cuts; :func:`choose` ranks
them and picks the best *safe* one (no training run closer to the seabed than the
clearance, none beyond the pitch budget); :func:`fly_held_out` flies the chosen design,
the baselines and the base design over the held-out cuts; :func:`tune` runs them all.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Config, ConfigError
from ..seabed import Grid, Seabed, SeabedError
from ..seabed.analysis import (
    FollowBand,
    candidates,
    followable_band,
    survey_cuts,
)
from ..seabed.relief import Spectrum, along_track_spectrum
from ..seabed.survey import read_survey
from ..sim import sensors as sns
from ..sim.controllers import make_controller
from ..sim.dask import check_dask_address
from ..sim.pid_search import search_pid
from ..sim.run import run_warnings
from ..sim.runspec import build_spec
from ..sim.scenario import Scenario, SimOptions
from .configs import (
    _parse_toml,
    candidate_toml,
    config_toml,
    file_sha256,
    mount_toml,
    with_flown_sensor,
)
from .options import (
    BASE_KEY,
    BASELINES,
    CUT_MARGIN,
    T_SS_FRACTION,
    CandidateResult,
    TuneError,
    TuneOptions,
    TuneResult,
)
from .runs import _design_worker, _Designed, _feasibility, _Job, _keep, _run_jobs

Say = Callable[[str], None]


class NoSafeDesignError(TuneError):
    """No candidate met the clearance and pitch rules on the training cuts (exit 1)."""


@dataclass(frozen=True)
class _Entry:
    """One candidate before it is designed: its exo-system, box, TOML and why it is not
    designable (``error``)."""

    label: str
    N: int
    T_x: float
    amplitude: float
    half_width: float
    mount_deg: float
    info: dict[str, Any]
    text: str
    error: str | None


@dataclass(frozen=True)
class TunePlan:
    """What :func:`plan_tune` decided: the survey, the cuts, the analysis, the candidates.

    ``groups`` lists the entries (indices) that share one regulator design (they differ
    only in the slope tracker and the echo sounder's mount).
    """

    survey: str
    survey_sha256: str
    grid: Grid
    base: Config
    sensor: sns.Sensors
    budget: float
    cut_length_m: float
    train: list[Seabed]
    test: list[Seabed]
    seeds_train: list[int]
    seeds_test: list[int]
    spectrum: Spectrum
    band: FollowBand | None
    entries: list[_Entry]
    groups: list[list[int]]

    @property
    def name(self) -> str:
        """Name of the candidate configurations."""
        return f"{self.base.name}_tuned"


def _bar(show: bool, total: int, desc: str, unit: str) -> Any:
    from tqdm import tqdm  # here: the CLI's start-up does not import it

    return tqdm(total=total, desc=desc, unit=unit, disable=not show, file=sys.stderr,
                leave=False, dynamic_ncols=True)


def plan_tune(survey: str | os.PathLike[str], base: Config, o: TuneOptions, say: Say
              ) -> TunePlan:
    """Read the survey, draw and analyse the cuts, and list the candidates (no design)."""
    base = with_flown_sensor(base, o.sensor)
    sensor = sns.from_config(base)
    budget = base.limits.theta_max_deg if o.pitch_budget_deg is None else o.pitch_budget_deg
    v_d = base.mission.V_d
    say(f"reading {survey} ...")
    grid = read_survey(survey)
    sha = file_sha256(survey)
    for what, v in (("dx", grid.dx), ("dy", grid.dy)):
        if not (math.isfinite(v) and 0.0 < v < 1.0e4):
            raise SeabedError(f"{survey}: cell size {what} = {v!r} m is not a usable cell size")
    ny, nx = grid.depth.shape
    length = (float(o.cut_length_m) if o.cut_length_m is not None
              else float(math.ceil(CUT_MARGIN * v_d * o.t_final)))
    n_cuts = o.train_cuts + o.test_cuts
    say(f"survey {survey}: {ny} x {nx} cells of {grid.dx:g} x {grid.dy:g} m, "
        f"{100.0 * float(np.mean(np.isfinite(grid.depth))):.0f} % covered; drawing {n_cuts} "
        f"cuts of {length:g} m ...")
    cuts = survey_cuts(grid, n_cuts, length, o.seed, spacing_m=min(1.0, length / 4.0))
    train, test = cuts[:o.train_cuts], cuts[o.train_cuts:]
    seeds = [int(s) for s in np.random.SeedSequence(o.seed).generate_state(n_cuts)]
    spectrum = along_track_spectrum(train, V_d=v_d)
    try:
        band: FollowBand | None = followable_band(spectrum, V_d=v_d,
                                                  theta_max_deg=base.limits.theta_max_deg)
    except SeabedError:
        band = None
    proposed = candidates(spectrum, V_d=v_d, theta_max_deg=base.limits.theta_max_deg,
                          max_harmonics=o.max_harmonics, box_margin=base.collocation.box_margin,
                          max_candidates=o.max_candidates)
    say(f"survey analysis: {len(proposed)} candidates from {len(train)} training cuts")
    base_mount = sensor.echo.mount_deg
    entries = [_Entry(BASE_KEY, base.exo.N, base.exo.T_x, base.exo.amplitude, base.half_width,
                      base_mount, {}, config_toml(base), None)]
    trackers = (True, False) if base.seabed.slope_walk > 0.0 else (False,)
    # the mount (issue 21, item 3) is a design variable like the others: every candidate
    # with each of o.mounts_deg, the base at each one besides its own; the regulator
    # does not depend on it, so the variants share one design (runs._design_worker)
    groups: list[list[int]] = [[0]]
    for m in o.mounts_deg:
        if float(m) != base_mount:
            groups[0].append(len(entries))
            entries.append(_Entry(f"{BASE_KEY}-m{m:g}", base.exo.N, base.exo.T_x,
                                  base.exo.amplitude, base.half_width, float(m),
                                  {"observer_scale": 1.0,
                                   "tracker": bool(base.seabed.slope_walk > 0.0),
                                   "mount_deg": float(m)},
                                  mount_toml(base, f"{base.name}_tuned", m), None))
    for k, c in enumerate(proposed, start=1):
        for scale in o.observer_scales:
            group: list[int] = []
            for m in o.mounts_deg:
                made: list[_Entry] = []
                for trk in trackers:
                    info = {"rank": k, "anchor": c.anchor, "coverage": c.coverage,
                            "score": c.score, "box_slope_deg": c.box_slope_deg,
                            "within_envelope": c.within_envelope,
                            "harmonic_amplitudes": list(c.harmonic_amplitudes),
                            "observer_scale": scale, "tracker": trk, "mount_deg": float(m)}
                    try:
                        text, err = candidate_toml(base, c, f"{base.name}_tuned",
                                                   observer_scale=scale, tracker=trk,
                                                   spectrum=spectrum, mount_deg=m), None
                    except ConfigError as exc:
                        text, err = "", str(exc)
                    label = (f"c{k}" if scale == 1.0 else f"c{k}-x{scale:g}") \
                        + ("-exo" if trk is False and len(trackers) > 1 else "") \
                        + (f"-m{m:g}" if len(o.mounts_deg) > 1 else "")
                    made.append(_Entry(label, c.N, c.T_x, c.amplitude, c.half_width,
                                       float(m), info, text, err))
                if len(made) == 2 and made[0].error is None and made[0].text == made[1].text:
                    # the survey's fit has no slope process: with and without the tracker
                    # are one design; it is flown once, as the one without ("-exo")
                    made = made[1:]
                for e in made:
                    if e.error is None:
                        group.append(len(entries))
                    entries.append(e)
            if group:
                groups.append(group)
    # the largest tables first, so that the worker processes finish together
    groups.sort(key=lambda g: (-entries[g[0]].N, g[0]))
    return TunePlan(str(survey), sha, grid, base, sensor, budget, length, list(train),
                    list(test), seeds[:o.train_cuts], seeds[o.train_cuts:], spectrum, band,
                    entries, groups)


def design_candidates(p: TunePlan, workers: int, say: Say, bars: bool = False
                      ) -> dict[int, _Designed]:
    """Design every designable entry (``{index: (C sources or None, figures, error)}``);
    one progress line per candidate as it is done."""
    import concurrent.futures as cf

    n = sum(len(g) for g in p.groups)
    say(f"designing {len(p.entries)} candidates ...")
    t0 = time.perf_counter()
    designed: dict[int, _Designed] = {}
    items = [(tuple(p.entries[i].text for i in g), p.name) for g in p.groups]

    def done(group: list[int], got: list[_Designed]) -> None:
        for i, d in zip(group, got, strict=True):
            designed[i] = d
            e = p.entries[i]
            what = (f"{d[1].get('method')}, {d[1].get('n_points')} points" if d[0] is not None
                    else f"not designed: {d[2]}")
            say(f"  {e.label} (N = {e.N}, T_x = {e.T_x:.4g} m, box {e.half_width:.3g} m): "
                f"{what} ({len(designed)} of {n}, {time.perf_counter() - t0:.1f} s)")
        bar.update(len(group))

    with _bar(bars, n, "designing", "design") as bar:
        if workers <= 1 or len(items) <= 1:
            for g, it in zip(p.groups, items, strict=True):
                done(g, _design_worker(it))
        else:
            with cf.ProcessPoolExecutor(max_workers=min(workers, len(items))) as ex:
                futs = {ex.submit(_design_worker, it): g
                        for g, it in zip(p.groups, items, strict=True)}
                for fut in cf.as_completed(futs):
                    done(futs[fut], fut.result())
    n_ok = sum(1 for v in designed.values() if v[0] is not None)
    say(f"designed {n_ok} of {len(p.entries)} candidates ({time.perf_counter() - t0:.1f} s)")
    return dict(sorted(designed.items()))


def _sim_options(p: TunePlan, o: TuneOptions) -> Callable[..., SimOptions]:
    scenario = Scenario.from_config(p.base) if o.disturbed else Scenario()

    def opts(sb: Seabed, seed: int, sensor: sns.Sensors | None = None) -> SimOptions:
        # the plant flies the instrument the design assumes (its mount); default p.sensor
        return SimOptions(t_final=o.t_final, t_ss=T_SS_FRACTION * o.t_final,
                          z0=float(sb.depth_at(0.0)) - p.base.mission.h_d, scenario=scenario,
                          seed=seed, log_dt=None, sensor=sensor or p.sensor)

    return opts


def fly_training(p: TunePlan, designed: Mapping[int, _Designed], o: TuneOptions, workers: int,
                 address: str | None, say: Say, bars: bool = False
                 ) -> tuple[dict[int, Config], dict[int, list[dict[str, Any]]], list[str]]:
    """Fly every design over the training cuts: ``(configs, metrics per cut, warnings)``."""
    opts = _sim_options(p, o)
    cfgs: dict[int, Config] = {}
    jobs: list[_Job] = []
    index: dict[int, tuple[int, int]] = {}
    run_id = 0
    for i, (files, _summary, err) in designed.items():
        if files is None or err:
            continue
        cfg = _parse_toml(p.entries[i].text, p.name)
        cfgs[i] = cfg
        flown = sns.from_config(cfg)
        items = []
        for j, sb in enumerate(p.train):
            items.append((run_id, build_spec(cfg, sb, "regulator",
                                             opts(sb, p.seeds_train[j], flown), np.zeros(0))))
            index[run_id] = (i, j)
            run_id += 1
        jobs.append(_Job(files, items))
    warnings = run_warnings(p.base, p.train[0], jobs[0].items[0][1]) if jobs else []
    say(f"flying {run_id} training runs ({len(p.train)} cuts x {len(jobs)} designs, sensor "
        f"{p.sensor.name}) ...")
    t0 = time.perf_counter()
    with _bar(bars, run_id, "training runs", "run") as bar:
        results = _run_jobs(jobs, 0.5 * p.base.mission.h_d, workers, address, bar.update)
    say(f"flew {len(results)} training runs ({time.perf_counter() - t0:.1f} s)")
    per: dict[int, list[dict[str, Any]]] = {i: [{}] * len(p.train) for i in cfgs}
    for rid, m in results.items():
        i, j = index[rid]
        per[i][j] = _keep(m)
    for i, pc in per.items():
        alts = [m["altitude_min"] for m in pc]
        pitch = [m["theta_max_deg"] for m in pc]
        say(f"  {p.entries[i].label}: {o.criterion.value} e_ss_inf "
            f"{o.criterion.reduce([m['e_ss_inf'] for m in pc]):.3g} m, lowest altitude "
            f"{_lowest(alts)}, largest pitch {_highest(pitch)} deg")
    return cfgs, per, warnings


def _lowest(values: Sequence[float | None]) -> str:
    v = [x for x in values if x is not None]
    return "n/a" if len(v) < len(values) or not v else f"{min(v):.2f} m"


def _highest(values: Sequence[float | None]) -> str:
    v = [x for x in values if x is not None]
    return "n/a" if len(v) < len(values) or not v else f"{max(v):.1f}"


def choose(p: TunePlan, designed: Mapping[int, _Designed],
           per: Mapping[int, list[dict[str, Any]]], o: TuneOptions) -> list[CandidateResult]:
    """Rank every candidate (feasible first, then by the criterion, then in candidate
    order; not designed last); the first is the chosen one.

    Raises
    ------
    TuneError
        No candidate could be designed.
    NoSafeDesignError
        No candidate is feasible: a candidate that came closer to the seabed than
        ``min_altitude_m``, or pitched beyond the budget, on any training cut is never
        chosen.
    """
    ranked: list[CandidateResult] = []
    for i, e in enumerate(p.entries):
        err = e.error
        if err is None and i in designed and designed[i][0] is None:
            err = designed[i][2]
        if err is not None or i not in per:
            ranked.append(CandidateResult(e.label, e.N, e.T_x, e.amplitude, e.half_width,
                                          e.mount_deg, e.info, e.text, error=err))
            continue
        pc = per[i]
        score = o.criterion.reduce([m["e_ss_inf"] for m in pc])
        ok, why = _feasibility(pc, o.min_altitude_m, p.budget)
        ranked.append(CandidateResult(e.label, e.N, e.T_x, e.amplitude, e.half_width,
                                      e.mount_deg, e.info, e.text, design=designed[i][1],
                                      per_cut=pc, score=score, feasible=ok,
                                      why_infeasible=why))
    order = sorted(range(len(ranked)), key=lambda k: (ranked[k].error is not None,
                                                      not ranked[k].feasible,
                                                      ranked[k].score, k))
    ranked = [ranked[k] for k in order]
    if ranked[0].error is not None:
        raise TuneError("no candidate could be designed: " + "; ".join(
            f"{c.label}: {c.error}" for c in ranked))
    if not ranked[0].feasible:
        designed_ = [c for c in ranked if c.error is None]
        raise NoSafeDesignError(
            f"no safe design: none of the {len(designed_)} designed candidates kept "
            f"{o.min_altitude_m:g} m of clearance and the {p.budget:g} deg pitch budget on "
            f"every training cut (best {ranked[0].label}: {ranked[0].why_infeasible})")
    return ranked


def tune_pid(p: TunePlan, chosen_cfg: Config, n_designs: int, o: TuneOptions, say: Say
             ) -> Any:
    """``pid`` tuned like the regulator: the same training cuts, seeds, runs and budget (one
    candidate per regulator design flown); ``simple`` stays the paper's."""
    say(f"tuning pid on the training cuts ({n_designs} candidates) ...")
    scenario = Scenario.from_config(p.base) if o.disturbed else Scenario()
    pid = search_pid(chosen_cfg, p.train, p.seeds_train, p.sensor, budget=max(n_designs, 1),
                     t_final=o.t_final, t_ss=T_SS_FRACTION * o.t_final, scenario=scenario,
                     seed=o.seed)
    say(f"tuned pid ({pid.runs} runs, {pid.wall_s:.1f} s)")
    return pid


def fly_held_out(p: TunePlan, chosen_i: int, cfgs: Mapping[int, Config],
                 designed: Mapping[int, _Designed], o: TuneOptions, workers: int,
                 address: str | None, say: Say, bars: bool = False, pid_tuning: Any = None
                 ) -> dict[str, list[dict[str, Any]]]:
    """Fly the chosen design, the baselines (``pid`` with ``pid_tuning``) and the base
    design as it is over the held-out cuts (``{"regulator" | "simple" | "pid" | "base":
    [metrics per cut]}``). Each regulator flies the mount it is designed for; the
    baselines fly the base's instrument, on which ``pid`` was tuned."""
    opts = _sim_options(p, o)
    chosen_cfg = cfgs[chosen_i]
    flown: list[tuple[str, str, Config, dict[str, str] | None, np.ndarray]] = [
        ("regulator", "regulator", chosen_cfg, designed[chosen_i][0], np.zeros(0))]
    for ctrl in BASELINES:
        flown.append((ctrl, ctrl, chosen_cfg, None, make_controller(
            ctrl, chosen_cfg, None, sensor=p.sensor,
            pid_tuning=pid_tuning if ctrl == "pid" else None).params))
    if 0 in cfgs:
        flown.append((BASE_KEY, "regulator", cfgs[0], designed[0][0], np.zeros(0)))
    say(f"flying {len(flown) * len(p.test)} held-out runs ...")
    jobs: list[_Job] = []
    index: dict[int, tuple[str, int]] = {}
    rid = 0
    for key, ctrl, cfg, files, params in flown:
        items = []
        flown_sensor = sns.from_config(cfg) if ctrl == "regulator" else p.sensor
        for j, sb in enumerate(p.test):
            items.append((rid, build_spec(cfg, sb, ctrl, opts(sb, p.seeds_test[j], flown_sensor),
                                          params)))
            index[rid] = (key, j)
            rid += 1
        jobs.append(_Job(files, items))
    t0 = time.perf_counter()
    with _bar(bars, rid, "held-out runs", "run") as bar:
        got = _run_jobs(jobs, 0.5 * p.base.mission.h_d, workers, address, bar.update)
    runs: dict[str, list[dict[str, Any]]] = {f[0]: [{}] * len(p.test) for f in flown}
    for r, m in got.items():
        key, j = index[r]
        runs[key][j] = _keep(m)
    say(f"flew {rid} held-out runs ({time.perf_counter() - t0:.1f} s)")
    return runs


def tune(survey: str | os.PathLike[str], base: Config, options: TuneOptions | None = None, *,
         base_source: str = "", progress: Say | None = None, bars: bool = False
         ) -> TuneResult:
    """Choose ``T_x``, ``N``, the box, the observer and the echo sounder's mount for a
    survey by simulation (module docstring).

    Parameters
    ----------
    survey : str or os.PathLike
        Survey file (BAG, GeoTIFF, XYZ/CSV, npz) or folder of GeoTIFF tiles.
    base : Config
        Base configuration (everything but ``[exo]``, the box, the seabed observer and
        ``[sensor]``, which becomes the flown one: :func:`with_flown_sensor`).
    options : TuneOptions or None
        Options (default :class:`TuneOptions`).
    base_source : str
        How the base was named (recorded; default ``base.name``).
    progress : callable or None
        Called with progress lines (a stage opens with a line ending in ``...``; a line
        about one candidate starts with two spaces).
    bars : bool
        Show a progress bar per stage on stderr.

    Returns
    -------
    TuneResult
        ``held_out_clear`` says whether the chosen design kept ``min_altitude_m`` of
        clearance on every held-out cut.

    Raises
    ------
    SeabedError
        Not a survey, no usable cell size, no covered cut as long as the runs need.
    ConfigError
        Bad options or base configuration.
    SimulationError
        A run could not be done (no C compiler, dask unreachable, ...).
    TuneError
        No candidate could be designed; :class:`NoSafeDesignError`: none is safe.
    """
    o = options or TuneOptions()
    o.validate()
    say = progress or (lambda _msg: None)
    address = check_dask_address(o.dask) if o.dask is not None else None
    workers = o.workers or os.cpu_count() or 1
    p = plan_tune(survey, base, o, say)
    designed = design_candidates(p, workers, say, bars)
    cfgs, per, warnings = fly_training(p, designed, o, workers, address, say, bars)
    ranked = choose(p, designed, per, o)
    chosen = ranked[0]
    chosen_i = [e.label for e in p.entries].index(chosen.label)
    say(f"chose {chosen.label}: N = {chosen.N}, T_x = {chosen.T_x:.4g} m, box "
        f"{chosen.half_width:.3g} m, mount {chosen.mount_deg:g} deg ({o.criterion.value} "
        f"e_ss_inf {chosen.score:.3g} m, feasible)")
    pid = tune_pid(p, cfgs[chosen_i], len(cfgs), o, say)
    test_runs = fly_held_out(p, chosen_i, cfgs, designed, o, workers, address, say, bars,
                             pid_tuning=pid.tuning)
    alts = [m.get("altitude_min") for m in test_runs["regulator"]]
    clear = all(a is not None and a >= o.min_altitude_m for a in alts)
    return TuneResult(
        survey=p.survey, survey_sha256=p.survey_sha256, grid=p.grid, base=p.base,
        base_source=base_source or p.base.name, options=dataclasses.replace(o, dask=None),
        sensor=p.sensor.name, cut_length_m=p.cut_length_m, train=p.train, test=p.test,
        seeds_train=p.seeds_train, seeds_test=p.seeds_test, spectrum=p.spectrum, band=p.band,
        candidates=ranked, chosen=chosen, chosen_config=cfgs[chosen_i], test_runs=test_runs,
        pitch_budget_deg=p.budget, warnings=warnings, pid_search=pid.to_json(),
        held_out_clear=clear)
