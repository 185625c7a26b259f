"""Closed-loop simulation of the bottom-following loop, baselines, Monte Carlo.

Plant (vertical plane, paper eqs. 1a-c, 2b, and the first-order autopilots of
eq. 18), state ``s = [x, z, w, theta, u, q]``::

    x'     = u cos th + w sin th                                  (1a)
    z'     = -u sin th + w cos th + w_c(t)                        (1b) + current
    w'     = (m_u u q + Z_w w + Z_ww w |w|) / m_w                 (2b), tau_e = 0
    th'    = q                                                    (1c)
    u'     = lambda_u (u_ref - u) + b_u(t)                        (18a)
    q'     = lambda_q (q_ref - q) + b_q(t)                        (18b)

Parameters: ``m_u = m - X_udot``, ``m_w = m - Z_wdot``, ``Z_w``, ``Z_ww`` from
Table 1 of the paper (``cfg.vehicle``: m = 30 kg, X_udot = -2.2 kg,
Z_wdot = -4.0 kg, Z_w = -3 kg/s, Z_ww = -12.4 kg/m); autopilot bandwidths
``lambda_u``, ``lambda_q`` from ``cfg.autopilot`` (default 5 1/s; the
linearised loop needs more than ``lambda_critical`` ~ 0.15 1/s).

Vertical current: ``w_c`` (m/s, positive down, NED) is an irrotational
current, so ``u``, ``w`` are velocities *relative to the water* (the
hydrodynamics of eq. 2b act on them; Fossen 2021, Sec. 10.3: for a constant
irrotational current the rigid-body terms can be written in relative
velocities). The body-frame current is ``(-sin th, cos th) w_c``; adding it to
``(u, w)`` in eqs. (1a, 1b) gives the equations above: the current simply adds
to the NED depth rate. The surge autopilot holds the speed through water.

6-DOF plant (``SimOptions.plant = "sixdof"``, C back end only): the vehicle of
:mod:`designer.sixdof` (Table 1 plus Fossen's REMUS 100) with its surge,
pitch-rate and heading inner loops, state ``[x, y, z, phi, theta, psi, u, v,
w, p, q, r, delta_s, delta_r, T]``. The loop, the measurements, the metrics
and the log see its vertical-plane view ``[x, z, w, theta, u, q]`` (north
position, depth, body heave, pitch, surge, pitch rate); the altimeter stays
vertical in NED. ``b_u``, ``b_q`` add to ``u'``, ``q'`` and ``w_c`` to the
depth rate, as here.

Altitude: ``h = z_s(x) - z``, the *vertical* distance from the vehicle to the
seabed below it (the echo sounder is taken as pointing straight down in NED).

Multi-rate loop (NOTES item 10): the plant is integrated by RK4 at
``dt_plant`` (1 ms); the controller runs every ``dt_control`` (10 ms) with a
zero-order hold on ``(u_ref, q_ref)``; depth is measured at every control
step; the altimeter gives a sample every ``dt_altimeter`` (100 ms), passed
with ``altitude_fresh = 1`` (between samples the last sample is passed with
``altitude_fresh = 0``). The controller is initialised (``init``) from the
first measurements at ``t = 0`` and stepped at ``t = 0, dt, 2 dt, ...``.

Two back ends compute the same thing:

* ``c`` -- a small C core (the plant, the loop, the seabed as a sampled array
  with linear interpolation or the analytic sinusoid, the ``simple`` and
  ``pid`` controllers, and the generated ``bf_controller.c`` for
  ``regulator``), compiled at run time with ``cc -O2 -std=c99 -shared -fPIC``
  and cached per source hash (:func:`cache_dir`), loaded with ctypes.
* ``python`` -- the same loop in Python, one plant step at a time (slow: for
  short runs and for checking), driving any Python controller object.

All random inputs (noise, dropouts, outliers, disturbance signals) are drawn
up front with ``numpy.random.default_rng(seed)``, so both back ends see the
same ones.

Metrics (``interfaces.md``): ``e_ss(t) = z_s(x(t)) - h_d - z(t)`` sampled at
every plant step; the steady-state window is ``[t_ss, t_f]`` (default
``t_ss = 0.6 t_f``: the paper's Fig. 5 shows ``[600, 1000]`` s);
``e_ss_2 = sqrt(int e^2 dt)`` (trapezoidal rule), ``e_ss_inf = max |e|``,
``e_ss_rms = e_ss_2 / sqrt(t_f - t_ss)``. ``altitude_min`` and
``theta_max_deg`` are over the whole run (safety figures); the ``*_ss``
variants over the window. ``converged`` = every state stayed finite, the
vehicle never touched the seabed (true altitude > 0 at every plant step), and
``max |e|`` over the last quarter of the window is at most ``converge_tol``
(default ``0.5 h_d``).
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import dataclasses
import hashlib
import importlib
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from designer import controllers as ctl
from designer.config import Config, ConfigError, Vehicle
from designer.seabed import Seabed, SeabedError, resolve_seabed
from designer.sixdof import SD_FIELDS, SixDofParams
from designer.sixdof import pack as pack_sixdof

CONTROLLERS = ("regulator", "simple", "pid")
BACKENDS = ("auto", "c", "python")

#: Paper's initial depth for the real seabed (NOTES item 11).
PAPER_Z0 = 30.0


class SimulationError(RuntimeError):
    """The simulation could not be run (no C compiler, missing controller, ...): exit 1."""


class Plant(StrEnum):
    """The simulated vehicle: the vertical-plane model (module docstring) or the
    6-DOF vehicle with its inner loops (:mod:`designer.sixdof`, C back end only)."""

    VERTICAL = "vertical"
    SIXDOF = "sixdof"

    @classmethod
    def parse(cls, value: Any) -> Plant:
        """``vertical``, ``sixdof`` or the CLI spelling ``6dof``; else :class:`ConfigError`."""
        v = str(value).strip().lower()
        if v == "6dof":
            return cls.SIXDOF
        try:
            return cls(v)
        except ValueError:
            raise ConfigError("plant", f"unknown plant {value!r}; choose vertical or 6dof"
                              ) from None


#: CLI spellings: ``6dof`` is the REMUS 100 set (``SixDofParams()``), ``6dof-paper``
#: the same vehicle with the paper's inner-loop assumptions
#: (``SixDofParams.paper_assumptions()``).
PLANTS = ("vertical", "6dof", "6dof-paper")


# ------------------------------------------------------------------ options


@dataclass(frozen=True)
class Scenario:
    """Disturbances and sensor faults of a run (all zero: the nominal run).

    Attributes
    ----------
    noise_depth, noise_altitude : float
        Bounds (m) of uniform additive noise on the depth (every control step)
        and altitude (every altimeter sample).
    b_u, b_q : float
        Bounds of the autopilot disturbances of eq. (18) (m/s^2, rad/s^2):
        each is a sum of three sinusoids with seeded frequencies in
        [0.05, 1] rad/s and phases, scaled so that ``|b| <= bound``.
    current_mean, current_amp : float
        Vertical current ``w_c(t)`` (m/s, positive down): mean plus a bounded
        sum of three slow sinusoids (0.01 to 0.1 rad/s) of total amplitude
        ``current_amp``.
    dropout_prob : float
        Probability that an altimeter sample is a dropout (NaN is passed).
    outlier_prob, outlier_size : float
        Probability that an altimeter sample is an outlier, and its size: the
        sample is off by ``U(-outlier_size, outlier_size)`` m.
    """

    noise_depth: float = 0.0
    noise_altitude: float = 0.0
    b_u: float = 0.0
    b_q: float = 0.0
    current_mean: float = 0.0
    current_amp: float = 0.0
    dropout_prob: float = 0.0
    outlier_prob: float = 0.0
    outlier_size: float = 3.0

    @classmethod
    def from_config(cls, cfg: Config) -> Scenario:
        """The disturbed scenario: the bounds of ``cfg.disturbance`` plus a slow
        2 cm/s vertical current, 5 % altimeter dropouts and 1 % outliers of up to 3 m."""
        d = cfg.disturbance
        return cls(noise_depth=d.noise_depth, noise_altitude=d.noise_altitude, b_u=d.b_u,
                   b_q=d.b_q, current_mean=0.0, current_amp=0.02, dropout_prob=0.05,
                   outlier_prob=0.01, outlier_size=3.0)

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first bad field."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"scenario.{f.name}", f"must be a finite number, got {v!r}")
            if f.name != "current_mean" and v < 0:
                raise ConfigError(f"scenario.{f.name}", f"must be >= 0, got {v:g}")
        for name in ("dropout_prob", "outlier_prob"):
            if getattr(self, name) > 1.0:
                raise ConfigError(f"scenario.{name}", "is a probability, must be <= 1")


@dataclass(frozen=True)
class SimOptions:
    """One run: duration, window, initial state, disturbances, seed, logging.

    Attributes
    ----------
    t_final : float
        Final time ``t_f`` (s).
    t_ss : float or None
        Start of the steady-state window (s); ``None``: ``0.6 t_final``.
    z0 : float or None
        Initial depth (m). ``None``: :func:`default_initial_depth`.
    x0, w0, theta0, q0 : float
        Initial along-track position (m), heave (m/s), pitch (rad), pitch rate.
    u0 : float or None
        Initial surge speed (m/s); ``None``: ``V_d`` (cruising at the start).
    scenario : Scenario
        Disturbances and sensor faults (default: none).
    seed : int
        Seed of every random input of the run.
    vehicle : Vehicle or None
        Plant parameters if they differ from the design's (Monte Carlo).
    log_dt : float or None
        Logging period (s, rounded to control steps); ``None``: no log.
    converge_tol : float or None
        ``converged`` needs ``max |e|`` over the last quarter of the window
        at most this (m); ``None``: ``0.5 h_d``.
    plant : Plant or str
        ``vertical`` (default) or ``sixdof`` (also ``6dof``): the 6-DOF vehicle
        of :mod:`designer.sixdof`; its Table 1 terms come from ``vehicle``
        (or ``cfg.vehicle``), so the Monte Carlo perturbs them too.
    sixdof : SixDofParams or None
        The 6-DOF parameters beyond Table 1; ``None``: ``SixDofParams()``.
    """

    t_final: float = 1000.0
    t_ss: float | None = None
    z0: float | None = None
    x0: float = 0.0
    w0: float = 0.0
    theta0: float = 0.0
    u0: float | None = None
    q0: float = 0.0
    scenario: Scenario = field(default_factory=Scenario)
    seed: int = 0
    vehicle: Vehicle | None = None
    log_dt: float | None = 0.1
    converge_tol: float | None = None
    plant: Plant | str = Plant.VERTICAL
    sixdof: SixDofParams | None = None


def default_initial_depth(seabed: Seabed, cfg: Config) -> float:
    """Initial depth when the run does not give one.

    The paper starts the real-seabed runs at ``z(0) = 30`` m (NOTES item 11).
    That is kept wherever the seabed at the start is at least ``h_d`` below
    30 m; otherwise (the Portsmouth transect is 12-16 m deep, the Monterey
    rims about 30 m) and for the sinusoid (the brief: start near the seabed;
    the design is local) the run starts at the target depth
    ``z_s(x0) - h_d``, with the observers started from the measurements.
    """
    target = float(seabed.depth_at(0.0)) - cfg.mission.h_d
    if seabed.analytic is not None:
        return target
    return PAPER_Z0 if PAPER_Z0 <= target else target


# ------------------------------------------------------------------ results


#: Columns of the log (one row per ``log_dt``, at control instants, after the
#: controller's step). ``z_s_est`` is the seabed depth the controller believes
#: (m): the regulator's observer output ``F eta2`` (``bf_seabed_estimate``),
#: the held measured seabed depth for ``simple`` and ``pid``.
LOG_COLUMNS = ("t", "x", "z", "w", "theta", "u", "q", "u_ref", "q_ref", "z_s", "e",
               "depth_meas", "altitude_meas", "flags", "z_s_est")


@dataclass
class SimResult:
    """A run: metrics, log, and what was run."""

    metrics: dict[str, Any]
    log: dict[str, np.ndarray]
    controller: str
    backend: str
    seabed: str
    z0: float
    wall_s: float
    warnings: list[str] = field(default_factory=list)
    plant: str = "vertical"

    def to_json(self) -> dict[str, Any]:
        """The ``simulate --json`` object (``interfaces.md`` keys first)."""
        out = dict(self.metrics)
        out.update({"controller": self.controller, "seabed": self.seabed,
                    "backend": self.backend, "plant": self.plant, "z0": self.z0,
                    "wall_s": round(self.wall_s, 4),
                    "warnings": list(self.warnings)})
        cleaned: dict[str, Any] = _json_clean(out)
        return cleaned


def _json_clean(obj: Any) -> Any:
    """Replace non-finite floats by ``None`` (strict JSON), numpy scalars by Python."""
    if isinstance(obj, dict):
        return {k: _json_clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_clean(v) for v in obj]
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


# ---------------------------------------------------------- shared layout

#: Scalar parameters of a run, in the order of the C core's ``P`` array.
P_FIELDS = (
    "m_u", "m_w", "Z_w", "Z_ww", "lambda_u", "lambda_q",
    "dt_plant", "n_sub", "n_alt", "n_ctrl", "log_every",
    "x0", "z0", "w0", "th0", "u0", "q0",
    "h_d", "t_ss", "t_end", "seabed_kind", "sb_mean", "sb_amp", "sb_k", "sb_phase", "sb_dx",
    "ctrl", "has_dist", "z_abort", "q_max",
    # 6-DOF plant (designer/sixdof.py): 0 = vertical plane, 1 = 6-DOF; then its
    # packed parameters (layout sixdof.SD_FIELDS; zeros for the vertical plant)
    "plant", *(f"sd_{name}" for name in SD_FIELDS),
)
P = {name: i for i, name in enumerate(P_FIELDS)}

#: Accumulators of the metrics (C core's ``M`` array).
M_FIELDS = (
    "sum_e2", "max_e", "n_win", "alt_min", "th_max", "alt_min_ss", "th_max_ss", "e_end_max",
    "contact", "diverged", "t_reached", "sum_e", "t_contact", "flags_or", "n_qsat", "x_final",
    "e_prev", "in_win", "t_win0", "z_min", "n_steps", "sum_dq", "n_dq",
)
M = {name: i for i, name in enumerate(M_FIELDS)}

CTRL_KIND = {"regulator": 0, "simple": 1, "pid": 2, "python": 3}
NCOMP = 3  # sinusoids per disturbance signal
DSTRIDE = 1 + 3 * NCOMP


def _dist_signals(scn: Scenario, rng: np.random.Generator) -> np.ndarray:
    """``(3, DSTRIDE)``: b_u, b_q, w_c as offset + sum of NCOMP sinusoids (amp, omega, phase)."""
    d = np.zeros((3, DSTRIDE))
    specs = ((scn.b_u, 0.0, (0.05, 1.0)), (scn.b_q, 0.0, (0.05, 1.0)),
             (scn.current_amp, scn.current_mean, (0.01, 0.1)))
    for i, (bound, offset, (lo, hi)) in enumerate(specs):
        weights = rng.uniform(0.2, 1.0, NCOMP)
        omegas = rng.uniform(lo, hi, NCOMP)
        phases = rng.uniform(0.0, 2.0 * math.pi, NCOMP)
        d[i, 0] = offset
        amps = bound * weights / weights.sum()
        for k in range(NCOMP):
            d[i, 1 + 3 * k: 4 + 3 * k] = (amps[k], omegas[k], phases[k])
    return d


def _measurement_arrays(scn: Scenario, rng: np.random.Generator, n_ctrl: int,
                        n_alt: int) -> tuple[np.ndarray, np.ndarray]:
    """Depth noise per control step; additive altimeter error per sample (NaN = dropout)."""
    n_samples = (n_ctrl + n_alt - 1) // n_alt
    nd = rng.uniform(-1.0, 1.0, n_ctrl) * scn.noise_depth
    na = rng.uniform(-1.0, 1.0, n_samples) * scn.noise_altitude
    u_out = rng.uniform(0.0, 1.0, n_samples)
    out_val = rng.uniform(-1.0, 1.0, n_samples) * scn.outlier_size
    u_drop = rng.uniform(0.0, 1.0, n_samples)
    na = np.where(u_out < scn.outlier_prob, na + out_val, na)
    na = np.where(u_drop < scn.dropout_prob, np.nan, na)
    return np.ascontiguousarray(nd), np.ascontiguousarray(na)


def _ratio(name: str, big: float, small: float, what: str) -> int:
    r = big / small
    n = int(round(r))
    if n < 1 or abs(r - n) > 1e-6 * max(r, 1.0):
        raise ConfigError(name, f"must be an integer multiple of {what} ({big:g} / {small:g})")
    return n


@dataclass(frozen=True)
class RunSpec:
    """Everything both back ends need for one run (plain arrays, picklable)."""

    P: np.ndarray
    dist: np.ndarray
    seabed: np.ndarray
    noise_depth: np.ndarray
    alt_add: np.ndarray
    ctrl_params: np.ndarray
    controller: str


def build_spec(cfg: Config, seabed: Seabed, controller: str, options: SimOptions,
               ctrl_params: np.ndarray) -> RunSpec:
    """Pack a run (validating the options)."""
    o = options
    o.scenario.validate()
    s = cfg.sampling
    n_sub = _ratio("sampling.dt_control", s.dt_control, s.dt_plant, "sampling.dt_plant")
    n_alt = _ratio("sampling.dt_altimeter", s.dt_altimeter, s.dt_control,
                   "sampling.dt_control")
    if not (math.isfinite(o.t_final) and o.t_final > 0):
        raise ConfigError("t_final", f"must be a positive number of seconds, got {o.t_final!r}")
    n_ctrl = int(round(o.t_final / s.dt_control))
    if n_ctrl < 1:
        raise ConfigError("t_final", f"{o.t_final:g} s is shorter than one control period")
    t_f = n_ctrl * s.dt_control
    t_ss = 0.6 * t_f if o.t_ss is None else float(o.t_ss)
    if not (math.isfinite(t_ss) and 0.0 <= t_ss < t_f):
        raise ConfigError("t_ss", f"must be in [0, t_final) = [0, {t_f:g}), got {t_ss!r}")
    t_end = t_f - 0.25 * (t_f - t_ss)
    veh = o.vehicle or cfg.vehicle
    z0 = default_initial_depth(seabed, cfg) if o.z0 is None else float(o.z0)
    u0 = cfg.mission.V_d if o.u0 is None else float(o.u0)
    for name, v in (("z0", z0), ("x0", o.x0), ("w0", o.w0), ("theta0", o.theta0),
                    ("u0", u0), ("q0", o.q0)):
        if not math.isfinite(v):
            raise ConfigError(name, f"must be finite, got {v!r}")
    if abs(o.theta0) >= 1.4:
        raise ConfigError("theta0", "initial pitch must be within +/-80 deg")
    if o.log_dt is None:
        log_every = 0
    else:
        if not o.log_dt > 0:
            raise ConfigError("log_dt", f"must be > 0, got {o.log_dt!r}")
        log_every = max(1, int(round(o.log_dt / s.dt_control)))
    rng = np.random.default_rng(o.seed)
    dist = _dist_signals(o.scenario, rng)
    nd, na = _measurement_arrays(o.scenario, rng, n_ctrl, n_alt)
    if seabed.analytic == "sinusoid":
        from designer import seabed as sbm
        kind = 1.0
        sb_pars = (sbm.SINUSOID_MEAN_M, sbm.SINUSOID_AMPLITUDE_M, sbm.SINUSOID_WAVENUMBER,
                   sbm.SINUSOID_PHASE_RAD, 1.0)
        sb_arr = np.zeros(2)
    elif seabed.analytic is None:
        kind = 0.0
        sb_pars = (0.0, 0.0, 0.0, 0.0, seabed.spacing)
        sb_arr = np.ascontiguousarray(seabed.depth, dtype=float)
    else:  # pragma: no cover - no other analytic seabeds exist
        raise SeabedError(f"{seabed.name}: analytic seabed {seabed.analytic!r} not supported")
    vals = {
        "m_u": veh.m_u, "m_w": veh.m_w, "Z_w": veh.Z_w, "Z_ww": veh.Z_ww,
        "lambda_u": cfg.autopilot.lambda_u, "lambda_q": cfg.autopilot.lambda_q,
        "dt_plant": s.dt_control / n_sub, "n_sub": n_sub, "n_alt": n_alt, "n_ctrl": n_ctrl,
        "log_every": log_every, "x0": o.x0, "z0": z0, "w0": o.w0, "th0": o.theta0,
        "u0": u0, "q0": o.q0, "h_d": cfg.mission.h_d, "t_ss": t_ss, "t_end": t_end,
        "seabed_kind": kind, "sb_mean": sb_pars[0], "sb_amp": sb_pars[1], "sb_k": sb_pars[2],
        "sb_phase": sb_pars[3], "sb_dx": sb_pars[4], "ctrl": CTRL_KIND[controller],
        "has_dist": float(np.any(dist[:, [0, 1, 4, 7]] != 0.0)), "z_abort": 1e4,
        "q_max": cfg.limits.q_max,
        "plant": 0.0,
    }
    sd = np.zeros(len(SD_FIELDS))
    if Plant.parse(o.plant) is Plant.SIXDOF:
        vals["plant"] = 1.0
        try:
            sd = pack_sixdof(o.sixdof or SixDofParams(), veh, cfg.autopilot)
        except ValueError as exc:
            name, _, why = str(exc).partition(": ")
            raise ConfigError(name, why or str(exc)) from None
    vals.update({f"sd_{name}": float(sd[i]) for i, name in enumerate(SD_FIELDS)})
    Pv = np.array([float(vals[k]) for k in P_FIELDS])
    return RunSpec(Pv, np.ascontiguousarray(dist), sb_arr, nd, na,
                   np.ascontiguousarray(ctrl_params, dtype=float), controller)


def finish_metrics(Mv: np.ndarray, spec: RunSpec, converge_tol: float) -> dict[str, Any]:
    """The metrics dictionary from the accumulators."""
    Pv = spec.P
    dt_c = Pv[P["dt_plant"]] * Pv[P["n_sub"]]
    t_f = Pv[P["n_ctrl"]] * dt_c
    m = {k: float(Mv[i]) for k, i in M.items()}
    t_ss = Pv[P["t_ss"]]
    diverged = m["diverged"] > 0
    win = t_f - m["t_win0"] if m["n_win"] > 0 else float("nan")
    e2 = math.sqrt(m["sum_e2"]) if not diverged else float("nan")
    rms = e2 / math.sqrt(win) if win > 0 else float("nan")
    e_inf = m["max_e"] if not diverged else float("nan")
    contact = m["contact"] > 0
    converged = bool(not diverged and not contact and math.isfinite(e_inf)
                     and m["e_end_max"] <= converge_tol)
    return {
        "e_ss_2": e2,
        "e_ss_inf": e_inf,
        "e_ss_rms": rms,
        "t_ss": float(t_ss),
        "t_f": float(t_f),
        "altitude_min": m["alt_min"],
        "theta_max_deg": math.degrees(m["th_max"]),
        "converged": converged,
        "e_ss_mean": m["sum_e"] / win if win > 0 and not diverged else float("nan"),
        "altitude_min_ss": m["alt_min_ss"],
        "theta_max_ss_deg": math.degrees(m["th_max_ss"]),
        "e_end_inf": m["e_end_max"],
        "converge_tol": converge_tol,
        "contact": contact,
        "t_contact": m["t_contact"] if contact else None,
        "diverged": diverged,
        "t_reached": m["t_reached"],
        "x_final": m["x_final"],
        "z_min": m["z_min"],
        "q_saturated_fraction": m["n_qsat"] / max(Pv[P["n_ctrl"]], 1.0),
        "q_ref_activity": m["sum_dq"] / (m["n_dq"] * dt_c) if m["n_dq"] > 0 else float("nan"),
        "flags_or": int(m["flags_or"]),
        "window": [float(t_ss), float(t_f)],
    }


# ----------------------------------------------------------- Python loop


def _dist_eval(d: np.ndarray, t: float) -> float:
    v = float(d[0])
    for k in range(NCOMP):
        v += float(d[1 + 3 * k]) * math.sin(float(d[2 + 3 * k]) * t + float(d[3 + 3 * k]))
    return v


class _PyPlant:
    def __init__(self, spec: RunSpec) -> None:
        Pv = spec.P
        self.mu, self.mw = float(Pv[P["m_u"]]), float(Pv[P["m_w"]])
        self.Zw, self.Zww = float(Pv[P["Z_w"]]), float(Pv[P["Z_ww"]])
        self.lu, self.lq = float(Pv[P["lambda_u"]]), float(Pv[P["lambda_q"]])
        self.dist_arr = spec.dist
        self.has_dist = Pv[P["has_dist"]] != 0.0
        self.kind = int(Pv[P["seabed_kind"]])
        self.sb = [float(Pv[P[k]]) for k in ("sb_mean", "sb_amp", "sb_k", "sb_phase", "sb_dx")]
        self.sb_arr = spec.seabed

    def dist(self, t: float) -> list[float]:
        if not self.has_dist:
            return [0.0, 0.0, 0.0]
        return [_dist_eval(self.dist_arr[0], t), _dist_eval(self.dist_arr[1], t),
                _dist_eval(self.dist_arr[2], t)]

    def rhs(self, d: list[float], s: list[float], ur: float, qr: float) -> list[float]:
        _, _, w, th, u, q = s
        c = math.cos(th)
        sn = math.sin(th)
        return [
            u * c + w * sn,
            -u * sn + w * c + d[2],
            (self.mu * u * q + self.Zw * w + self.Zww * w * abs(w)) / self.mw,
            q,
            self.lu * (ur - u) + d[0],
            self.lq * (qr - q) + d[1],
        ]

    def rk4(self, h: float, s: list[float], ur: float, qr: float, lo: list[float],
            hi: list[float], f0: float, fh: float) -> list[float]:
        """One RK4 step; the disturbances are interpolated in the control period
        between ``lo`` and ``hi`` at the fractions ``f0``, ``f0 + fh/2``, ``f0 + fh``."""
        d = [lo[i] + f0 * (hi[i] - lo[i]) for i in range(3)]
        k1 = self.rhs(d, s, ur, qr)
        fm = f0 + 0.5 * fh
        d = [lo[i] + fm * (hi[i] - lo[i]) for i in range(3)]
        k2 = self.rhs(d, [s[i] + 0.5 * h * k1[i] for i in range(6)], ur, qr)
        k3 = self.rhs(d, [s[i] + 0.5 * h * k2[i] for i in range(6)], ur, qr)
        f1 = f0 + fh
        d = [lo[i] + f1 * (hi[i] - lo[i]) for i in range(3)]
        k4 = self.rhs(d, [s[i] + h * k3[i] for i in range(6)], ur, qr)
        return [s[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(6)]

    def seabed(self, x: float) -> float:
        mean, amp, k, ph, dx = self.sb
        if self.kind == 1:
            return mean + amp * math.sin(k * x + ph)
        arr = self.sb_arr
        r = x / dx
        n = arr.shape[0]
        if r <= 0.0:
            return float(arr[0])
        if r >= n - 1:
            return float(arr[n - 1])
        i = int(r)
        f = r - i
        return float(arr[i]) + f * (float(arr[i + 1]) - float(arr[i]))


def _acc_init(Mv: list[float], Pv: np.ndarray) -> None:
    for i in range(len(Mv)):
        Mv[i] = 0.0
    Mv[M["alt_min"]] = math.inf
    Mv[M["alt_min_ss"]] = math.inf
    Mv[M["t_contact"]] = -1.0
    Mv[M["z_min"]] = math.inf


def _acc(Mv: list[float], Pv: np.ndarray, t: float, e: float, alt: float, th: float,
         z: float) -> None:
    """Accumulate the metrics at one plant sample (same as ``acc`` in the C core)."""
    dtp = float(Pv[P["dt_plant"]])
    ath = abs(th)
    if t >= Pv[P["t_ss"]] - 1e-9:
        if Mv[M["in_win"]] > 0.0:
            ep = Mv[M["e_prev"]]
            Mv[M["sum_e2"]] += 0.5 * dtp * (ep * ep + e * e)
            Mv[M["sum_e"]] += 0.5 * dtp * (ep + e)
        else:
            Mv[M["in_win"]] = 1.0
            Mv[M["t_win0"]] = t
        Mv[M["e_prev"]] = e
        Mv[M["n_win"]] += 1.0
        if abs(e) > Mv[M["max_e"]]:
            Mv[M["max_e"]] = abs(e)
        if alt < Mv[M["alt_min_ss"]]:
            Mv[M["alt_min_ss"]] = alt
        if ath > Mv[M["th_max_ss"]]:
            Mv[M["th_max_ss"]] = ath
        if t >= Pv[P["t_end"]] - 1e-9 and abs(e) > Mv[M["e_end_max"]]:
            Mv[M["e_end_max"]] = abs(e)
    if alt < Mv[M["alt_min"]]:
        Mv[M["alt_min"]] = alt
    if ath > Mv[M["th_max"]]:
        Mv[M["th_max"]] = ath
    if z < Mv[M["z_min"]]:
        Mv[M["z_min"]] = z
    if alt <= 0.0 and Mv[M["contact"]] == 0.0:
        Mv[M["contact"]] = 1.0
        Mv[M["t_contact"]] = t


def run_python(spec: RunSpec, controller: Any) -> tuple[np.ndarray, np.ndarray]:
    """The loop in Python with any controller object (``init``/``step``; see module doc).

    Returns the metric accumulators and the log (rows x ``LOG_COLUMNS``).

    Raises
    ------
    SimulationError
        For the 6-DOF plant, which only the C core has.
    """
    Pv = spec.P
    if Pv[P["plant"]] != 0.0:
        raise SimulationError("the 6-DOF plant runs on the C back end")
    plant = _PyPlant(spec)
    n_ctrl, n_sub, n_alt = (int(Pv[P[k]]) for k in ("n_ctrl", "n_sub", "n_alt"))
    log_every = int(Pv[P["log_every"]])
    dtp = float(Pv[P["dt_plant"]])
    h_d = float(Pv[P["h_d"]])
    z_abort = float(Pv[P["z_abort"]])
    q_sat = float(Pv[P["q_max"]]) * (1.0 - 1e-12)
    s = [float(Pv[P[k]]) for k in ("x0", "z0", "w0", "th0", "u0", "q0")]
    Mv = [0.0] * len(M_FIELDS)
    _acc_init(Mv, Pv)
    zs0 = plant.seabed(s[0])
    _acc(Mv, Pv, 0.0, zs0 - h_d - s[1], zs0 - s[1], s[3], s[1])
    dhi = plant.dist(0.0)
    fh = 1.0 / float(Pv[P["n_sub"]])
    rows: list[list[float]] = []
    uses_pitch = bool(getattr(controller, "uses_pitch", False))
    alt = math.nan
    n_plant = 0
    u_ref = q_ref = 0.0
    diverged = False
    for k in range(n_ctrl):
        tk = (k * n_sub) * dtp
        dlo = dhi
        dhi = plant.dist(((k + 1) * n_sub) * dtp)
        depth = s[1] + float(spec.noise_depth[k])
        fresh = 1 if k % n_alt == 0 else 0
        if fresh:
            alt = plant.seabed(s[0]) - s[1] + float(spec.alt_add[k // n_alt])
        if uses_pitch:
            controller.set_pitch(s[3])
        if k == 0:
            controller.init(depth, alt)
        out = controller.step(depth, alt, fresh)
        q_last = q_ref
        u_ref, q_ref = float(out[0]), float(out[1])
        flags = int(out[2]) if len(out) > 2 else 0
        if k > 0 and tk >= Pv[P["t_ss"]] - 1e-9:
            Mv[M["sum_dq"]] += abs(q_ref - q_last)
            Mv[M["n_dq"]] += 1.0
        Mv[M["flags_or"]] = float(int(Mv[M["flags_or"]]) | flags)
        if abs(q_ref) >= q_sat:
            Mv[M["n_qsat"]] += 1.0
        if log_every and k % log_every == 0:
            zs = plant.seabed(s[0])
            est = controller.seabed_estimate() if hasattr(controller, "seabed_estimate") \
                else math.nan
            rows.append([tk, s[0], s[1], s[2], s[3], s[4], s[5], u_ref, q_ref, zs,
                         zs - h_d - s[1], depth, alt if fresh else math.nan, float(flags),
                         float(est)])
        for j in range(n_sub):
            s = plant.rk4(dtp, s, u_ref, q_ref, dlo, dhi, j * fh, fh)
            n_plant += 1
            t = n_plant * dtp
            if not all(math.isfinite(v) for v in s) or abs(s[1]) > z_abort:
                diverged = True
                break
            zs = plant.seabed(s[0])
            _acc(Mv, Pv, t, zs - h_d - s[1], zs - s[1], s[3], s[1])
        if diverged:
            Mv[M["diverged"]] = 1.0
            break
    Mv[M["t_reached"]] = n_plant * dtp
    Mv[M["x_final"]] = s[0]
    Mv[M["n_steps"]] = float(n_plant)
    log = np.array(rows, dtype=float).reshape(-1, len(LOG_COLUMNS))
    return np.array(Mv), log


# ---------------------------------------------------------------- C core

_C_TEMPLATE = r"""
/* bottomfollow closed-loop simulation core (generated by designer/simulate.py).
   Plant RK4 at dt_plant, controller at dt_control (ZOH), altimeter every
   n_alt control steps. Mirrors run_python() operation by operation. */
