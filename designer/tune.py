"""Design for a surveyed area: choose the exo-system by simulation (issue 13, items 3-4).

:func:`tune` reads a survey grid, draws seeded random straight cuts through its covered
cells, analyses the *training* cuts (:mod:`.seabed.analysis`: along-track spectrum,
followable band, ranked ``(T_x, N, amplitude, half_width)`` candidates), turns every
candidate into a configuration (the base configuration with ``[exo] N, T_x, amplitude``
and ``[collocation] half_width`` replaced), designs each one, flies every design over the
training cuts, ranks the designs by a stated criterion and reports the chosen one on the
*held-out* cuts against the ``simple`` and ``pid`` baselines. Nothing is written here
(:mod:`bottomfollow.designer.report.tune` renders the files).

Rules (each is recorded in ``tune.json``):

* Cuts: ``train_cuts + test_cuts`` cuts of one seeded draw (:func:`survey_cuts`, seed
  ``seed``); the first ``train_cuts`` train, the others are held out. They are different
  draws (start point and heading), not necessarily spatially apart. Cut length: ``cut_length_m``
  or ``ceil(CUT_MARGIN V_d t_final)`` m, so the track a run covers fits in the cut.
* Sensor: the runs fly the echo sounder ``sensor`` (default: the base's ``[sensor]``
  if it is not ``ideal``, else :data:`DEFAULT_SENSOR`), and every candidate, the base
  included, carries it in its ``[sensor]`` section, so the design knows its instrument.
* Runs: the disturbed scenario (:meth:`Scenario.from_config` of the base configuration),
  the echo sounder ``sensor``, ``t_final`` seconds, window ``[T_SS_FRACTION t_final,
  t_final]``, each run starting at the target depth ``z_s(0) - h_d`` (the capture is not
  what is tuned). Cut ``i`` has its own noise seed (``SeedSequence(seed)``), the same for
  every controller flown over it (common random numbers).
* The candidates are the survey analysis' ranked proposals, each with every seabed
  observer of ``observer_scales`` (the base's ``gains.L2_poles`` times the factor; labels
  ``c1``, ``c1-x0.5``, ...), each with the base's slope tracker and, when the base has
  one, without it (label suffix ``-exo``: the law's slope from the exo-state, which a
  seabed of sand waves, the harmonics' own, needs; design notes, item 15), and, first,
  the base configuration itself (label ``base``),
  so the tuned design is compared with the design one would otherwise use. When ``N``
  differs from the base's, ``gains.L2_poles`` is extended with the spacing of its first
  two poles (``2N + 1`` poles); a base without
  ``L2_poles`` (Table 2's ``L2`` is for ``N = 1``) cannot change ``N`` and such a
  candidate is reported as not designed.
* Criterion: a statistic of ``e_ss_inf`` over the training cuts (:class:`Criterion`,
  default the 95th percentile, linear interpolation); a run that diverged counts as
  ``inf``. A candidate is *feasible* when no training run comes closer to the seabed than
  ``min_altitude_m`` (``altitude_min``) and none pitches beyond the pitch budget
  (``theta_max_deg``). Ranking: feasible first, then by the criterion, then by candidate
  order; candidates that could not be designed come last.
* Baselines: ``pid`` is tuned on the same training cuts, seeds and runs
  (:func:`.sim.pid_search.search_pid`, as many candidates as regulator designs were
  flown: the same budget) and the held-out ``pid`` flies the gains found; ``simple`` is
  the paper's (the chosen design's ``K`` and ``L1``).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import hashlib
import json
import math
import os
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum, StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from .config import Config, ConfigError, GainMode, Sensor, from_dict
from .seabed import Grid, Seabed, SeabedError
from .seabed.analysis import (
    Candidate,
    FollowBand,
    Spectrum,
    along_track_spectrum,
    candidates,
    followable_band,
    survey_cuts,
)
from .seabed.survey import read_survey
from .sim import sensors as sns
from .sim.controllers import make_controller
from .sim.core import _mc_worker, build_core
from .sim.dask import _core_sha, _run_dask, check_dask_address
from .sim.metrics import _json_clean
from .sim.pid_search import search_pid
from .sim.run import run_warnings
from .sim.runspec import RunSpec, build_spec
from .sim.scenario import Scenario, SimOptions

__all__ = [
    "BASELINES", "BASE_KEY", "CUT_MARGIN", "DEFAULT_SENSOR", "MIN_ALTITUDE_M", "T_SS_FRACTION",
    "CandidateResult", "Criterion", "TuneError", "TuneOptions", "TuneResult", "candidate_toml",
    "config_toml", "file_sha256", "tune", "with_flown_sensor",
]

#: Echo sounder of the runs when neither ``--sensor`` nor the base ``[sensor]`` names one.
DEFAULT_SENSOR = "imagenex852"
#: Cut length over the track a run covers, ``V_d t_final`` (the vehicle may overshoot).
CUT_MARGIN = 1.05
#: Closest approach to the seabed (m) a feasible candidate allows (no seabed contact).
MIN_ALTITUDE_M = 1.0
#: Start of the metrics window as a fraction of ``t_final``.
T_SS_FRACTION = 0.25
#: The baselines the chosen design is compared with on the held-out cuts.
BASELINES = ("simple", "pid")
#: Key of the base design's held-out runs (the design one would use without tuning).
BASE_KEY = "base"
#: Per-run metrics kept in ``tune.json``.
METRIC_KEYS = ("e_ss_inf", "e_ss_2", "e_ss_rms", "altitude_min", "theta_max_deg",
               "q_ref_rms", "theta_rms_deg", "converged", "contact", "diverged")


class TuneError(RuntimeError):
    """No candidate could be designed (a failed computation: the CLI exits 1)."""


class Criterion(StrEnum):
    """Statistic of ``e_ss_inf`` over the training cuts that ranks the candidates."""

    P95 = "p95"
    MEAN = "mean"
    MEDIAN = "median"
    MAX = "max"

    def describe(self) -> str:
        """The statistic in words, for the report."""
        return {Criterion.P95: "95th percentile (linear interpolation)",
                Criterion.MEAN: "mean", Criterion.MEDIAN: "median",
                Criterion.MAX: "maximum"}[self]

    def reduce(self, values: Sequence[float | None]) -> float:
        """The statistic of ``values`` (m); a missing or non-finite value counts as ``inf``."""
        a = np.array([math.inf if v is None or not math.isfinite(v) else float(v)
                      for v in values], dtype=float)
        if a.size == 0:
            return math.inf
        if self is Criterion.MAX:
            return float(np.max(a))
        if not np.all(np.isfinite(a)):
            return math.inf
        if self is Criterion.MEAN:
            return float(np.mean(a))
        if self is Criterion.MEDIAN:
            return float(np.median(a))
        return float(np.percentile(a, 95.0))


@dataclass(frozen=True)
class TuneOptions:
    """Options of :func:`tune` (the ``bottomfollow tune`` flags).

    Attributes
    ----------
    train_cuts, test_cuts : int
        Number of training and held-out cuts (>= 1 each).
    cut_length_m : float or None
        Length of every cut (m); ``None``: ``ceil(CUT_MARGIN V_d t_final)``.
    t_final : float
        Duration of every run (s); the window is ``[T_SS_FRACTION t_final, t_final]``.
    seed : int
        Seed of the cut draw and of the runs' noise.
    max_candidates : int
        Candidates taken from the survey analysis (>= 1), besides the base design.
    max_harmonics : int
        Largest ``N`` proposed (1 to 3). Default 2: an ``N = 3`` design takes about 47 s
        (README, Benchmarks), and on neither shipped BAG did one beat the best ``N <= 2``
        candidate on the training cuts (measured with ``--max-harmonics 3``).
    observer_scales : tuple of float
        Seabed observers tried with every analysis candidate: the base's
        ``gains.L2_poles`` (extended to ``2N + 1``) times each factor (1: as the base;
        0.5: half as fast, which passes less altimeter noise and can be placed with more
        harmonics; 2 and 4: faster, which short sand waves need: on the Portsmouth BAG
        the choice is a x4 observer), and the Kalman observer's process gains times its
        square.
    criterion : Criterion
        Ranking statistic of ``e_ss_inf`` over the training cuts.
    pitch_budget_deg : float or None
        Largest ``theta_max_deg`` of a feasible candidate (deg); ``None``: the base
        configuration's ``limits.theta_max_deg``.
    min_altitude_m : float
        Smallest ``altitude_min`` of a feasible candidate (m).
    sensor : str or None
        Echo-sounder preset of the runs; ``None``: the base ``[sensor]`` if it is not
        ``ideal``, else :data:`DEFAULT_SENSOR`.
    disturbed : bool
        Fly the disturbed scenario (default) or the nominal one.
    workers : int or None
        Local worker processes (default: all cores).
    dask : str or None
        Address of a dask.distributed scheduler for the runs (the designs stay local).
    """

    train_cuts: int = 8
    test_cuts: int = 10
    cut_length_m: float | None = None
    t_final: float = 600.0
    seed: int = 1
    max_candidates: int = 4
    max_harmonics: int = 2
    observer_scales: tuple[float, ...] = (1.0, 0.5, 2.0, 4.0)
    criterion: Criterion = Criterion.P95
    pitch_budget_deg: float | None = None
    min_altitude_m: float = MIN_ALTITUDE_M
    sensor: str | None = None
    disturbed: bool = True
    workers: int | None = None
    dask: str | None = None

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first bad option (CLI spelling)."""
        for name in ("train_cuts", "test_cuts", "max_candidates", "max_harmonics"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(_flag(name), f"must be an integer >= 1, got {v!r}")
        if self.max_harmonics > 3:
            raise ConfigError("--max-harmonics", f"at most 3 are supported, got "
                              f"{self.max_harmonics}")
        sc = self.observer_scales
        if (not isinstance(sc, tuple) or not sc or len(set(sc)) != len(sc)
                or not all(isinstance(v, int | float) and not isinstance(v, bool)
                           and math.isfinite(v) and 0.0 < v <= 10.0 for v in sc)):
            raise ConfigError("--observer-scales", f"must be distinct numbers in (0, 10], got "
                              f"{sc!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError("--seed", f"must be an integer >= 0, got {self.seed!r}")
        _finite_positive("--t-final", self.t_final)
        if self.cut_length_m is not None:
            _finite_positive("--cut-length", self.cut_length_m)
        if self.pitch_budget_deg is not None:
            v = _finite_positive("--pitch-budget-deg", self.pitch_budget_deg)
            if v >= 90.0:
                raise ConfigError("--pitch-budget-deg", f"must be below 90 deg, got {v:g}")
        if not (isinstance(self.min_altitude_m, int | float)
                and math.isfinite(self.min_altitude_m) and self.min_altitude_m >= 0.0):
            raise ConfigError("--min-altitude", f"must be a number >= 0, got "
                              f"{self.min_altitude_m!r}")
        if not isinstance(self.criterion, Criterion):
            raise ConfigError("--criterion", f"must be a Criterion, got {self.criterion!r}")
        if self.workers is not None and (isinstance(self.workers, bool)
                                         or not isinstance(self.workers, int)
                                         or self.workers < 1):
            raise ConfigError("--workers", f"must be an integer >= 1, got {self.workers!r}")
        if self.sensor is not None and self.sensor not in sns.PRESETS:
            raise ConfigError("--sensor", f"unknown sensor {self.sensor!r}; choose one of "
                              + ", ".join(sns.PRESETS))


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _finite_positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(name, f"must be a number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(name, f"must be a positive number, got {value!r}")
    return v


@dataclass(frozen=True)
class CandidateResult:
    """One candidate design and its training runs.

    Attributes
    ----------
    label : str
        ``base`` (the base configuration) or ``c1``, ``c2``, ... (survey analysis rank).
    N : int
        Harmonics.
    T_x : float
        Fourier horizon (m).
    amplitude : float
        ``exo.amplitude`` (m).
    half_width : float
        Collocation box half-width (m).
    analysis : dict
        The survey analysis' figures (coverage, score, box slope; empty for ``base``).
    config_text : str
        The candidate's configuration as TOML (without the header of ``config.toml``).
    error : str or None
        Why the candidate could not be designed, or ``None``.
    design : dict
        Design figures (regulator method, points, residuals, solver) when designed.
    per_cut : list of dict
        Metrics of each training run (:data:`METRIC_KEYS`), in cut order.
    score : float
        The criterion's value over ``per_cut`` (m), ``inf`` if not designed.
    feasible : bool
        Contact and pitch rules met on every training cut.
    why_infeasible : str
        Empty, or the rules broken.
    """

    label: str
    N: int
    T_x: float
    amplitude: float
    half_width: float
    analysis: dict[str, Any]
    config_text: str
    error: str | None = None
    design: dict[str, Any] = field(default_factory=dict)
    per_cut: list[dict[str, Any]] = field(default_factory=list)
    score: float = math.inf
    feasible: bool = False
    why_infeasible: str = ""

    def to_json(self) -> dict[str, Any]:
        """The candidate's entry of ``tune.json``."""
        out: dict[str, Any] = {
            "label": self.label, "N": self.N, "T_x": self.T_x, "amplitude": self.amplitude,
            "half_width": self.half_width, "analysis": self.analysis,
            "designed": self.error is None, "error": self.error, "design": self.design,
            "score": self.score, "feasible": self.feasible,
            "why_infeasible": self.why_infeasible, "train": self.per_cut,
        }
        cleaned: dict[str, Any] = _json_clean(out)
        return cleaned


@dataclass(frozen=True)
class TuneResult:
    """Everything :func:`tune` found (the report renders it).

    Attributes
    ----------
    survey : str
        The survey path as given.
    survey_sha256 : str
        SHA-256 of the survey file (of the sorted tiles' digests for a folder).
    grid : Grid
        The survey grid.
    base : Config
        The base configuration.
    base_source : str
        How the base was given (a shipped example name or a path).
    options : TuneOptions
        The options.
    sensor : str
        Name of the echo sounder flown.
    cut_length_m : float
        Length of every cut (m).
    train, test : list of Seabed
        Training and held-out cuts.
    seeds_train, seeds_test : list of int
        Noise seed of each training and held-out cut.
    spectrum : Spectrum
        Along-track spectrum of the training cuts.
    band : FollowBand or None
        Its followable band (``None`` if it has no slope energy below the cutoff).
    candidates : list of CandidateResult
        Every candidate, in ranked order (best first).
    chosen : CandidateResult
        The first of ``candidates``.
    chosen_config : Config
        Its configuration.
    test_runs : dict
        ``{"regulator" | "simple" | "pid" | "base": [metrics per held-out cut]}``: the
        chosen design, the baselines, and the base design as it is (absent if it could not
        be designed).
    pitch_budget_deg : float
        The pitch budget applied (deg).
    warnings : list of str
        Warnings of the runs (seabed too short ...).
    pid_search : dict
        The ``pid`` gains search on the training cuts
        (:meth:`..sim.pid_search.PidSearchResult.to_json`): the held-out ``pid`` flies them.
    """

    survey: str
    survey_sha256: str
    grid: Grid
    base: Config
    base_source: str
    options: TuneOptions
    sensor: str
    cut_length_m: float
    train: list[Seabed]
    test: list[Seabed]
    seeds_train: list[int]
    seeds_test: list[int]
    spectrum: Spectrum
    band: FollowBand | None
    candidates: list[CandidateResult]
    chosen: CandidateResult
    chosen_config: Config
    test_runs: dict[str, list[dict[str, Any]]]
    pitch_budget_deg: float
    warnings: list[str]
    pid_search: dict[str, Any] = field(default_factory=dict)


# ---------------------------------------------------------------------------
# configurations
# ---------------------------------------------------------------------------


def _toml_value(v: Any) -> str:
    if isinstance(v, Enum):
        v = v.value
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ConfigError("config", f"cannot write the non-finite number {v!r} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ConfigError("config", f"cannot write {type(v).__name__} {v!r} to TOML")


def config_toml(cfg: Config) -> str:
    """``cfg`` as TOML that :func:`load_config` reads back to an equal configuration.

    Every section with every key (:meth:`Config.to_dict`, so the resolved collocation
    method, box and grid), keys whose value is ``None`` left out; ``gains.L2`` is left
    out when ``gains.L2_poles`` replaces it and its shape does not fit ``N``.
    """
    d = cfg.to_dict()
    lines = [f"name = {_toml_value(cfg.name)}"]
    for section, values in d.items():
        if not isinstance(values, dict):
            continue
        lines.append("")
        lines.append(f"[{section}]")
        for key, value in values.items():
            if value is None:
                continue
            if (section == "gains" and key == "L2" and cfg.gains.L2_poles is not None
                    and len(cfg.gains.L2) != 2 * cfg.exo.N + 1):
                continue
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _parse_toml(text: str, name: str) -> Config:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:  # our own writer: a programming error
        raise ConfigError("config", f"generated TOML does not parse: {exc}") from None
    return from_dict(data, name=name)


def _poles_for(base: Config, n: int) -> tuple[float, ...] | None:
    """``gains.L2_poles`` for ``N = n``: the base's, extended by its first spacing."""
    poles = base.gains.L2_poles
    if poles is None:
        return None
    if len(poles) == 2 * n + 1:
        return tuple(poles)
    step = poles[1] - poles[0] if len(poles) > 1 else -0.1
    return tuple(poles[0] + k * step for k in range(2 * n + 1))


def candidate_toml(base: Config, cand: Candidate, name: str, *,
                   observer_scale: float = 1.0, tracker: bool = True) -> str:
    """The TOML of ``base`` with the candidate's ``[exo]``, collocation box and observer.

    ``exo.N``, ``exo.T_x``, ``exo.amplitude`` and ``collocation.half_width`` are the
    candidate's; the collocation method and grid are left to their defaults for ``N``
    (``method`` and ``n_points`` dropped) unless ``N`` equals the base's; ``L2_poles``
    follow :func:`_poles_for`, multiplied by ``observer_scale`` (0.5: a seabed observer
    half as fast), and ``range_observer`` process gains by its square (the same for the
    Kalman observer of ``bf_step_range``); ``tracker = False`` turns the slope tracker
    off (``range_observer.tracker_slope_noise = 0``), else it is the base's.

    Raises
    ------
    ConfigError
        If the candidate changes ``N`` or ``observer_scale`` is not 1 but the base has no
        ``gains.L2_poles`` and gives its gains (``mode = "given"``): Table 2's ``L2`` is
        for the base's ``N`` only, and only placed poles can be scaled.
    """
    d = base.to_dict()
    n = int(cand.N)
    if observer_scale != 1.0 and base.gains.L2_poles is None:
        raise ConfigError("gains.L2_poles", "the base gives no seabed observer poles to scale "
                          f"(observer scale {observer_scale:g})")
    if base.gains.L2_poles is not None:
        d["gains"]["L2_poles"] = [observer_scale * p for p in _poles_for(base, n) or ()]
    # the echo-sounder path's Kalman observer: its bandwidth goes as the square root of
    # the process noise, so the same factor on the bandwidth is its square on the gains
    for key in ("process_gain", "mean_process_gain", "slope_process_gain"):
        d["range_observer"][key] = float(d["range_observer"][key]) * observer_scale ** 2
    if not tracker:
        d["range_observer"]["tracker_slope_noise"] = 0.0
    d["exo"].update(N=n, T_x=float(cand.T_x), amplitude=float(cand.amplitude))
    d["collocation"]["half_width"] = float(cand.half_width)
    if n != base.exo.N:
        d["collocation"].pop("method")
        d["collocation"].pop("n_points")
        if base.gains.L2_poles is None and base.gains.mode is GainMode.GIVEN:
            raise ConfigError("gains.L2_poles", f"the base gives L2 for N = {base.exo.N}; "
                              f"a candidate with N = {n} needs gains.L2_poles or "
                              "gains.mode = 'lqr' in the base configuration")
        d["gains"].pop("L2")
    data: dict[str, Any] = {sec: {k: v for k, v in vals.items() if v is not None}
                            for sec, vals in d.items() if isinstance(vals, dict)}
    data["name"] = name
    cfg = from_dict(data, name=name)
    return config_toml(cfg)


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a survey file; for a folder, of its ``*.tif``/``*.tiff`` tiles' names and
    digests in name order."""
    p = Path(path)
    if p.is_dir():
        h = hashlib.sha256()
        for q in sorted(q for q in p.iterdir() if q.suffix.lower() in (".tif", ".tiff")):
            h.update(q.name.encode())
            h.update(file_sha256(q).encode())
        return h.hexdigest()
    h = hashlib.sha256()
    with p.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# ---------------------------------------------------------------------------
# designs and runs
# ---------------------------------------------------------------------------


_Designed = tuple[dict[str, str] | None, dict[str, Any], str]


def _design_worker(item: tuple[tuple[str, ...], str]) -> list[_Designed]:
    """Design the candidates of ``item``'s texts, which differ only in
    ``[range_observer]`` (the slope tracker on and off), so that the regulator is
    designed once: for each ``(C sources or None, design figures, error or "")``."""
    from .controller.emit import render_controller
    from .design import run_design
    from .regulator import RegulatorError

    texts, name = item
    try:
        cfgs = [_parse_toml(text, name) for text in texts]
        design = run_design(cfgs[0])
    except (ConfigError, RegulatorError, ArithmeticError, ValueError) as exc:
        return [(None, {}, " ".join(str(exc).split()))] * len(texts)
    j = design.to_json()
    reg = j["regulator"]
    summary = {k: reg.get(k) for k in ("method", "n_points", "residual_collocation",
                                       "residual_test", "solver")}
    summary["lambda_critical"] = j["stability"].get("lambda_critical")
    out: list[_Designed] = []
    for cfg in cfgs:
        files = render_controller(dataclasses.replace(design, cfg=cfg))
        out.append(({n: files[n] for n in ("bf_controller.h", "bf_controller.c")},
                    dict(summary), ""))
    return out


def _design_all(items: list[tuple[tuple[str, ...], str]], workers: int) -> list[_Designed]:
    if workers <= 1 or len(items) <= 1:
        return [d for it in items for d in _design_worker(it)]
    with cf.ProcessPoolExecutor(max_workers=min(workers, len(items))) as ex:
        return [d for ds in ex.map(_design_worker, items) for d in ds]


@dataclass(frozen=True)
class _Job:
    """Runs that share one controller build: ``files`` (None: no regulator) and specs."""

    files: dict[str, str] | None
    items: list[tuple[int, RunSpec]]


def _run_jobs(jobs: Sequence[_Job], tol: float, workers: int, dask: str | None,
              tick: Callable[[int], None]) -> dict[int, dict[str, Any]]:
    """Run every spec of ``jobs`` (C core), locally on ``workers`` processes or on dask."""
    total = sum(len(j.items) for j in jobs)

    def chunks(items: list[tuple[int, RunSpec]], n: int) -> list[list[tuple[int, RunSpec]]]:
        size = max(1, min(5, total // (4 * n) or 1))
        return [items[a:a + size] for a in range(0, len(items), size)]

    if dask is not None:
        sha = _core_sha()

        def make_tasks(n_workers: int) -> list[tuple[Any, ...]]:
            return [(j.files, sha, c, tol) for j in jobs for c in chunks(j.items, n_workers)]

        remote, _ = _run_dask(dask, make_tasks, total, tick)
        return remote
    libs = [str(build_core(j.files)) for j in jobs]
    tasks = [(lib, c, tol) for lib, j in zip(libs, jobs, strict=True)
             for c in chunks(j.items, workers)]
    results: dict[int, dict[str, Any]] = {}
    if not tasks:
        return results
    if workers <= 1:
        for t in tasks:
            got = _mc_worker(t)
            results.update(got)
            tick(len(got))
        return results
    with cf.ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as ex:
        for fut in cf.as_completed([ex.submit(_mc_worker, t) for t in tasks]):
            got = fut.result()
            results.update(got)
            tick(len(got))
    return results


def _keep(m: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = _json_clean({k: m[k] for k in METRIC_KEYS})
    return out


def _feasibility(per_cut: Sequence[Mapping[str, Any]], min_alt: float, budget: float
                 ) -> tuple[bool, str]:
    why = []
    alts = [m["altitude_min"] for m in per_cut]
    if any(a is None or a < min_alt for a in alts):
        n = sum(1 for a in alts if a is None or a < min_alt)
        why.append(f"altitude below {min_alt:g} m on {n} of {len(alts)} training cuts")
    pitch = [m["theta_max_deg"] for m in per_cut]
    if any(p is None or p > budget for p in pitch):
        n = sum(1 for p in pitch if p is None or p > budget)
        why.append(f"pitch above the {budget:g} deg budget on {n} of {len(pitch)} training cuts")
    return not why, "; ".join(why)


def with_flown_sensor(base: Config, name: str | None) -> Config:
    """``base`` with the ``[sensor]`` the runs fly: preset ``name`` (no overrides) if given,
    else the base's own section if its preset is not ``ideal``, else
    :data:`DEFAULT_SENSOR`. Every candidate is designed for the instrument it flies with."""
    if name is not None:
        return dataclasses.replace(base, sensor=Sensor(preset=name))
    if base.sensor.preset != "ideal":
        return base
    return dataclasses.replace(base, sensor=Sensor(preset=DEFAULT_SENSOR))


def tune(survey: str | os.PathLike[str], base: Config, options: TuneOptions | None = None, *,
         base_source: str = "", progress: Callable[[str], None] | None = None) -> TuneResult:
    """Choose ``T_x``, ``N`` and the box for a survey by simulation (module docstring).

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
        Called with progress lines (a stage opens with a line ending in ``...``).

    Returns
    -------
    TuneResult

    Raises
    ------
    SeabedError
        Not a survey, no usable cell size, no covered cut as long as the runs need.
    ConfigError
        Bad options or base configuration.
    SimulationError
        A run could not be done (no C compiler, dask unreachable, ...).
    TuneError
        No candidate could be designed.
    """
    o = options or TuneOptions()
    o.validate()
    say = progress or (lambda _msg: None)
    address = check_dask_address(o.dask) if o.dask is not None else None
    workers = o.workers or os.cpu_count() or 1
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
    spacing = min(1.0, length / 4.0)
    say(f"survey {survey}: {ny} x {nx} cells of {grid.dx:g} x {grid.dy:g} m, "
        f"{100.0 * float(np.mean(np.isfinite(grid.depth))):.0f} % covered; drawing {n_cuts} "
        f"cuts of {length:g} m ...")
    cuts = survey_cuts(grid, n_cuts, length, o.seed, spacing_m=spacing)
    train, test = cuts[:o.train_cuts], cuts[o.train_cuts:]
    seeds = [int(s) for s in np.random.SeedSequence(o.seed).generate_state(n_cuts)]
    seeds_train, seeds_test = seeds[:o.train_cuts], seeds[o.train_cuts:]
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

    entries: list[tuple[str, int, float, float, float, dict[str, Any], str, str | None]] = []
    base_text = config_toml(base)
    entries.append(("base", base.exo.N, base.exo.T_x, base.exo.amplitude, base.half_width, {},
                    base_text, None))
    trackers = (True, False) if base.range_observer.tracker_slope_noise > 0.0 else (False,)
    # entries that differ only in the slope tracker share one design of the regulator
    groups: list[list[int]] = [[0]]
    for k, c in enumerate(proposed, start=1):
        for scale in o.observer_scales:
            group: list[int] = []
            for trk in trackers:
                info = {"rank": k, "anchor": c.anchor, "coverage": c.coverage,
                        "score": c.score, "box_slope_deg": c.box_slope_deg,
                        "within_envelope": c.within_envelope,
                        "harmonic_amplitudes": list(c.harmonic_amplitudes),
                        "observer_scale": scale, "tracker": trk}
                try:
                    text, err = candidate_toml(base, c, f"{base.name}_tuned",
                                               observer_scale=scale, tracker=trk), None
                except ConfigError as exc:
                    text, err = "", str(exc)
                label = (f"c{k}" if scale == 1.0 else f"c{k}-x{scale:g}") \
                    + ("-exo" if trk is False and len(trackers) > 1 else "")
                if err is None:
                    group.append(len(entries))
                entries.append((label, c.N, c.T_x, c.amplitude, c.half_width, info, text,
                                err))
            if group:
                groups.append(group)

    say(f"designing {len(entries)} candidates ...")
    # the largest tables first, so that the worker processes finish together
    groups.sort(key=lambda g: (-entries[g[0]][1], g[0]))
    todo = [i for g in groups for i in g]
    t0 = time.perf_counter()
    done = _design_all([(tuple(entries[i][6] for i in g), f"{base.name}_tuned")
                        for g in groups], workers)
    designed: dict[int, _Designed] = dict(zip(todo, done, strict=True))
    n_ok = sum(1 for v in designed.values() if v[0] is not None)
    say(f"designed {n_ok} of {len(entries)} candidates ({time.perf_counter() - t0:.1f} s)")

    scenario = Scenario.from_config(base) if o.disturbed else Scenario()
    t_ss = T_SS_FRACTION * o.t_final
    tol = 0.5 * base.mission.h_d

    def opts(sb: Seabed, seed: int) -> SimOptions:
        return SimOptions(t_final=o.t_final, t_ss=t_ss, z0=float(sb.depth_at(0.0))
                          - base.mission.h_d, scenario=scenario, seed=seed, log_dt=None,
                          sensor=sensor)

    cfgs: dict[int, Config] = {}
    jobs: list[_Job] = []
    index: dict[int, tuple[int, int]] = {}
    run_id = 0
    for i, (files, _summary, err) in designed.items():
        if files is None or err:
            continue
        cfg = _parse_toml(entries[i][6], f"{base.name}_tuned")
        cfgs[i] = cfg
        items = []
        for j, sb in enumerate(train):
            items.append((run_id, build_spec(cfg, sb, "regulator", opts(sb, seeds_train[j]),
                                             np.zeros(0))))
            index[run_id] = (i, j)
            run_id += 1
        jobs.append(_Job(files, items))
    warnings: list[str] = []
    if jobs:
        warnings = run_warnings(base, train[0], jobs[0].items[0][1])
    say(f"flying {run_id} training runs ({len(train)} cuts x {len(jobs)} designs, sensor "
        f"{sensor.name}) ...")
    t0 = time.perf_counter()
    results = _run_jobs(jobs, tol, workers, address, lambda _n: None)
    say(f"flew {len(results)} training runs ({time.perf_counter() - t0:.1f} s)")
    per: dict[int, list[dict[str, Any]]] = {i: [{}] * len(train) for i in cfgs}
    for rid, m in results.items():
        i, j = index[rid]
        per[i][j] = _keep(m)

    ranked: list[CandidateResult] = []
    for i, (label, n, t_x, amp, hw, info, text, err) in enumerate(entries):
        if err is None and i in designed and designed[i][0] is None:
            err = designed[i][2]
        if err is not None or i not in per:
            ranked.append(CandidateResult(label, n, t_x, amp, hw, info, text, error=err))
            continue
        pc = per[i]
        score = o.criterion.reduce([m["e_ss_inf"] for m in pc])
        ok, why = _feasibility(pc, o.min_altitude_m, budget)
        ranked.append(CandidateResult(label, n, t_x, amp, hw, info, text, design=designed[i][1],
                                      per_cut=pc, score=score, feasible=ok, why_infeasible=why))
    order = sorted(range(len(ranked)), key=lambda k: (ranked[k].error is not None,
                                                      not ranked[k].feasible,
                                                      ranked[k].score, k))
    ranked = [ranked[k] for k in order]
    if ranked[0].error is not None:
        raise TuneError("no candidate could be designed: " + "; ".join(
            f"{c.label}: {c.error}" for c in ranked))
    chosen = ranked[0]
    chosen_i = [e[0] for e in entries].index(chosen.label)
    chosen_cfg = cfgs[chosen_i]
    say(f"chose {chosen.label}: N = {chosen.N}, T_x = {chosen.T_x:.4g} m, box "
        f"{chosen.half_width:.3g} m ({o.criterion.value} e_ss_inf {chosen.score:.3g} m, "
        f"{'feasible' if chosen.feasible else 'NOT feasible'})")

    # pid tuned like the regulator: the same training cuts, seeds, runs and budget (one
    # candidate per regulator design flown); simple stays the paper's
    say(f"tuning pid on the training cuts ({len(jobs)} candidates) ...")
    pid = search_pid(chosen_cfg, train, seeds_train, sensor, budget=max(len(jobs), 1),
                     t_final=o.t_final, t_ss=t_ss, scenario=scenario, seed=o.seed)
    say(f"tuned pid ({pid.runs} runs, {pid.wall_s:.1f} s)")
    # the chosen design, the baselines and, for comparison, the base design as it is
    flown: list[tuple[str, str, Config, dict[str, str] | None, np.ndarray]] = [
        ("regulator", "regulator", chosen_cfg, designed[chosen_i][0], np.zeros(0))]
    for ctrl in BASELINES:
        flown.append((ctrl, ctrl, chosen_cfg, None, make_controller(
            ctrl, chosen_cfg, None, sensor=sensor,
            pid_tuning=pid.tuning if ctrl == "pid" else None).params))
    if 0 in cfgs:
        flown.append((BASE_KEY, "regulator", cfgs[0], designed[0][0], np.zeros(0)))
    say(f"flying {len(flown) * len(test)} held-out runs ...")
    test_jobs: list[_Job] = []
    test_index: dict[int, tuple[str, int]] = {}
    rid = 0
    for key, ctrl, cfg, files, params in flown:
        items = []
        for j, sb in enumerate(test):
            items.append((rid, build_spec(cfg, sb, ctrl, opts(sb, seeds_test[j]), params)))
            test_index[rid] = (key, j)
            rid += 1
        test_jobs.append(_Job(files, items))
    t0 = time.perf_counter()
    got = _run_jobs(test_jobs, tol, workers, address, lambda _n: None)
    test_runs: dict[str, list[dict[str, Any]]] = {f[0]: [{}] * len(test) for f in flown}
    for r, m in got.items():
        key, j = test_index[r]
        test_runs[key][j] = _keep(m)
    say(f"flew {rid} held-out runs ({time.perf_counter() - t0:.1f} s)")
    return TuneResult(
        survey=str(survey), survey_sha256=sha, grid=grid, base=base,
        base_source=base_source or base.name, options=dataclasses.replace(o, dask=None),
        sensor=sensor.name, cut_length_m=length, train=list(train), test=list(test),
        seeds_train=seeds_train, seeds_test=seeds_test, spectrum=spectrum, band=band,
        candidates=ranked,
        chosen=chosen, chosen_config=chosen_cfg, test_runs=test_runs, pitch_budget_deg=budget,
        warnings=warnings, pid_search=pid.to_json())
