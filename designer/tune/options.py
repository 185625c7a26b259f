"""The options, rules and results of ``bottomfollow tune`` (:mod:`bottomfollow.designer.tune`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from ..config import Config, ConfigError
from ..seabed import Grid, Seabed
from ..seabed.analysis import FollowBand
from ..seabed.relief import Spectrum
from ..sim import sensors as sns
from ..strictjson import clean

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
#: Largest |sensor.mount_deg| tune may try (deg): the configuration's own bound.
MOUNT_MAX_DEG = 45.0
#: Per-run metrics kept in ``tune.json``.
METRIC_KEYS = ("e_ss_inf", "e_ss_2", "e_ss_rms", "altitude_min", "theta_max_deg",
               "q_ref_rms", "theta_rms_deg", "converged", "contact", "diverged")


class TuneError(RuntimeError):
    """No candidate could be designed, or none is safe (a failed computation: the CLI exits 1)."""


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
    mounts_deg : tuple of float
        Echo-sounder mount angles tried with every candidate (``sensor.mount_deg``, deg
        forward from the body's down axis, within +/-45): each candidate is designed for,
        and flies with, each of them (labels ``...-m20``), and the base is flown at each
        one besides its own (``base-m20``). Default 0, 20 and 40 deg: a forward beam sees
        the seabed ahead (design notes, item 17; on the training cuts of the shipped
        Portsmouth grid the base's p95 e_ss_inf is 0.66, 0.43 and 0.25 m at 0, 20 and
        40 deg); three mounts triple the designs flown, so the grid is coarse.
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
    mounts_deg: tuple[float, ...] = (0.0, 20.0, 40.0)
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
        mo = self.mounts_deg
        if (not isinstance(mo, tuple) or not mo or len(set(mo)) != len(mo)
                or not all(isinstance(v, int | float) and not isinstance(v, bool)
                           and math.isfinite(v) and abs(v) <= MOUNT_MAX_DEG for v in mo)):
            raise ConfigError("--mounts", f"must be distinct angles within +/-"
                              f"{MOUNT_MAX_DEG:g} deg, got {mo!r}")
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
    mount_deg : float
        The echo sounder's mount (``sensor.mount_deg``, deg) it is designed for and flies.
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
    mount_deg: float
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
            "half_width": self.half_width, "mount_deg": self.mount_deg,
            "analysis": self.analysis,
            "designed": self.error is None, "error": self.error, "design": self.design,
            "score": self.score, "feasible": self.feasible,
            "why_infeasible": self.why_infeasible, "train": self.per_cut,
        }
        cleaned: dict[str, Any] = clean(out)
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
    held_out_clear : bool
        The chosen design kept ``options.min_altitude_m`` of clearance on every held-out
        cut (a check of the choice, never a part of it).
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
    held_out_clear: bool = True