#include <math.h>
#include <stddef.h>
#include <string.h>
#if BF_HAVE_REGULATOR
#include "bf_controller.h"
#endif

@DEFINES@

#define NCOMP 3
#define DSTRIDE (1 + 3 * NCOMP)

typedef struct {
    double mu, mw, Zw, Zww, lu, lq;
    const double *dist;
    int has_dist;
} plant_t;

typedef struct {
    int kind;
    double mean, amp, k, phase, dx;
    const double *d;
    long n;
} seabed_t;

static double dist_eval(const double *d, double t)
{
    double v = d[0];
    int k;
    for (k = 0; k < NCOMP; ++k)
        v += d[1 + 3 * k] * sin(d[2 + 3 * k] * t + d[3 + 3 * k]);
    return v;
}

/* Disturbances b_u, b_q, w_c at time t (zero when the run has none). */
static void dist_all(const plant_t *p, double t, double *d)
{
    if (p->has_dist) {
        d[0] = dist_eval(p->dist, t);
        d[1] = dist_eval(p->dist + DSTRIDE, t);
        d[2] = dist_eval(p->dist + 2 * DSTRIDE, t);
    } else {
        d[0] = 0.0; d[1] = 0.0; d[2] = 0.0;
    }
}

/* Disturbances at t inside the control period [tk, tk + dtc]: evaluated
   exactly at both ends of the period (lo, hi) and interpolated linearly in
   between (relative error below (omega dtc)^2 / 8 = 1.3e-5 at 1 rad/s). */
