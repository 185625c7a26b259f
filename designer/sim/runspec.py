"""Packing one run into plain arrays for either back end (:class:`RunSpec`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..config import Config, ConfigError
from ..seabed import Seabed, SeabedError
from . import sensors as sns
from .layout import CTRL_KIND, DSTRIDE, NCOMP, P_FIELDS
from .scenario import Plant, Scenario, SimOptions, default_initial_depth
from .sixdof import SD_FIELDS, SixDofParams
from .sixdof import pack as pack_sixdof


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


def timed_sensors(sensors: sns.Sensors, scn: Scenario, dt_control: float) -> sns.Sensors:
    """The plant's instrument with the scenario's ping rate and latency error.

    Raises
    ------
    ConfigError
        ``scenario.ping_rate_hz`` when its period is not a multiple of the control
        period; ``scenario.latency_error_s`` when the plant's processing delay would
        be negative.
    """
    echo = sensors.echo
    if scn.ping_rate_hz > 0.0:
        r = 1.0 / (scn.ping_rate_hz * dt_control)
        if round(r) < 1 or abs(r - round(r)) > 1e-6 * max(r, 1.0):
            raise ConfigError("scenario.ping_rate_hz", f"the ping period 1 / {scn.ping_rate_hz:g} "
                              f"Hz must be a multiple of the control period {dt_control:g} s")
        echo = dataclasses.replace(echo, rate_hz=float(scn.ping_rate_hz))
    if scn.latency_error_s != 0.0:
        delay = echo.processing_delay_s + float(scn.latency_error_s)
        if delay < 0.0:
            raise ConfigError("scenario.latency_error_s", f"{scn.latency_error_s:g} s makes the "
                              f"instrument's delay negative (it is {echo.processing_delay_s:g} s)")
        echo = dataclasses.replace(echo, processing_delay_s=delay)
    if echo is sensors.echo:
        return sensors
    return dataclasses.replace(sensors, echo=echo)


def _lose_echoes(ping: np.ndarray, scn: Scenario, rng: np.random.Generator,
                 period: float) -> None:
    """Mark the pings that hear no echo (``echo_loss_prob``, the bursts) in place.

    A lost ping has its dropout uniform (column 1 of :func:`.sensors.draw_ping_randoms`)
    set to -1, below any dropout probability, so both back ends report the
    instrument's no-return value for it. Drawn last (after every other input), and
    only when the scenario has losses, so other runs keep their random numbers.
    """
    n = ping.shape[0]
    if scn.echo_loss_prob > 0.0:
        ping[rng.uniform(0.0, 1.0, n) < scn.echo_loss_prob, 1] = -1.0
    if scn.burst_s > 0.0:
        t_ping = np.arange(n) * period
        t, t_end = 0.0, n * period
        while True:
            t += float(rng.exponential(scn.burst_every_s))
            if t >= t_end:
                break
            ping[(t_ping >= t) & (t_ping < t + scn.burst_s), 1] = -1.0


def _ratio(name: str, big: float, small: float, what: str) -> int:
    r = big / small
    n = int(round(r))
    if n < 1 or abs(r - n) > 1e-6 * max(r, 1.0):
        raise ConfigError(name, f"must be an integer multiple of {what} ({big:g} / {small:g})")
    return n


@dataclass(frozen=True)
class RunSpec:
    """Everything both back ends need for one run (plain arrays, picklable).

    ``ping`` holds the echo sounder's random numbers, ``(pings, 4)``, and
    ``pitch_add`` the AHRS error per control step (rad), both from
    :func:`.sensors.draw_ping_randoms`; ``sensor`` is the sensors' name.
    """

    P: np.ndarray
    dist: np.ndarray
    seabed: np.ndarray
    noise_depth: np.ndarray
    alt_add: np.ndarray
    ctrl_params: np.ndarray
    controller: str
    ping: np.ndarray = field(default_factory=lambda: np.zeros((1, 4)))
    pitch_add: np.ndarray = field(default_factory=lambda: np.zeros(1))
    sensor: str = "ideal"


def flown_sensors(cfg: Config, options: SimOptions) -> sns.Sensors:
    """The sensors a run flies: ``options.sensor``, or the configuration's ``[sensor]``
    (the instrument the design assumes) when it is ``None``; validated."""
    if options.sensor is None:
        return sns.from_config(cfg)
    return sns.resolve(options.sensor)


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
    designed_for = sns.from_config(cfg)  # the instrument the controller is built for
    sensors = timed_sensors(flown_sensors(cfg, o), o.scenario, s.dt_control)
    sn = sns.pack(sensors, s.dt_control, s.dt_altimeter)
    if designed_for.echo.vertical:
        sn["reg_range"] = 0.0  # firmware built for an ideal altimeter calls bf_step
    n_alt = int(sn["n_alt"])
    rng = np.random.default_rng(o.seed)
    dist = _dist_signals(o.scenario, rng)
    nd, na = _measurement_arrays(o.scenario, rng, n_ctrl, n_alt)
    ping, pitch_add, depth_noise = sns.draw_ping_randoms(sensors, rng, na.shape[0], n_ctrl)
    _lose_echoes(ping, o.scenario, rng, n_alt * s.dt_control)
    if sensors.depth.noise_m > 0.0:
        nd = np.ascontiguousarray(nd + depth_noise)
    if seabed.analytic == "sinusoid":
        from ..seabed import profile as sbm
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
    vals.update(sn)
    Pv = np.array([float(vals[k]) for k in P_FIELDS])
    return RunSpec(Pv, np.ascontiguousarray(dist), sb_arr, nd, na,
                   np.ascontiguousarray(ctrl_params, dtype=float), controller,
                   ping, pitch_add, sensors.name)
