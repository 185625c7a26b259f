"""Runs of a safety campaign: each run's metrics and its clearance figures from the log.

A campaign (``python -m benchmarks.safety``) flies many prepared runs
(:class:`~.runspec.RunSpec`) grouped by controller build. :func:`campaign_worker`
runs one chunk of them, locally (a process pool) or on a dask worker
(:func:`.dask._run_dask` with ``worker=campaign_worker``): the chunk carries the
controller's C sources, so a worker compiles the core itself (cached by source hash).

Figures of a run, besides :func:`~.metrics.finish_metrics`'s (read from the log,
one row per control step, so the specs must have ``log_every = 1``):

``clearance``
    The lowest true altitude ``z_s(x) - z`` (m) once the vehicle has been at
    least ``clearance_m`` above the seabed: from the start when it starts that
    high, else from the first control step at which it is (a vehicle placed
    below ``clearance_m`` is judged after it has climbed out, its contact over
    the whole run). ``None`` when it never gets that high.
``t_altitude_min``, ``x_altitude_min``
    Time (s) and position (m) of the lowest altitude on the log.
``q_reversals_60s``
    Reversals of a saturated ``q_ref`` in the first 60 s: sign changes along
    the control steps at which ``|q_ref| >= q_max (1 - 1e-9)`` (issue 19, item 3).
``cpu_s``
    Processor time of the run (packing, the C core and these figures; s).

:func:`max_pullup_altitude` flies, from a run's start, the design model's maximum
pull-up with no sensor in the loop: whether any controller could have kept that
start off the seabed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from ..config import Config
from ..seabed import Seabed
from .controllers import make_controller
from .core import build_core, run_c
from .dask import _core_sha
from .layout import LOG_COLUMNS, P
from .loop import run_python
from .metrics import finish_metrics
from .runspec import RunSpec, build_spec, flown_sensors
from .scenario import SimOptions, SimulationError

#: The per-run metrics a campaign keeps (of :func:`~.metrics.finish_metrics`).
KEPT_METRICS = ("altitude_min", "theta_max_deg", "converged", "contact", "t_contact",
                "diverged", "x_final", "e_ss_inf", "q_saturated_fraction", "flags_or")

#: Window of the reversal count (s).
REVERSAL_WINDOW_S = 60.0

_COL = {name: i for i, name in enumerate(LOG_COLUMNS)}

#: How long the maximum pull-up of :func:`max_pullup_altitude` is flown (s).
PULLUP_S = 20.0


class _PullUp:
    """``q_ref = min(q_max, k_env (theta_env - theta))`` on the true pitch, ``u_ref = V_d``."""

    uses_pitch = True

    def __init__(self, cfg: Config) -> None:
        self.q_max = float(cfg.limits.q_max)
        self.k_env = float(cfg.safety.k_env)
        self.theta_env = math.radians(float(cfg.limits.theta_max_deg)
                                      - float(cfg.safety.pitch_margin_deg))
        self.V_d = float(cfg.mission.V_d)
        self.pitch = 0.0

    def set_pitch(self, pitch: float) -> None:
        self.pitch = pitch

    def init(self, depth: float, altitude: float) -> None:
        """Nothing to initialise (no sensor is read)."""

    def step(self, depth: float, altitude: float, fresh: int) -> tuple[float, float, int]:
        return self.V_d, min(self.q_max, self.k_env * (self.theta_env - self.pitch)), 0


def max_pullup_altitude(cfg: Config, seabed: Seabed, options: SimOptions) -> float:
    """The lowest true altitude (m) of the design model's maximum pull-up from the run's
    start, over :data:`PULLUP_S` s: ``q_ref = q_max`` from ``t = 0``, capped by the pitch
    envelope (``k_env``, ``theta_max_deg - pitch_margin_deg``) on the true pitch, at the
    survey speed, in the run's plant, current and disturbances, no sensor in the loop.
    Below 0, no controller keeps that start off the seabed (Python loop)."""
    o = dataclasses.replace(options, t_final=PULLUP_S, t_ss=None, log_dt=cfg.sampling.dt_control)
    setup = make_controller("simple", cfg, need_c=False, sensor=flown_sensors(cfg, o))
    _, log = run_python(build_spec(cfg, seabed, "simple", o, setup.params), _PullUp(cfg))
    return float(np.min(log[:, _COL["z_s"]] - log[:, _COL["z"]]))


def clearance_figures(log: np.ndarray, clearance_m: float, q_max: float) -> dict[str, Any]:
    """The clearance figures of one run's log (module docstring), one row per control step."""
    alt = log[:, _COL["z_s"]] - log[:, _COL["z"]]
    t = log[:, _COL["t"]]
    above = np.nonzero(alt >= clearance_m)[0]
    clearance = float(np.min(alt[above[0]:])) if above.size else None
    i_min = int(np.argmin(alt))
    q = log[t < REVERSAL_WINDOW_S, _COL["q_ref"]]
    sat = np.sign(q[np.abs(q) >= q_max * (1.0 - 1e-9)])
    return {"clearance": clearance, "t_altitude_min": float(t[i_min]),
            "x_altitude_min": float(log[i_min, _COL["x"]]),
            "q_reversals_60s": int(np.count_nonzero(np.diff(sat) != 0.0))}


def run_figures(spec: RunSpec, lib_path: str, converge_tol: float,
                clearance_m: float) -> dict[str, Any]:
    """One run in the C core: :data:`KEPT_METRICS` and :func:`clearance_figures`."""
    if int(spec.P[P["log_every"]]) != 1:
        raise SimulationError("campaign runs need a log at every control step (log_dt = dt)")
    Mv, log = run_c(spec, lib_path)
    m = finish_metrics(Mv, spec, converge_tol)
    out = {k: m[k] for k in KEPT_METRICS}
    out.update(clearance_figures(log, clearance_m, float(spec.P[P["q_max"]])))
    return out


def campaign_worker(task: tuple[Any, ...]) -> list[tuple[int, dict[str, Any]]]:
    """Run one chunk of a campaign.

    ``task`` is ``(regulator_files or None, core_sha, items, converge_tol,
    clearance_m)`` with ``items`` a list of ``(index, cfg, seabed, controller,
    options, ctrl_params)``: each run is packed here (:func:`~.runspec.build_spec`,
    with a log at every control step), so a chunk travels as its inputs, not as
    its random arrays. Returns ``[(index, figures)]``.

    Raises
    ------
    SimulationError
        The worker's simulation core differs from the client's (another version
        of the package), or the core cannot be built.
    """
    files, core_sha, items, tol, clearance_m = task
    if _core_sha() != core_sha:
        raise SimulationError("this worker has another version of bottomfollow (its simulation "
                              "core differs); install the same one on every worker")
    lib = str(build_core(files))
    out = []
    for index, cfg, seabed, controller, options, params in items:
        c0 = time.process_time()
        o = dataclasses.replace(options, log_dt=cfg.sampling.dt_control)
        spec = build_spec(cfg, seabed, controller, o, params)
        fig = run_figures(spec, lib, tol, clearance_m)
        fig["cpu_s"] = time.process_time() - c0
        out.append((index, fig))
    return out
