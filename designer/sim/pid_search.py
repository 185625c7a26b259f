"""The gains search of the ``pid`` baseline: one search, objective and budget for every sensor.

:func:`search_pid` flies candidate :class:`~..controller.baselines.PIDTuning` over
training seabeds with the instrument and scenario given, and keeps the best by a stated
rule. ``python -m benchmarks.tune_baselines`` runs it for every sensor preset, with and
without an AHRS, on :func:`training_seabeds` drawn with the tuning seeds, and writes the
table :mod:`..controller.pid_gains`; ``bottomfollow tune`` runs it on the survey's
training cuts, so that the held-out comparison flies a ``pid`` tuned like the regulator.

Rules:

* Search space :data:`SPACE`: each gain within a stated box, on a log scale where the
  gain is a scale (all but ``K_ff``). ``int_max`` and the pitch limit stay the defaults.
* Candidates (seeded, deterministic): first the start tuning (:data:`PID_DEFAULTS`
  unless given), then ``budget // 2 - 1`` uniform draws over the box (in the scaled
  coordinates), then draws around the incumbent, each coordinate moved by a normal step
  whose width shrinks linearly from 0.15 to 0.03 of the box.
* Runs: every training seabed with its seed (common random numbers for every
  candidate), starting at the target depth ``z_s(0) - h_d``.
* Feasible: no run diverged, none came closer to the seabed than
  :data:`MIN_ALTITUDE_M`, and the mean fraction of the window ``q_ref`` spends at its
  limit is at most :data:`QSAT_BUDGET` (without it the best candidates chatter
  bang-bang on the noise; the note of the old ideal-altimeter search says the same).
* Objective: the mean over the runs of ``log(e_ss_rms)`` (m), so every seabed weighs
  the same whatever its roughness. Ranking: by the violation of the rules (0 when
  feasible: :func:`judge`), then by the objective, then by candidate order.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import Config
from ..controller import baselines as ctl
from ..instruments import Sensors
from ..seabed import Seabed
from ..seabed.catalogue import bathymetry_dir
from ..seabed.families import draw_family, family_seabed
from ..seabed.grid import load_grid, random_transects
from .core import build_core, run_c
from .metrics import finish_metrics
from .runspec import build_spec
from .scenario import Scenario, SimOptions

#: The box of each searched gain: ``(low, high, log scale)``.
SPACE: dict[str, tuple[float, float, bool]] = {
    "kf_depth_noise": (0.003, 0.3, True),
    "kf_slope_noise": (0.001, 0.3, True),
    "tau_depth": (0.05, 2.0, True),
    "Kp": (0.1, 5.0, True),
    "Ki": (0.002, 0.2, True),
    "Kd": (0.3, 15.0, True),
    "tau_d": (0.1, 10.0, True),
    "K_ff": (0.0, 1.0, False),
    "K_theta": (0.5, 5.0, True),
}
#: Closest approach to the seabed of a feasible candidate (m), as ``tune``'s rule.
MIN_ALTITUDE_M = 1.0
#: Largest mean fraction of the window with ``q_ref`` at its limit of a feasible candidate.
QSAT_BUDGET = 0.05
#: Synthetic families of the training seabeds (one per tuning seed, in turn).
TRAINING_FAMILIES = ("sandwaves", "boulders", "ramps", "steps", "seamounts")


@dataclass(frozen=True)
class PidSearchResult:
    """What :func:`search_pid` found.

    Attributes
    ----------
    tuning : PIDTuning
        The best candidate.
    feasible : bool
        Whether it met the rules.
    objective : float
        Its mean ``log(e_ss_rms)`` (``inf``: a run diverged).
    e_ss_rms : list of float
        Its ``e_ss_rms`` per training run (m).
    q_sat : float
        Its mean fraction of the window at the ``q_ref`` limit.
    evaluations : int
        Candidates flown (the budget).
    runs : int
        Training runs flown.
    wall_s : float
        Wall time (s).
    """

    tuning: ctl.PIDTuning
    feasible: bool
    objective: float
    e_ss_rms: list[float] = field(default_factory=list)
    q_sat: float = math.nan
    evaluations: int = 0
    runs: int = 0
    wall_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """Plain data (the tuning's fields and the figures; not the wall time, so that
        the same inputs give the same data)."""
        return {"tuning": dataclasses.asdict(self.tuning), "feasible": self.feasible,
                "objective": self.objective, "e_ss_rms": list(self.e_ss_rms),
                "q_sat": self.q_sat, "evaluations": self.evaluations, "runs": self.runs}


def training_seabeds(seeds: Sequence[int], length_m: float) -> list[tuple[Seabed, int]]:
    """Training seabeds, each with its noise seed: two per seed ``s`` (the ``i``-th).

    ``random_transects(monterey grid, 1, length_m, s)`` (none if the draw fails) and a
    member of ``TRAINING_FAMILIES[i % 5]`` drawn with ``default_rng(s)``
    (:func:`..seabed.families.draw_family`, ``length`` set to ``length_m``).
    """
    grid = load_grid(bathymetry_dir() / "monterey_canyon_grid.npz")
    out: list[tuple[Seabed, int]] = []
    for i, s in enumerate(seeds):
        out += [(sb, int(s)) for sb in random_transects(grid, 1, length_m, int(s),
                                                         prefix=f"cut-s{int(s)}-")]
        name = TRAINING_FAMILIES[i % len(TRAINING_FAMILIES)]
        out.append((family_seabed(draw_family(name, np.random.default_rng(int(s)),
                                              length=float(length_m))), int(s)))
    return out


def _to_unit(t: ctl.PIDTuning) -> np.ndarray:
    out = []
    for k, (lo, hi, log) in SPACE.items():
        v = float(getattr(t, k))
        u = (math.log(max(v, lo) / lo) / math.log(hi / lo)) if log else (v - lo) / (hi - lo)
        out.append(min(max(u, 0.0), 1.0))
    return np.array(out)


def _from_unit(u: np.ndarray, base: ctl.PIDTuning) -> ctl.PIDTuning:
    vals = {}
    for x, (k, (lo, hi, log)) in zip(u, SPACE.items(), strict=True):
        x = min(max(float(x), 0.0), 1.0)
        vals[k] = float(lo * (hi / lo) ** x) if log else float(lo + x * (hi - lo))
    return dataclasses.replace(base, **vals)


def judge(metrics: Sequence[dict[str, Any]]) -> tuple[float, float, float]:
    """``(violation, objective, mean q_sat)`` of one candidate's runs (module rules).

    ``violation`` is 0 for a feasible candidate, else the runs closer to the seabed
    than :data:`MIN_ALTITUDE_M` plus the excess of the mean ``q_sat`` over
    :data:`QSAT_BUDGET` (``inf``: a run diverged or none was flown).
    """
    if not metrics or any(m["diverged"] or not math.isfinite(m["e_ss_rms"])
                          for m in metrics):
        return math.inf, math.inf, math.nan
    qsat = float(np.mean([m["q_saturated_fraction"] for m in metrics]))
    obj = float(np.mean([math.log(max(m["e_ss_rms"], 1e-6)) for m in metrics]))
    low = sum(1 for m in metrics if not m["altitude_min"] >= MIN_ALTITUDE_M)
    return float(low) + max(qsat - QSAT_BUDGET, 0.0), obj, qsat


def search_pid(cfg: Config, seabeds: Sequence[Seabed], seeds: Sequence[int],
               sensor: Sensors, *, budget: int = 40, t_final: float = 300.0,
               t_ss: float | None = None, scenario: Scenario | None = None,
               start: ctl.PIDTuning | None = None, seed: int = 0,
               progress: Callable[[str], None] | None = None) -> PidSearchResult:
    """Search the ``pid`` gains for ``sensor`` over ``seabeds`` (module rules).

    Parameters
    ----------
    cfg : Config
        The configuration the runs fly (vehicle, limits, ``[disturbance]``).
    seabeds, seeds : sequence
        Training seabeds and the noise seed of each (same length).
    sensor : Sensors
        The instrument flown (the filter's noise comes from it).
    budget : int
        Candidates flown (>= 1).
    t_final, t_ss : float
        Run length and start of the window (s); ``t_ss = None``: ``t_final / 3``.
    scenario : Scenario or None
        Disturbances (``None``: :meth:`Scenario.from_config`, the disturbed scenario).
    start : PIDTuning or None
        The first candidate (``None``: :data:`PID_DEFAULTS`).
    seed : int
        Seed of the candidate draws.
    progress : callable or None
        Called with a line per improvement.
    """
    if len(seabeds) != len(seeds) or not seabeds:
        raise ValueError("search_pid needs as many seeds as seabeds, at least one")
    if budget < 1:
        raise ValueError(f"search_pid needs a budget of at least 1 candidate, got {budget}")
    t0 = time.perf_counter()
    say = progress or (lambda _m: None)
    scn = Scenario.from_config(cfg) if scenario is None else scenario
    window = t_final / 3.0 if t_ss is None else t_ss
    lib = build_core(None)
    specs = [build_spec(cfg, sb, "pid", SimOptions(
        t_final=t_final, t_ss=window, z0=float(sb.depth_at(0.0)) - cfg.mission.h_d,
        scenario=scn, seed=int(s), log_dt=None, sensor=sensor), np.zeros(0))
        for sb, s in zip(seabeds, seeds, strict=True)]
    tol = 0.5 * cfg.mission.h_d
    base = start or ctl.PID_DEFAULTS
    rng = np.random.default_rng(seed)
    n_random = max(budget // 2 - 1, 0)
    best: tuple[float, float] | None = None
    best_res: PidSearchResult | None = None
    x_best = _to_unit(base)
    for k in range(budget):
        if k == 0:
            u = _to_unit(base)
        elif k <= n_random:
            u = rng.uniform(0.0, 1.0, len(SPACE))
        else:
            frac = (k - n_random - 1) / max(budget - n_random - 2, 1)
            width = 0.15 + (0.03 - 0.15) * frac
            u = np.clip(x_best + rng.normal(0.0, width, len(SPACE)), 0.0, 1.0)
        tuning = _from_unit(u, base) if k > 0 else base
        params = ctl.pid_param_vector(ctl.pid_params(cfg, tuning, sensor))
        ms = []
        for spec in specs:
            Mv, _ = run_c(dataclasses.replace(spec, ctrl_params=params), lib)
            ms.append(finish_metrics(Mv, spec, tol))
        bad, obj, qsat = judge(ms)
        if best is None or (bad, obj) < best:
            best = (bad, obj)
            x_best = u
            best_res = PidSearchResult(tuning, bad == 0.0, obj,
                                       [float(m["e_ss_rms"]) for m in ms], qsat)
            say(f"  {sensor.name}: candidate {k}: objective {obj:.4f} (q_sat {qsat:.3f}, "
                f"violation {bad:.3g})")
    if best_res is None:  # pragma: no cover - budget >= 1 flies at least one candidate
        raise RuntimeError("no candidate was flown")
    return dataclasses.replace(best_res, evaluations=budget, runs=budget * len(specs),
                               wall_s=time.perf_counter() - t0)