static void dist_at(const double *lo, const double *hi, double f, double *d)
{
    int i;
    for (i = 0; i < 3; ++i) d[i] = lo[i] + f * (hi[i] - lo[i]);
}

static void rhs(const plant_t *p, const double *d, const double *s, double ur, double qr,
                double *ds)
{
    double w = s[2], th = s[3], u = s[4], q = s[5];
    double c = cos(th), sn = sin(th);
    ds[0] = u * c + w * sn;
    ds[1] = -u * sn + w * c + d[2];
    ds[2] = (p->mu * u * q + p->Zw * w + p->Zww * w * fabs(w)) / p->mw;
    ds[3] = q;
    ds[4] = p->lu * (ur - u) + d[0];
    ds[5] = p->lq * (qr - q) + d[1];
}

/* One RK4 step from t to t + h; f0 = (t - tk) / dtc, fh = h / dtc. */
static void rk4(const plant_t *p, double h, double *s, double ur, double qr,
                const double *lo, const double *hi, double f0, double fh)
{
    double k1[6], k2[6], k3[6], k4[6], tmp[6], d[3];
    int i;
    dist_at(lo, hi, f0, d);
    rhs(p, d, s, ur, qr, k1);
    dist_at(lo, hi, f0 + 0.5 * fh, d);
    for (i = 0; i < 6; ++i) tmp[i] = s[i] + 0.5 * h * k1[i];
    rhs(p, d, tmp, ur, qr, k2);
    for (i = 0; i < 6; ++i) tmp[i] = s[i] + 0.5 * h * k2[i];
    rhs(p, d, tmp, ur, qr, k3);
    dist_at(lo, hi, f0 + fh, d);
    for (i = 0; i < 6; ++i) tmp[i] = s[i] + h * k3[i];
    rhs(p, d, tmp, ur, qr, k4);
    for (i = 0; i < 6; ++i)
        s[i] = s[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

static double seabed_depth(const seabed_t *sb, double x)
{
    double r, f;
    long i;
    if (sb->kind == 1) return sb->mean + sb->amp * sin(sb->k * x + sb->phase);
    r = x / sb->dx;
    if (r <= 0.0) return sb->d[0];
    if (r >= (double)(sb->n - 1)) return sb->d[sb->n - 1];
    i = (long)r;
    f = r - (double)i;
    return sb->d[i] + f * (sb->d[i + 1] - sb->d[i]);
}

static double sat(double v, double lim)
{
    return v > lim ? lim : (v < -lim ? -lim : v);
}

static int alt_valid(double a, double amax)
{
    return isfinite(a) && a > 0.0 && a <= amax;
}

/* ------------------------------------------------------------ simple */
enum { S_V, S_HD, S_MU, S_MW, S_ZW, S_ZWW, S_K0, S_K1, S_K2, S_L0, S_L1, S_L2,
       S_DT, S_UMAX, S_QMAX, S_THMAX, S_AMAX, S_NEWTON, S_KENV, S_THEST };

typedef struct { double eta[3], zs, q_prev; } simple_t;

static double det3(double a[3][3])
{
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
         - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
         + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

static void solve3(double a[3][3], const double *b, double *x)
{
    double det = det3(a), m[3][3];
    int i, r, c;
    for (i = 0; i < 3; ++i) {
        for (r = 0; r < 3; ++r)
            for (c = 0; c < 3; ++c) m[r][c] = (c == i) ? b[r] : a[r][c];
        x[i] = det3(m) / det;
    }
}

static void simple_init(simple_t *c, const double *p, double depth, double alt)
{
    c->eta[0] = depth + p[S_HD];
    c->eta[1] = 0.0;
    c->eta[2] = 0.0;
    c->zs = alt_valid(alt, p[S_AMAX]) ? depth + alt : depth + p[S_HD];
    c->q_prev = 0.0;
}

static int simple_step(simple_t *c, const double *p, double depth, double alt, int fresh,
                       double *u_out, double *q_out)
{
    int flags = 0, it, i, j, nn = (int)p[S_NEWTON];
    double zc = depth + p[S_HD], dt = p[S_DT];
    double l[3], prev[3], eta[3], f[3], J[3][3], G[3], Mm[3][3], x[3];
    double V = p[S_V], mu = p[S_MU], mw = p[S_MW], Zw = p[S_ZW], Zww = p[S_ZWW];
    double qr, q, qs, hi, lo, th, ur, u;
    l[0] = p[S_L0]; l[1] = p[S_L1]; l[2] = p[S_L2];
    if (fresh) {
        if (alt_valid(alt, p[S_AMAX])) c->zs = depth + alt;
        else flags |= 4;
    }
    for (i = 0; i < 3; ++i) { prev[i] = c->eta[i]; eta[i] = prev[i]; }
    for (it = 0; it < nn; ++it) {
        double w = eta[1], th_ = eta[2], q0 = c->q_prev;
        double cc = cos(th_), s = sin(th_), sec = 1.0 / cc, tn = s * sec, innov;
        f[0] = -V * tn + w * sec;
        f[1] = (Zw * w + Zww * w * fabs(w) + mu * (V * sec - w * tn) * q0) / mw;
        f[2] = q0;
        J[0][0] = 0.0; J[0][1] = sec; J[0][2] = -V * sec * sec + w * sec * tn;
        J[1][0] = 0.0; J[1][1] = (Zw + 2.0 * Zww * fabs(w) - mu * tn * q0) / mw;
        J[1][2] = mu * q0 * (V * sec * tn - w * sec * sec) / mw;
        J[2][0] = 0.0; J[2][1] = 0.0; J[2][2] = 0.0;
        innov = zc - eta[0];
        for (i = 0; i < 3; ++i) G[i] = eta[i] - prev[i] - dt * (f[i] - l[i] * innov);
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j) Mm[i][j] = (i == j ? 1.0 : 0.0) - dt * J[i][j];
        for (i = 0; i < 3; ++i) Mm[i][0] = Mm[i][0] - dt * l[i];
        solve3(Mm, G, x);
        for (i = 0; i < 3; ++i) eta[i] = eta[i] - x[i];
        eta[2] = sat(eta[2], p[S_THEST]);
    }
    for (i = 0; i < 3; ++i) c->eta[i] = eta[i];
    qr = p[S_K0] * (eta[0] - c->zs) + p[S_K1] * eta[1] + p[S_K2] * eta[2];
    hi = p[S_KENV] * (p[S_THMAX] - eta[2]);
    lo = p[S_KENV] * (-p[S_THMAX] - eta[2]);
    q = qr;
    if (q > hi) { q = hi; flags |= 16; }
    else if (q < lo) { q = lo; flags |= 16; }
    qs = sat(q, p[S_QMAX]);
    if (qs != q) flags |= 2;
    q = qs;
    th = eta[2];
    ur = (V - eta[1] * sin(th)) / cos(th);
    u = sat(ur, p[S_UMAX]);
    if (u != ur) flags |= 1;
    c->q_prev = q;
    *u_out = u;
    *q_out = q;
    return flags;
}

/* --------------------------------------------------------------- pid */
enum { D_V, D_HD, D_DT, D_TAUS, D_TAUZ, D_KP, D_KI, D_KD, D_TAUD, D_KTH, D_THMAX, D_QMAX,
       D_UMAX, D_AMAX, D_IMAX, D_GATE };

typedef struct { double theta, zs, zf, integ, e_prev, de, since; int glitches; } pid_t_;

static void pid_init(pid_t_ *c, const double *p, double depth, double alt)
{
    c->zs = alt_valid(alt, p[D_AMAX]) ? depth + alt : depth + p[D_HD];
    c->zf = depth;
    c->integ = 0.0;
    c->e_prev = depth - (c->zs - p[D_HD]);
    c->de = 0.0;
    c->glitches = 0;
    c->since = 0.0;
}

static int pid_step(pid_t_ *c, const double *p, double depth, double alt, int fresh,
                    double *u_out, double *q_out)
{
    int flags = 0;
    double dt = p[D_DT], e, b, th_max, unsat, th_c, qr, q;
    c->since += dt;
    if (fresh) {
        if (alt_valid(alt, p[D_AMAX])) {
            double zs = depth + alt;
            if (fabs(zs - c->zs) > p[D_GATE] && c->glitches < 3) {
                c->glitches += 1;
                flags |= 32;
            } else {
                double a = c->since / (p[D_TAUS] + c->since);
                c->glitches = 0;
                c->zs += a * (zs - c->zs);
                c->since = 0.0;
            }
        } else {
            flags |= 4;
        }
    }
    c->zf += dt / (p[D_TAUZ] + dt) * (depth - c->zf);
    e = c->zf - (c->zs - p[D_HD]);
    b = dt / (p[D_TAUD] + dt);
    c->de += b * ((e - c->e_prev) / dt - c->de);
    c->e_prev = e;
    th_max = p[D_THMAX];
    unsat = p[D_KP] * e + c->integ + p[D_KD] * c->de;
    if (!((unsat >= th_max && e > 0.0) || (unsat <= -th_max && e < 0.0)))
        c->integ = sat(c->integ + p[D_KI] * e * dt, p[D_IMAX]);
    th_c = sat(p[D_KP] * e + c->integ + p[D_KD] * c->de, th_max);
    qr = p[D_KTH] * (th_c - c->theta);
    q = sat(qr, p[D_QMAX]);
    if (q != qr) flags |= 2;
    *u_out = sat(p[D_V], p[D_UMAX]);
    *q_out = q;
    return flags;
}

/* ----------------------------------------------------------- metrics */
static void acc(double *M, const double *P, double t, double e, double alt, double th,
                double z)
{
    double dtp = P[P_dt_plant], ath = fabs(th);
    if (t >= P[P_t_ss] - 1e-9) {
        if (M[M_in_win] > 0.0) {
            double ep = M[M_e_prev];
            M[M_sum_e2] += 0.5 * dtp * (ep * ep + e * e);
            M[M_sum_e] += 0.5 * dtp * (ep + e);
        } else {
            M[M_in_win] = 1.0;
            M[M_t_win0] = t;
        }
        M[M_e_prev] = e;
        M[M_n_win] += 1.0;
        if (fabs(e) > M[M_max_e]) M[M_max_e] = fabs(e);
        if (alt < M[M_alt_min_ss]) M[M_alt_min_ss] = alt;
        if (ath > M[M_th_max_ss]) M[M_th_max_ss] = ath;
        if (t >= P[P_t_end] - 1e-9 && fabs(e) > M[M_e_end_max]) M[M_e_end_max] = fabs(e);
    }
    if (alt < M[M_alt_min]) M[M_alt_min] = alt;
    if (ath > M[M_th_max]) M[M_th_max] = ath;
    if (z < M[M_z_min]) M[M_z_min] = z;
    if (alt <= 0.0 && M[M_contact] == 0.0) {
        M[M_contact] = 1.0;
        M[M_t_contact] = t;
    }
}

/* ----------------------------------------------------- 6-DOF plant
   designer/sixdof.py: state [x y z phi theta psi u v w p q r delta_s delta_r T],
   inner loops (pitch rate -> stern planes, surge -> thrust, heading -> rudder)
   evaluated inside the right-hand side (plant rate). sp = P + P_sd_M00. */
#define NS6 15
#define SDM(i, j) sp[SD_M00 + 6 * (i) + (j)]
#define SDMI(i, j) sp[SD_Mi00 + 6 * (i) + (j)]

static double sat2(double v, double lo, double hi)
{
    return v > hi ? hi : (v < lo ? lo : v);
}

static void ap6(const double *sp, const double *s, double ur, double qr, double *cmd)
{
    double phi = s[3], th = s[4], psi = s[5], u = s[6], q = s[10], r = s[11];
    double us = fabs(u) > sp[SD_u_sched_min] ? fabs(u) : sp[SD_u_sched_min];
    double dyn = 0.5 * sp[SD_rho] * us * us, g5, mreq, mdel, epsi, nreq, ndel, drag, tc;
    double wp = sp[SD_w_psi], zp = sp[SD_z_psi];
    g5 = (sp[SD_zg] * sp[SD_W] - sp[SD_zb] * sp[SD_B]) * sin(th)
       + (sp[SD_xg] * sp[SD_W] - sp[SD_xb] * sp[SD_B]) * cos(th) * cos(phi);
    mreq = SDM(4, 4) * sp[SD_lam_q] * (qr - q) + sp[SD_D55] * q + g5;
    mdel = sp[SD_xs] * dyn * sp[SD_As] * sp[SD_CLs];
    cmd[0] = sat(mreq / mdel, sp[SD_delta_max]);
    epsi = remainder(psi, 6.283185307179586);
    nreq = SDM(5, 5) * (-wp * wp * epsi - 2.0 * zp * wp * r) + sp[SD_D66] * r;
    ndel = -sp[SD_xr] * dyn * sp[SD_Ar] * sp[SD_CLr];
    cmd[1] = sat(nreq / ndel, sp[SD_delta_max]);
    drag = sp[SD_D11] * exp(-3.0 * fabs(u)) * u + sp[SD_X_drag] * fabs(u) * u;
    tc = (SDM(0, 0) * sp[SD_lam_s] * (ur - u) + drag) / (1.0 - sp[SD_t_prop]);
    cmd[2] = sat2(tc, sp[SD_T_min], sp[SD_T_max]);
}

static void cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* d = (b_u, b_q, w_c). */
static void rhs6(const double *sp, const double *d, const double *s, double ur, double qr,
                 double *ds)
{
    double phi = s[3], th = s[4], psi = s[5];
    double u = s[6], v = s[7], w = s[8], p = s[9], q = s[10], r = s[11];
    double dls = s[12], dlr = s[13], thr = s[14];
    double cph = cos(phi), sph = sin(phi), cth = cos(th), sth = sin(th);
    double cps = cos(psi), sps = sin(psi);
    double a1[3], a2[3], c1[3], c2[3], c3[3], f[6], cmd[3];
    double Ur, ex, L, T, cd, dx, yh = 0.0, nh = 0.0, W, B, xg, yg, zg, xb, yb, zb;
    double ks, kr, zs, yr, rho = sp[SD_rho];
    int i, j;
    /* kinematics */
    ds[0] = cps * cth * u + (-sps * cph + cps * sth * sph) * v
          + (sps * sph + cps * cph * sth) * w;
    ds[1] = sps * cth * u + (cps * cph + sph * sth * sps) * v
          + (-cps * sph + sth * sps * cph) * w;
    ds[2] = -sth * u + cth * sph * v + cth * cph * w + d[2];
    ds[3] = p + sph * sth / cth * q + cph * sth / cth * r;
    ds[4] = cph * q - sph * r;
    ds[5] = sph / cth * q + cph / cth * r;
    /* Coriolis: C(nu) nu = [nu2 x a1; nu1 x a1 + nu2 x a2], a = sym(M) nu */
    for (i = 0; i < 3; ++i) {
        a1[i] = 0.0; a2[i] = 0.0;
        for (j = 0; j < 6; ++j) {
            a1[i] += 0.5 * (SDM(i, j) + SDM(j, i)) * s[6 + j];
            a2[i] += 0.5 * (SDM(3 + i, j) + SDM(j, 3 + i)) * s[6 + j];
        }
    }
    cross3(s + 9, a1, c1);
    cross3(s + 6, a1, c2);
    cross3(s + 9, a2, c3);
    /* cross-flow drag (Fossen crossFlowDrag, 20 midpoint strips) */
    L = sp[SD_cf_L]; T = sp[SD_cf_T]; cd = sp[SD_cf_Cd]; dx = L / 20.0;
    for (i = 0; i < 20; ++i) {
        double xl = -0.5 * L + 0.5 * dx + (double)i * dx, vr = v + xl * r;
        double ucf = fabs(vr) * vr;
        yh -= 0.5 * rho * T * cd * ucf * dx;
        nh -= 0.5 * rho * T * cd * xl * ucf * dx;
    }
    W = sp[SD_W]; B = sp[SD_B]; xg = sp[SD_xg]; yg = sp[SD_yg]; zg = sp[SD_zg];
    xb = sp[SD_xb]; yb = sp[SD_yb]; zb = sp[SD_zb];
    Ur = sqrt(u * u + v * v + w * w);
    ex = exp(-3.0 * Ur);
    ks = 0.5 * rho * (u * u + w * w) * sp[SD_As] * sp[SD_CLs];
    kr = 0.5 * rho * (u * u + v * v) * sp[SD_Ar] * sp[SD_CLr];
    zs = -ks * dls;
    yr = -kr * dlr;
    /* f = tau - C nu - d - g */
    f[0] = (1.0 - sp[SD_t_prop]) * thr - kr * dlr * dlr - ks * dls * dls
         - c1[0] - (sp[SD_D11] * ex * u + sp[SD_X_drag] * Ur * u) - (W - B) * sth;
    f[1] = yr + yh - c1[1] - sp[SD_D22] * ex * v + (W - B) * cth * sph;
    f[2] = sp[SD_fin_heave] * zs - c1[2] - (-sp[SD_Z_w] * w - sp[SD_Z_ww] * w * fabs(w))
         + (W - B) * cth * cph;
    f[3] = sp[SD_k_Q] * thr - (c2[0] + c3[0]) - sp[SD_D44] * p
         - (-(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph);
    f[4] = -sp[SD_xs] * zs - (c2[1] + c3[1]) - sp[SD_D55] * q
         - ((zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph);
    f[5] = sp[SD_xr] * yr + nh - (c2[2] + c3[2]) - sp[SD_D66] * r
         - (-(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth);
    for (i = 0; i < 6; ++i) {
        double acc_ = 0.0;
        for (j = 0; j < 6; ++j) acc_ += SDMI(i, j) * f[j];
        ds[6 + i] = acc_;
    }
    ds[6] += d[0];
    ds[10] += d[1];
    ap6(sp, s, ur, qr, cmd);
    ds[12] = (cmd[0] - dls) / sp[SD_T_delta];
    ds[13] = (cmd[1] - dlr) / sp[SD_T_delta];
    ds[14] = (cmd[2] - thr) / sp[SD_T_n];
}

static void rk4_6(const double *sp, double h, double *s, double ur, double qr,
                  const double *lo, const double *hi, double f0, double fh)
{
    double k1[NS6], k2[NS6], k3[NS6], k4[NS6], tmp[NS6], d[3];
    int i;
    dist_at(lo, hi, f0, d);
    rhs6(sp, d, s, ur, qr, k1);
    dist_at(lo, hi, f0 + 0.5 * fh, d);
    for (i = 0; i < NS6; ++i) tmp[i] = s[i] + 0.5 * h * k1[i];
    rhs6(sp, d, tmp, ur, qr, k2);
    for (i = 0; i < NS6; ++i) tmp[i] = s[i] + 0.5 * h * k2[i];
    rhs6(sp, d, tmp, ur, qr, k3);
    dist_at(lo, hi, f0 + fh, d);
    for (i = 0; i < NS6; ++i) tmp[i] = s[i] + h * k3[i];
    rhs6(sp, d, tmp, ur, qr, k4);
    for (i = 0; i < NS6; ++i)
        s[i] = s[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* The 6-DOF initial state: wings level, psi = 0, actuators at their commands. */
static void init6(const double *sp, const double *P, double *s6)
{
    double cmd[3];
    int i;
    for (i = 0; i < NS6; ++i) s6[i] = 0.0;
    s6[0] = P[P_x0]; s6[2] = P[P_z0]; s6[4] = P[P_th0]; s6[6] = P[P_u0];
    s6[8] = P[P_w0]; s6[10] = P[P_q0];
    ap6(sp, s6, P[P_u0], P[P_q0], cmd);
    s6[12] = cmd[0]; s6[13] = cmd[1]; s6[14] = cmd[2];
}

/* Vertical-plane view [x, z, w, theta, u, q] of the 6-DOF state (log, metrics). */
static int view6(const double *s6, double *s)
{
    int i, ok = 1;
    s[0] = s6[0]; s[1] = s6[2]; s[2] = s6[8]; s[3] = s6[4]; s[4] = s6[6]; s[5] = s6[10];
    for (i = 0; i < NS6; ++i) ok = ok && isfinite(s6[i]);
    return ok;
}

/* Test hook: ds = rhs of the 6-DOF plant (sp: the packed vector of sixdof.pack). */
void sim_sixdof_rhs(const double *sp, const double *s, double ur, double qr, const double *d,
                    double *ds)
{
    rhs6(sp, d, s, ur, qr, ds);
}

int sim_abi_version(void) { return @ABI@; }
int sim_has_regulator(void) { return BF_HAVE_REGULATOR; }

/* Run one simulation. Returns 0, or -1 for an unknown controller kind. */
int sim_run(const double *P, const double *dist, const double *sbarr, long sb_n,
            const double *noise_depth, const double *alt_add, const double *cp,
            double *M, double *log, long log_rows)
{
    plant_t pl;
    seabed_t sb;
    long n_ctrl = (long)P[P_n_ctrl], n_sub = (long)P[P_n_sub], n_alt = (long)P[P_n_alt];
    long log_every = (long)P[P_log_every], k, j, n_plant = 0, row = 0;
    double dtp = P[P_dt_plant], h_d = P[P_h_d], z_abort = P[P_z_abort];
    double q_sat = P[P_q_max] * (1.0 - 1e-12);
    double s[6], alt = NAN, u_ref = 0.0, q_ref = 0.0, zs, dlo[3], dhi[3];
    double fh = 1.0 / (double)P[P_n_sub];
    int kind = (int)P[P_ctrl], diverged = 0, i;
    int plant6 = P[P_plant] != 0.0;
    const double *sp = P + P_sd_M00;
    double s6[NS6];
    simple_t cs;
    pid_t_ cpid;
#if BF_HAVE_REGULATOR
    bf_controller creg;
#endif
    pl.mu = P[P_m_u]; pl.mw = P[P_m_w]; pl.Zw = P[P_Z_w]; pl.Zww = P[P_Z_ww];
    pl.lu = P[P_lambda_u]; pl.lq = P[P_lambda_q]; pl.dist = dist;
    pl.has_dist = P[P_has_dist] != 0.0;
    sb.kind = (int)P[P_seabed_kind]; sb.mean = P[P_sb_mean]; sb.amp = P[P_sb_amp];
    sb.k = P[P_sb_k]; sb.phase = P[P_sb_phase]; sb.dx = P[P_sb_dx]; sb.d = sbarr; sb.n = sb_n;
    s[0] = P[P_x0]; s[1] = P[P_z0]; s[2] = P[P_w0]; s[3] = P[P_th0]; s[4] = P[P_u0];
    s[5] = P[P_q0];
    if (plant6) {
        init6(sp, P, s6);
        (void)view6(s6, s);
    }
    memset(&cs, 0, sizeof cs);
    memset(&cpid, 0, sizeof cpid);
#if BF_HAVE_REGULATOR
    memset(&creg, 0, sizeof creg);
#endif
    if (kind < 0 || kind > 2) return -1;
#if !BF_HAVE_REGULATOR
    if (kind == 0) return -1;
#endif
    for (i = 0; i < M_COUNT; ++i) M[i] = 0.0;
    M[M_alt_min] = INFINITY; M[M_alt_min_ss] = INFINITY; M[M_t_contact] = -1.0;
    M[M_z_min] = INFINITY;
    zs = seabed_depth(&sb, s[0]);
    acc(M, P, 0.0, zs - h_d - s[1], zs - s[1], s[3], s[1]);
    dist_all(&pl, 0.0, dhi);
    for (k = 0; k < n_ctrl; ++k) {
        double tk = (double)(k * n_sub) * dtp;
        double depth = s[1] + noise_depth[k];
        int fresh = (k % n_alt) == 0, flags = 0;
        double q_last = q_ref;
        for (i = 0; i < 3; ++i) dlo[i] = dhi[i];
        dist_all(&pl, (double)((k + 1) * n_sub) * dtp, dhi);
        if (fresh) alt = seabed_depth(&sb, s[0]) - s[1] + alt_add[k / n_alt];
        cpid.theta = s[3];
        if (kind == 1) {
            if (k == 0) simple_init(&cs, cp, depth, alt);
            flags = simple_step(&cs, cp, depth, alt, fresh, &u_ref, &q_ref);
        } else if (kind == 2) {
            if (k == 0) pid_init(&cpid, cp, depth, alt);
            flags = pid_step(&cpid, cp, depth, alt, fresh, &u_ref, &q_ref);
        }
#if BF_HAVE_REGULATOR
        else {
            bf_real ur_ = 0, qr_ = 0;
            if (k == 0) bf_init(&creg, (bf_real)depth, (bf_real)alt);
#if BF_STEP_RETURNS_INT
            flags = bf_step(&creg, (bf_real)depth, (bf_real)alt, fresh, &ur_, &qr_);
#else
            bf_step(&creg, (bf_real)depth, (bf_real)alt, fresh, &ur_, &qr_);
#endif
            u_ref = (double)ur_;
            q_ref = (double)qr_;
        }
#endif
        if (k > 0 && tk >= P[P_t_ss] - 1e-9) {
            M[M_sum_dq] += fabs(q_ref - q_last);
            M[M_n_dq] += 1.0;
        }
        M[M_flags_or] = (double)((long)M[M_flags_or] | (long)flags);
        if (fabs(q_ref) >= q_sat) M[M_n_qsat] += 1.0;
        if (log_every > 0 && k % log_every == 0 && row < log_rows) {
            double *r = log + row * @NCOL@;
            zs = seabed_depth(&sb, s[0]);
            r[0] = tk; for (i = 0; i < 6; ++i) r[1 + i] = s[i];
            r[7] = u_ref; r[8] = q_ref; r[9] = zs; r[10] = zs - h_d - s[1];
            r[11] = depth; r[12] = fresh ? alt : NAN; r[13] = (double)flags;
            r[14] = kind == 1 ? cs.zs : (kind == 2 ? cpid.zs : NAN);
#if BF_HAVE_REGULATOR
            if (kind == 0) r[14] = (double)bf_seabed_estimate(&creg);
#endif
            ++row;
        }
        for (j = 0; j < n_sub; ++j) {
            double t;
            int ok6 = 1;
            if (plant6) {
                rk4_6(sp, dtp, s6, u_ref, q_ref, dlo, dhi, (double)j * fh, fh);
                ok6 = view6(s6, s);
            } else {
                rk4(&pl, dtp, s, u_ref, q_ref, dlo, dhi, (double)j * fh, fh);
            }
            ++n_plant;
            t = (double)n_plant * dtp;
            if (!ok6 || !(isfinite(s[0]) && isfinite(s[1]) && isfinite(s[2]) && isfinite(s[3])
                  && isfinite(s[4]) && isfinite(s[5])) || fabs(s[1]) > z_abort) {
                diverged = 1;
                break;
            }
            zs = seabed_depth(&sb, s[0]);
            acc(M, P, t, zs - h_d - s[1], zs - s[1], s[3], s[1]);
        }
        if (diverged) { M[M_diverged] = 1.0; break; }
    }
    M[M_t_reached] = (double)n_plant * dtp;
    M[M_x_final] = s[0];
    M[M_n_steps] = (double)n_plant;
    return (int)row;
}
"""

_ABI = 8


def core_source() -> str:
    """The C source of the simulation core (index macros generated from the Python layout)."""
    lines = [f"#define P_{name} {i}" for i, name in enumerate(P_FIELDS)]
    lines += [f"#define M_{name} {i}" for i, name in enumerate(M_FIELDS)]
    lines += [f"#define SD_{name} {i}" for i, name in enumerate(SD_FIELDS)]
    lines.append(f"#define M_COUNT {len(M_FIELDS)}")
    lines.append("#ifndef BF_HAVE_REGULATOR\n#define BF_HAVE_REGULATOR 0\n#endif")
    lines.append("#ifndef BF_STEP_RETURNS_INT\n#define BF_STEP_RETURNS_INT 1\n#endif")
    return (_C_TEMPLATE.replace("@DEFINES@", "\n".join(lines))
            .replace("@ABI@", str(_ABI)).replace("@NCOL@", str(len(LOG_COLUMNS))))


def cache_dir() -> Path:
    """Where compiled cores are cached: ``$BOTTOMFOLLOW_CACHE``, else
    ``$XDG_CACHE_HOME/bottomfollow/sim`` (``~/.cache``), else the temp dir."""
    env = os.environ.get("BOTTOMFOLLOW_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    p = Path(base) / "bottomfollow" / "sim"
    try:
        p.mkdir(parents=True, exist_ok=True)
        if os.access(p, os.W_OK):
            return p
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / f"bottomfollow-sim-{os.getuid()}"


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise SimulationError("no C compiler found (set CC, or use --backend python)")
    return cc


CFLAGS = ("-O2", "-std=c99", "-shared", "-fPIC")


def build_core(regulator_files: dict[str, str] | None = None) -> Path:
    """Compile (or reuse from the cache) the core, optionally with ``bf_controller.c/.h``.

    The cache key is the SHA-256 of the core source, the controller sources
    and the flags; the library is written under a temporary name and renamed
    into place, so concurrent builds are safe.
    """
    src = core_source()
    defs: list[str] = []
    if regulator_files is not None:
        header = regulator_files["bf_controller.h"]
        returns_int = re.search(r"\bint\s+bf_step\s*\(", header) is not None
        defs = ["-DBF_HAVE_REGULATOR=1", f"-DBF_STEP_RETURNS_INT={int(returns_int)}"]
    key = hashlib.sha256()
    key.update(src.encode())
    for name in sorted(regulator_files or {}):
        key.update(name.encode())
        key.update((regulator_files or {})[name].encode())
    key.update(" ".join(CFLAGS + tuple(defs)).encode())
    key.update(sys.platform.encode())
    digest = key.hexdigest()[:20]
    out_dir = cache_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / f"bf_sim_{digest}.so"
    if lib.exists():
        return lib
    cc = _compiler()
    with tempfile.TemporaryDirectory(prefix="bf_sim_build_", dir=out_dir) as tmp:
        t = Path(tmp)
        (t / "sim_core.c").write_text(src, encoding="utf-8")
        sources = [str(t / "sim_core.c")]
        for name, text in (regulator_files or {}).items():
            (t / name).write_text(text, encoding="utf-8")
            if name.endswith(".c"):
                sources.append(str(t / name))
        tmp_lib = t / "lib.so"
        cmd = [cc, *CFLAGS, *defs, "-I", str(t), "-o", str(tmp_lib), *sources, "-lm"]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise SimulationError(f"C compiler failed to run: {exc}") from None
        if res.returncode != 0:
            msg = (res.stderr or res.stdout).strip().splitlines()
            raise SimulationError("compiling the simulation core failed: "
                                  + (" | ".join(msg[:5]) if msg else "unknown error"))
        os.replace(tmp_lib, lib)
    return lib


_LIBS: dict[str, Any] = {}


def _load(lib_path: str | Path) -> Any:
    key = str(lib_path)
    if key not in _LIBS:
        lib = ctypes.CDLL(key)
        dp = ctypes.POINTER(ctypes.c_double)
        lib.sim_run.argtypes = [dp, dp, dp, ctypes.c_long, dp, dp, dp, dp, dp, ctypes.c_long]
        lib.sim_run.restype = ctypes.c_int
        lib.sim_abi_version.restype = ctypes.c_int
        lib.sim_has_regulator.restype = ctypes.c_int
        if lib.sim_abi_version() != _ABI:
            raise SimulationError(f"{key}: stale simulation core (ABI mismatch)")
        _LIBS[key] = lib
    return _LIBS[key]


def _ptr(a: np.ndarray) -> Any:
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def sixdof_rhs_c(lib_path: str | Path, sp: np.ndarray, s: np.ndarray, u_ref: float,
                 q_ref: float, d: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """The C core's 6-DOF right-hand side (``sim_sixdof_rhs``), for tests against
    :func:`designer.sixdof.rhs`; ``sp`` from :func:`designer.sixdof.pack`."""
    lib = _load(lib_path)
    fn = lib.sim_sixdof_rhs
    dp = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [dp, dp, ctypes.c_double, ctypes.c_double, dp, dp]
    fn.restype = None
    arrs = [np.ascontiguousarray(a, dtype=float) for a in (sp, s, d)]
    out = np.zeros(15)
    fn(_ptr(arrs[0]), _ptr(arrs[1]), ctypes.c_double(u_ref), ctypes.c_double(q_ref),
       _ptr(arrs[2]), _ptr(out))
    return out


def run_c(spec: RunSpec, lib_path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Run ``spec`` in the compiled core; returns the accumulators and the log."""
    lib = _load(lib_path)
    Pv = spec.P
    n_ctrl = int(Pv[P["n_ctrl"]])
    log_every = int(Pv[P["log_every"]])
    rows = (n_ctrl + log_every - 1) // log_every if log_every > 0 else 0
    log = np.zeros((max(rows, 1), len(LOG_COLUMNS)))
    Mv = np.zeros(len(M_FIELDS))
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (Pv, spec.dist, spec.seabed, spec.noise_depth, spec.alt_add, spec.ctrl_params)]
    if spec.ctrl_params.size == 0:
        arrays[5] = np.zeros(1)
    got = lib.sim_run(_ptr(arrays[0]), _ptr(arrays[1]), _ptr(arrays[2]),
                      ctypes.c_long(arrays[2].shape[0]), _ptr(arrays[3]), _ptr(arrays[4]),
                      _ptr(arrays[5]), _ptr(Mv), _ptr(log), ctypes.c_long(rows))
    if got < 0:
        raise SimulationError(f"simulation core cannot run controller {spec.controller!r}")
    return Mv, log[:got]


# -------------------------------------------------------- controllers


@dataclass
class ControllerSetup:
    """A controller ready for either back end.

    ``params`` is the flat C parameter vector (empty for the regulator, whose
    parameters are compiled into ``bf_controller.c``); ``factory`` makes a fresh
    Python controller object; ``regulator_files`` holds the generated C sources.
    """

    name: str
    params: np.ndarray
    factory: Callable[[], Any]
    regulator_files: dict[str, str] | None = None


def _gains(cfg: Config, design: Any) -> tuple[np.ndarray, np.ndarray]:
    if design is not None:
        return np.asarray(design.gains.K), np.asarray(design.gains.L1)
    from designer.gains import design_gains
    from designer.model import build_model

    g = design_gains(cfg, build_model(cfg))
    return np.asarray(g.K), np.asarray(g.L1)


def regulator_sources(design: Any) -> dict[str, str]:
    """``bf_controller.h/.c`` generated for ``design`` by :mod:`codegen.render`.

    Raises
    ------
    SimulationError
        If the code generator is not available.
    """
    try:
        render = importlib.import_module("codegen.render")
    except ModuleNotFoundError as exc:
        raise SimulationError("the C regulator needs codegen.render (not available): "
                              f"{exc}") from None
    if hasattr(render, "write_controller"):
        with tempfile.TemporaryDirectory(prefix="bf_ctrl_") as tmp:
            render.write_controller(design, tmp)
            return {n: (Path(tmp) / n).read_text(encoding="utf-8")
                    for n in ("bf_controller.h", "bf_controller.c")}
    if hasattr(render, "render_controller"):
        files = dict(render.render_controller(design))
        return {n: str(files[n]) for n in ("bf_controller.h", "bf_controller.c")}
    raise SimulationError("codegen.render has neither write_controller nor render_controller")


def make_controller(name: str, cfg: Config, design: Any = None, *,
                    need_c: bool = True, pid_tuning: ctl.PIDTuning | None = None
                    ) -> ControllerSetup:
    """Prepare controller ``name`` (``regulator``, ``simple`` or ``pid``).

    ``design`` (a :class:`designer.design.Design`) is required for
    ``regulator``; for the baselines only its gains are used (computed from
    ``cfg`` if it is ``None``).

    Raises
    ------
    ConfigError
        Unknown controller name.
    SimulationError
        The regulator's reference implementation or code generator is missing.
    """
    if name not in CONTROLLERS:
        raise ConfigError("controller", f"unknown controller {name!r}; choose one of "
                          + ", ".join(CONTROLLERS))
    if name == "simple":
        K, L1 = _gains(cfg, design)
        sp = ctl.simple_params(cfg, K, L1)
        return ControllerSetup(name, ctl.simple_param_vector(sp),
                               lambda: ctl.SimpleController(sp))
    if name == "pid":
        pp = ctl.pid_params(cfg, pid_tuning)
        return ControllerSetup(name, ctl.pid_param_vector(pp), lambda: ctl.PIDController(pp))
    if design is None:
        from designer.design import run_design

        design = run_design(cfg)
    files = regulator_sources(design) if need_c else None

    def factory() -> Any:
        try:
            ref = importlib.import_module("designer.reference")
        except ModuleNotFoundError as exc:
            raise SimulationError("the Python regulator needs designer.reference "
                                  f"(not available): {exc}") from None
        return ref.ReferenceController(ref.controller_params(design))

    return ControllerSetup(name, np.zeros(0), factory, files)


# ----------------------------------------------------------- front door


def _resolve(seabed: Seabed | str) -> Seabed:
    return seabed if isinstance(seabed, Seabed) else resolve_seabed(seabed)


def _warnings(cfg: Config, sb: Seabed, spec: RunSpec) -> list[str]:
    out = []
    t_f = spec.P[P["n_ctrl"]] * spec.P[P["dt_plant"]] * spec.P[P["n_sub"]]
    reach = float(spec.P[P["x0"]]) + cfg.mission.V_d * t_f
    if sb.analytic is None and reach > sb.length:
        out.append(f"the run covers about {reach:.0f} m but seabed {sb.name!r} is "
                   f"{sb.length:.0f} m long: its last depth is held beyond the end")
    if sb.analytic == "sinusoid":
        ratio = cfg.exo.T_x * 0.2 / (2.0 * math.pi)
        if abs(ratio - round(ratio)) > 1e-6 or cfg.limits.theta_max_deg < 50.0:
            out.append(f"the sinusoid (0.2 rad/m, slopes up to 45 deg) is not a harmonic of "
                       f"T_x = {cfg.exo.T_x:g} m or needs more than the "
                       f"{cfg.limits.theta_max_deg:g} deg pitch envelope; use "
                       "examples/paper_sinusoid.toml (NOTES item 3)")
    return out


def simulate(cfg: Config, seabed: Seabed | str, controller: str = "regulator",
             options: SimOptions | None = None, *, design: Any = None,
             backend: str = "auto", setup: ControllerSetup | None = None) -> SimResult:
    """One closed-loop run; see the module docstring for the model and metrics.

    Parameters
    ----------
    cfg : Config
        Configuration (vehicle, mission, limits, sampling, autopilot).
    seabed : Seabed or str
        A seabed, or a specification for :func:`designer.seabed.resolve_seabed`.
    controller : str
        ``regulator``, ``simple`` or ``pid``.
    options : SimOptions
        Run options (default: 1000 s, nominal).
    design : Design, optional
        The design (needed for ``regulator``; computed from ``cfg`` if absent).
    backend : str
        ``c``, ``python``, or ``auto`` (C; Python if the C path is unavailable,
        with a warning).
    setup : ControllerSetup, optional
        A prepared controller (saves regenerating it across runs).

    Raises
    ------
    ConfigError, SeabedError
        Bad input. :class:`SimulationError`: the run cannot be done.
    """
    if backend not in BACKENDS:
        raise ConfigError("backend", f"unknown backend {backend!r}; choose one of "
                          + ", ".join(BACKENDS))
    o = options or SimOptions()
    plant = Plant.parse(o.plant)
    if plant is Plant.SIXDOF and backend == "python":
        raise SimulationError("the 6-DOF plant runs on the C back end")
    sb = _resolve(seabed)
    t0 = time.perf_counter()
    warnings: list[str] = []
    if setup is None and plant is Plant.SIXDOF:
        setup = make_controller(controller, cfg, design, need_c=True)
    if setup is None:
        try:
            setup = make_controller(controller, cfg, design, need_c=backend != "python")
        except SimulationError as exc:
            if backend != "auto":
                raise
            setup = make_controller(controller, cfg, design, need_c=False)
            warnings.append(f"C back end unavailable ({exc}); using the Python loop")
            backend = "python"
    elif setup.name != controller:
        raise ConfigError("controller", f"setup is for {setup.name!r}, not {controller!r}")
    spec = build_spec(cfg, sb, controller, o, setup.params)
    warnings += _warnings(cfg, sb, spec)
    used = backend
    if backend in ("auto", "c"):
        try:
            lib = build_core(setup.regulator_files)
            Mv, log = run_c(spec, lib)
            used = "c"
        except SimulationError as exc:
            if backend == "c" or plant is Plant.SIXDOF:
                raise
            warnings.append(f"C back end unavailable ({exc}); using the Python loop")
            used = "python"
    if used == "python":
        Mv, log = run_python(spec, setup.factory())
    tol = o.converge_tol if o.converge_tol is not None else 0.5 * cfg.mission.h_d
    metrics = finish_metrics(Mv, spec, tol)
    z0 = float(spec.P[P["z0"]])
    logd = {c: log[:, i].copy() for i, c in enumerate(LOG_COLUMNS)}
    return SimResult(metrics, logd, controller, used, sb.name, z0,
                     time.perf_counter() - t0, warnings, plant=str(plant))


# ------------------------------------------------------------ Monte Carlo

#: Vehicle parameters perturbed in the Monte Carlo (all of Table 1).
MC_PARAMETERS = ("mass", "X_udot", "Z_wdot", "Z_w", "Z_ww")


def perturbed_vehicles(base: Vehicle, runs: int, seed: int, spread: float = 0.2
                       ) -> list[Vehicle]:
    """``runs`` vehicles with every Table 1 parameter scaled by ``1 + U(-spread, spread)``.

    Drawn with ``numpy.random.default_rng(seed)`` as one ``(runs, 5)`` array in
    the order of :data:`MC_PARAMETERS`, so the draw does not depend on the
    number of workers.
    """
    rng = np.random.default_rng(seed)
    f = 1.0 + rng.uniform(-spread, spread, (runs, len(MC_PARAMETERS)))
    out = []
    for row in f:
        kw = {name: getattr(base, name) * float(row[i]) for i, name in enumerate(MC_PARAMETERS)}
        out.append(dataclasses.replace(base, **kw))
    return out


def _stats(values: Sequence[float]) -> dict[str, Any]:
    a = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if a.size == 0:
        return {"mean": None, "var": None, "min": None, "max": None, "n": 0}
    var = float(np.var(a, ddof=1)) if a.size > 1 else 0.0
    return {"mean": float(a.mean()), "var": var, "min": float(a.min()),
            "max": float(a.max()), "n": int(a.size)}


def _mc_worker(task: tuple[Any, ...]) -> list[tuple[int, dict[str, Any]]]:
    lib_path, items, tol = task
    out = []
    for index, spec in items:
        Mv, _ = run_c(spec, lib_path)
        out.append((index, finish_metrics(Mv, spec, tol)))
    return out


def _mc_dask_worker(task: tuple[Any, ...]) -> list[tuple[int, dict[str, Any]]]:
    """:func:`_mc_worker` for a dask worker, which may be on another machine.

    ``task`` carries the C sources of the controller (``regulator_files``, or
    ``None``) instead of a library path; the worker compiles the core itself
    (cached per source hash under its own :func:`cache_dir`, so every chunk
    after the first reuses it). It also carries the hash of the client's
    :func:`core_source`: a worker with another version of this package would
    read the run specs with another layout.
    """
    files, core_sha, items, tol = task
    if _core_sha() != core_sha:
        raise SimulationError("this dask worker has another version of bottomfollow (its "
                              "simulation core differs); install the same one on every worker")
    return _mc_worker((str(build_core(files)), items, tol))


def _core_sha() -> str:
    return hashlib.sha256(core_source().encode()).hexdigest()


#: Schemes of a dask.distributed scheduler address (``distributed.comm``).
DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
#: Seconds to wait for the dask scheduler, and then for at least one worker.
DASK_TIMEOUT_S = 10.0


def check_dask_address(address: Any) -> str:
    """``address`` stripped, if it looks like ``SCHEME://HOST[:PORT]``.

    Raises
    ------
    ConfigError
        (field ``dask``) an empty address, or one without a known scheme, a
        host or a valid port.
    """
    from urllib.parse import urlsplit

    if not isinstance(address, str) or not address.strip():
        raise ConfigError("dask", f"needs a scheduler address such as tcp://127.0.0.1:8786, "
                          f"got {address!r}")
    addr = address.strip()
    hint = "expected SCHEME://HOST:PORT such as tcp://127.0.0.1:8786"
    if "://" not in addr:
        raise ConfigError("dask", f"{addr!r} has no scheme; {hint}")
    scheme, rest = addr.split("://", 1)
    if scheme.lower() not in DASK_SCHEMES:
        raise ConfigError("dask", f"{addr!r}: unknown scheme {scheme!r} (one of "
                          + ", ".join(DASK_SCHEMES) + ")")
    if scheme.lower() != "inproc":
        parts = urlsplit(addr)
        try:
            port = parts.port
        except ValueError:
            raise ConfigError("dask", f"{addr!r}: bad port; {hint}") from None
        if not parts.hostname or port == 0 or parts.path not in ("", "/") \
                or parts.query or parts.fragment:
            raise ConfigError("dask", f"{addr!r}: no host or a malformed address; {hint}")
    elif not rest:
        raise ConfigError("dask", f"{addr!r}: no host; {hint}")
    return addr


def _run_dask(address: str, make_tasks: Callable[[int], list[tuple[Any, ...]]], runs: int,
              show: bool, t0: float) -> tuple[dict[int, dict[str, Any]], int]:
    """Run the Monte Carlo on the dask scheduler at ``address``.

    ``make_tasks(n_workers)`` gives the :func:`_mc_dask_worker` tasks, chunked
    for the cluster's worker count. Returns the metrics by run index and the
    number of dask workers.
    """
    import importlib.util

    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SimulationError("--dask needs dask.distributed, which is not installed: "
                              "pip install 'dask[distributed]'") from None
    try:
        client = Client(address, timeout=DASK_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SimulationError(f"cannot reach the dask scheduler at {address}: {why}") from None
    results: dict[int, dict[str, Any]] = {}
    try:
        try:
            client.wait_for_workers(1, timeout=DASK_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise SimulationError(f"the dask scheduler at {address} has no workers "
                                  f"(waited {DASK_TIMEOUT_S:g} s)") from exc
        n_workers = max(1, len(client.nthreads()))
        # a worker that cannot import ``designer`` dies on its first task and the
        # campaign would hang: ask first, with a stdlib function
        cannot = [w for w, spec in client.run(importlib.util.find_spec, "designer").items()
                  if spec is None]
        if cannot:
            raise SimulationError(f"{len(cannot)} of the dask workers at {address} cannot import "
                                  f"the designer package (e.g. {cannot[0]}); install bottomfollow "
                                  "on every worker")
        futures = [client.submit(_mc_dask_worker, task, pure=False)
                   for task in make_tasks(n_workers)]
        done = as_completed(futures, loop=client.loop)
        checked = no_workers_since = time.monotonic()
        while not done.is_empty():
            batch = done.next_batch(block=False)
            if not batch:
                time.sleep(0.02)
                now = time.monotonic()
                if now - checked > 1.0:  # every worker gone (crashed): fail, do not hang
                    checked = now
                    if client.nthreads():
                        no_workers_since = now
                    elif now - no_workers_since > DASK_TIMEOUT_S:
                        raise SimulationError(
                            f"all workers left the dask scheduler at {address} for more than "
                            f"{DASK_TIMEOUT_S:g} s with {runs - len(results)} runs to go (did "
                            "they crash? see the worker logs)")
                continue
            for fut in batch:
                try:
                    got = fut.result()
                except (SimulationError, KeyboardInterrupt):
                    raise
                except Exception as exc:  # a worker-side failure: one line, no traceback
                    msg = str(exc).splitlines()[0] if str(exc) else ""
                    raise SimulationError(f"a dask task failed on the cluster at {address}: "
                                          f"{type(exc).__name__}: {msg}") from None
                for i, m in got:
                    results[i] = m
                if show:
                    _progress_bar(len(results), runs, t0)
    finally:
        client.close()
    return results, n_workers


@dataclass
class MonteCarloResult:
    """Statistics of a Monte Carlo study (Table 4) and every run's metrics."""

    runs: int
    seed: int
    controller: str
    seabed: str
    spread: float
    workers: int
    wall_s: float
    per_run: list[dict[str, Any]]
    vehicles: list[Vehicle]
    backend: str = "processes"
    dask_address: str | None = None

    def to_json(self) -> dict[str, Any]:
        """The ``montecarlo --json`` object."""
        conv = [bool(r["converged"]) for r in self.per_run]
        out = {
            "runs": self.runs,
            "converged_fraction": sum(conv) / max(len(conv), 1),
            "seed": self.seed,
            "e_ss_2": _stats([r["e_ss_2"] for r in self.per_run]),
            "e_ss_inf": _stats([r["e_ss_inf"] for r in self.per_run]),
            "controller": self.controller,
            "seabed": self.seabed,
            "spread": self.spread,
            "parameters": list(MC_PARAMETERS),
            "variance": "sample variance (ddof = 1) over the runs with finite metrics",
            "altitude_min": _stats([r["altitude_min"] for r in self.per_run])["min"],
            "theta_max_deg": _stats([r["theta_max_deg"] for r in self.per_run])["max"],
            "not_converged": [i for i, c in enumerate(conv) if not c],
            "workers": self.workers,
            "backend": self.backend,
            "wall_s": round(self.wall_s, 3),
        }
        if self.backend == "dask":
            out["dask_address"] = self.dask_address
        cleaned: dict[str, Any] = _json_clean(out)
        return cleaned


def _progress_bar(done: int, total: int, t0: float) -> None:
    width = 30
    fill = int(width * done / max(total, 1))
    el = time.perf_counter() - t0
    sys.stderr.write(f"\rmontecarlo [{'#' * fill}{'.' * (width - fill)}] {done}/{total} "
                     f"{el:5.1f} s")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def monte_carlo(cfg: Config, seabed: Seabed | str, runs: int = 100, seed: int = 3,
                controller: str = "regulator", options: SimOptions | None = None, *,
                design: Any = None, workers: int | None = None, spread: float = 0.2,
                progress: bool | None = None, dask: str | None = None) -> MonteCarloResult:
    """``runs`` C-core runs with perturbed vehicle parameters (paper, Table 4).

    The controller is designed once for the nominal vehicle; each run's plant
    uses :func:`perturbed_vehicles` and its own noise seed (from
    ``SeedSequence(seed)``). Runs are spread over ``workers`` processes
    (default: all cores). ``progress``: a bar on stderr (default: when stderr
    is a terminal).

    ``dask``: the address of a dask.distributed scheduler (e.g.
    ``tcp://127.0.0.1:8786``). The same chunks of runs are then submitted to
    that cluster instead (``workers`` is ignored; the result's ``workers`` is
    the cluster's worker count). Each worker compiles the C core from the
    controller's sources, so the results equal the local ones for the same
    seed.

    Raises
    ------
    ConfigError
        Bad ``runs``, ``workers``, ``spread`` or ``dask`` address.
    SimulationError
        dask not installed, the scheduler unreachable (after
        :data:`DASK_TIMEOUT_S`), or a run failed.
    """
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ConfigError("runs", f"must be an integer >= 1, got {runs!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ConfigError("workers", f"must be an integer >= 1, got {workers!r}")
    if not (isinstance(spread, int | float) and 0.0 <= spread < 1.0):
        raise ConfigError("spread", f"must be in [0, 1), got {spread!r}")
    address = check_dask_address(dask) if dask is not None else None
    o = options or SimOptions()
    o = dataclasses.replace(o, log_dt=None)
    sb = _resolve(seabed)
    t0 = time.perf_counter()
    setup = make_controller(controller, cfg, design, need_c=True)
    # with dask the workers compile the core themselves (they may be elsewhere)
    lib = str(build_core(setup.regulator_files)) if address is None else ""
    vehicles = perturbed_vehicles(cfg.vehicle, runs, seed, spread)
    seeds = np.random.SeedSequence(seed).generate_state(runs)
    specs = [build_spec(cfg, sb, controller,
                        dataclasses.replace(o, vehicle=v, seed=int(seeds[i])), setup.params)
             for i, v in enumerate(vehicles)]
    tol = o.converge_tol if o.converge_tol is not None else 0.5 * cfg.mission.h_d
    show = sys.stderr.isatty() if progress is None else progress
    results: dict[int, dict[str, Any]] = {}

    def make_tasks(head: tuple[Any, ...], n_workers: int) -> list[tuple[Any, ...]]:
        chunk = max(1, min(5, runs // (4 * n_workers) or 1))
        return [(*head, [(i, specs[i]) for i in range(a, min(a + chunk, runs))], tol)
                for a in range(0, runs, chunk)]

    if address is not None:
        head = (setup.regulator_files, _core_sha())
        results, n_workers = _run_dask(address, lambda n: make_tasks(head, n), runs, show, t0)
        per_run = [results[i] for i in range(runs)]
        return MonteCarloResult(runs, seed, controller, sb.name, spread, n_workers,
                                time.perf_counter() - t0, per_run, vehicles,
                                backend="dask", dask_address=address)
    n_workers = min(workers or os.cpu_count() or 1, runs)
    tasks = make_tasks((lib,), n_workers)
    if n_workers == 1:
        for task in tasks:
            for i, m in _mc_worker(task):
                results[i] = m
            if show:
                _progress_bar(len(results), runs, t0)
    else:
        with cf.ProcessPoolExecutor(max_workers=n_workers) as ex:
            futures = [ex.submit(_mc_worker, task) for task in tasks]
            for fut in cf.as_completed(futures):
                for i, m in fut.result():
                    results[i] = m
                if show:
                    _progress_bar(len(results), runs, t0)
    per_run = [results[i] for i in range(runs)]
    return MonteCarloResult(runs, seed, controller, sb.name, spread, n_workers,
                            time.perf_counter() - t0, per_run, vehicles)
