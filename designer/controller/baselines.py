"""Baseline controllers for the closed-loop simulation (Python reference versions).

Two baselines sit beside the paper's output regulator (whose Python reference
is :class:`designer.reference.ReferenceController` and whose C version is the
generated ``bf_controller.c``):

``simple``
    The paper's "simpler controller" of Section 5: the vehicle observer of
    eq. (11a) without the exo-system, fed back as
    ``q_r = K (eta1 - [z_s, 0, 0])`` in the renamed coordinates of eq. (7),
    where the depth channel is ``z_c = depth + h_d`` and the target is the
    measured seabed depth ``z_s = depth + altitude`` (held between altimeter
    samples, and over a lost echo: the sensor's validity rule of the regulator,
    :func:`range_valid`). ``u_r`` from eq. (13). Same gains ``K``, ``L1`` (first
    column), the same saturations ``|u_r| <= u_max``, ``|q_r| <= q_max``, and the
    same backward-Euler discretisation (design notes, item 10).

``pid``
    A conventional successive-loop altitude hold, the baseline a user would
    fly (Fossen's REMUS 100 depth autopilot structure, Fossen 2021 Sec. 15.2,
    with the target depth taken from the echo sounder as in ArduSub's
    rangefinder "surface tracking"): the seabed depth is tracked by a
    two-state altitude-over-ground Kalman filter with an innovation gate and
    tilt gating (ArduSub's ``AP_AglKalmanFilter``, :class:`PIDController`),
    the depth target is that minus ``h_d``, an outer PID on the depth error
    (with an optional feed-forward of the seabed rate) commands pitch, and an
    inner P loop on pitch commands the pitch rate. **Choice:** the pitch comes
    from the vehicle's attitude sensor (AHRS), i.e. the simulator hands the
    measured pitch to this controller, which is what a real pitch autopilot
    has; the regulator and ``simple`` get only depth and altitude. Surge speed
    is held at ``V_d`` (a conventional autopilot flies constant surge speed).
    Gains: per sensor preset, with and without an AHRS (:func:`tuned_pid`,
    :data:`PID_TUNING_NOTE`).

Every controller has ``init(depth, altitude)`` and
``step(depth, altitude, fresh) -> (u_ref, q_ref, flags)``, the signature of
:class:`designer.reference.ReferenceController`. A controller with
``uses_pitch = True`` also gets ``set_pitch(theta)`` before each step; both
baselines get ``set_tilt(tilt)``, the beam's angle from the vertical, and the raw
range as ``altitude``.

Both baselines read a range as the regulator's ``bf_range_ok`` does: finite, in
``(0, altitude_max]`` and below the instrument's maximum range (the Imagenex 852
reports its range scale when it hears no echo, the PSA-916 zero, the Ping2 NaN:
none of them is a seabed). Anything else is a lost echo: the last valid seabed is
held (``ALT_INVALID``).

The C versions of both baselines live in the simulation core
(:mod:`designer.simulate`); :func:`simple_param_vector` and
:func:`pid_param_vector` give the flat parameter arrays they read, in the
order of :data:`SIMPLE_FIELDS` and :data:`PID_FIELDS`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np

from ..config import Config
from ..design.seabed_model import seabed_noise
from ..instruments import PRESETS, Sensors, ping_steps
from ..model import fp_parameters
from .flags import FLAGS
from .observer import observer1_step
from .params import THETA_EST_MAX_DEG
from .pid_gains import PID_GAINS
from .readings import range_valid, sensor_range_max, tilt_factor

FLAG_U_SAT = FLAGS["U_SATURATED"]
FLAG_Q_SAT = FLAGS["Q_SATURATED"]
FLAG_DROPOUT = FLAGS["ALT_INVALID"]
FLAG_PITCH_ENVELOPE = FLAGS["PITCH_ENVELOPE"]
FLAG_GLITCH = FLAGS["ALT_OUTLIER"]
FLAG_REINIT = FLAGS["REINIT"]
FLAG_DEPTH_INVALID = FLAGS["DEPTH_INVALID"]


class Controller(Protocol):
    """What the Python simulation loop needs of a controller."""

    def init(self, depth: float, altitude: float) -> None: ...

    def step(self, depth: float, altitude: float, fresh: int) -> tuple[float, float, int]: ...


def _sat(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


# ------------------------------------------------------------------ simple

#: Order of the ``simple`` controller's parameter vector (C core and Python).
#: The first four are the parameters of f_p (:data:`bottomfollow.designer.model.FP_PARAMETERS`).
SIMPLE_FIELDS = (
    "V_d", "c_w", "c_ww", "c_q", "h_d", "K0", "K1", "K2", "l0", "l1", "l2",
    "dt", "u_max", "q_max", "theta_max", "altitude_max", "newton_steps", "k_env",
    "theta_est_max", "range_max",
)



def simple_params(cfg: Config, K: np.ndarray, L1: np.ndarray,
                  sensors: Sensors | None = None) -> dict[str, float]:
    """Parameters of the ``simple`` controller: nominal model, gains, limits, and the
    maximum range of the instrument ``sensors`` flies (:func:`sensor_range_max`;
    ``None``: the ideal altimeter).

    ``L1`` is the (3, 2) vehicle-observer gain of eq. (11a); only its first
    (depth-innovation) column is used, as in the paper's Section 5.
    """
    margin = float(cfg.safety.pitch_margin_deg)
    V_d, c_w, c_ww, c_q = fp_parameters(cfg)
    K = np.asarray(K, dtype=float).ravel()
    L = np.asarray(L1, dtype=float).reshape(3, -1)[:, 0]
    return {
        "V_d": V_d, "c_w": c_w, "c_ww": c_ww, "c_q": c_q, "h_d": cfg.mission.h_d,
        "K0": float(K[0]), "K1": float(K[1]), "K2": float(K[2]),
        "l0": float(L[0]), "l1": float(L[1]), "l2": float(L[2]),
        "dt": cfg.sampling.dt_control, "u_max": cfg.limits.u_max, "q_max": cfg.limits.q_max,
        "theta_max": math.radians(cfg.limits.theta_max_deg - margin),
        "altitude_max": cfg.limits.altitude_max,
        "newton_steps": float(cfg.sampling.newton_steps),
        "k_env": float(cfg.safety.k_env),
        "theta_est_max": math.radians(max(THETA_EST_MAX_DEG, cfg.limits.theta_max_deg)),
        "range_max": sensor_range_max(sensors),
    }


def simple_param_vector(p: dict[str, float]) -> np.ndarray:
    """The ``simple`` parameters as the flat array the C core reads."""
    return np.array([p[k] for k in SIMPLE_FIELDS], dtype=float)


class SimpleController:
    """The paper's simpler controller (Section 5), backward Euler at ``dt``.

    Per control period ``k`` with the measurement ``z_c = depth + h_d``::

        eta_k = eta_{k-1} + dt (f_p(eta_k, q_{k-1}) - l (z_c - eta_z,k))   (Newton)
        q_k   = sat(K (eta_k - [z_s, 0, 0]), q_max)
        u_k   = sat((V_d - eta_w sin eta_th) / cos eta_th, u_max)          eq. (13)

    ``q_{k-1}`` is the rate command that was applied over the last period and
    ``l`` the first column of ``L1``. ``z_s`` is the last valid measured seabed
    depth: ``depth + r max(0.707, cos tilt)`` at a fresh range ``r`` that passes
    :func:`range_valid` with a finite depth (``tilt`` from :meth:`set_tilt`, the
    firmware's tilt compensation, :func:`tilt_factor`; NaN: none); a lost echo (a
    no-return value, NaN, a range at or beyond the instrument's maximum) holds it
    and sets ``ALT_INVALID``. A non-finite depth runs the observer open loop
    (``DEPTH_INVALID``), as the regulator's ``bf_front`` does. As in the
    regulator's reference (:mod:`..reference`), whose observer step it shares
    (:func:`..observer.observer1_step`), the pitch estimate is clamped to
    ``+/- theta_est_max`` after each Newton step, and the pitch envelope
    ``k_env (-theta_max - eta_th) <= q <= k_env (theta_max - eta_th)`` is
    applied before the ``q_max`` saturation, with ``theta_max`` reduced by the
    same margin (``safety.pitch_margin_deg``). Scalar arithmetic in the same
    order as the C version in the simulation core, so that the two agree to
    rounding.
    """

    uses_pitch = False

    def __init__(self, params: dict[str, float]) -> None:
        self.p = dict(params)
        self.eta = [0.0, 0.0, 0.0]
        self.zs = 0.0
        self.q_prev = 0.0
        self.tilt = math.nan

    def set_tilt(self, tilt: float) -> None:
        """The beam's angle from the vertical (rad: AHRS pitch + mount) for the coming
        step; NaN: unknown (no AHRS), the range is used as it is."""
        self.tilt = tilt

    def seabed_estimate(self) -> float:
        """The held seabed depth the law uses (m), as the C core logs it."""
        return self.zs

    def _valid(self, altitude: float) -> bool:
        p = self.p
        return range_valid(altitude, p["altitude_max"], p["range_max"])

    def init(self, depth: float, altitude: float) -> None:
        """Start the observer at the first measurements (``w = theta = 0``)."""
        p = self.p
        d0 = depth if math.isfinite(depth) else 0.0
        self.eta = [d0 + p["h_d"], 0.0, 0.0]
        ok = self._valid(altitude) and math.isfinite(depth)
        self.zs = d0 + altitude * tilt_factor(self.tilt) if ok else d0 + p["h_d"]
        self.q_prev = 0.0

    def step(self, depth: float, altitude: float, fresh: int) -> tuple[float, float, int]:
        """One control period; returns ``(u_ref, q_ref, flags)``."""
        p = self.p
        flags = 0
        depth_ok = math.isfinite(depth)
        if not depth_ok:
            flags |= FLAG_DEPTH_INVALID
        if fresh:
            if self._valid(altitude) and depth_ok:
                self.zs = depth + altitude * tilt_factor(self.tilt)
            else:
                flags |= FLAG_DROPOUT
        zc = depth + p["h_d"] if depth_ok else 0.0
        dt = p["dt"]
        gain = (p["l0"], p["l1"], p["l2"])
        fp_p = (p["V_d"], p["c_w"], p["c_ww"], p["c_q"])
        eta = observer1_step(self.eta, self.q_prev, zc, 1.0 if depth_ok else 0.0, gain, fp_p,
                             dt, int(p["newton_steps"]), p["theta_est_max"])
        self.eta = eta
        qr = p["K0"] * (eta[0] - self.zs) + p["K1"] * eta[1] + p["K2"] * eta[2]
        q, env = _envelope(qr, eta[2], p["theta_max"], p["k_env"])
        if env:
            flags |= FLAG_PITCH_ENVELOPE
        qs = _sat(q, p["q_max"])
        if qs != q:
            flags |= FLAG_Q_SAT
        q = qs
        th = eta[2]
        ur = (p["V_d"] - eta[1] * math.sin(th)) / math.cos(th)
        u = _sat(ur, p["u_max"])
        if u != ur:
            flags |= FLAG_U_SAT
        self.q_prev = q
        return u, q, flags


def _envelope(q: float, th: float, th_max: float, k_env: float) -> tuple[float, bool]:
    """Pitch envelope ``k_env (-th_max - th) <= q <= k_env (th_max - th)``."""
    hi = k_env * (th_max - th)
    lo = k_env * (-th_max - th)
    if q > hi:
        return hi, True
    if q < lo:
        return lo, True
    return q, False


# --------------------------------------------------------------------- pid

#: ArduSub's AGL filter constants (``AP_AglKalmanFilter``, ArduPilot PR 32389, as
#: configured in ``ArduSub/sensors.cpp``): innovation gate 5 sigma (``rng_innov_gate``
#: 500 %), tilt gate ``cos(tilt) >= 0.71`` (``cos_tilt_min``), a hard reset after 5 s
#: without a fused range (``aglKfRngTimeout_ms``), variances capped at 100 (10 m, 10 m/s).
AGL_GATE_SIGMAS = 5.0
AGL_COS_TILT_MIN = 0.71
AGL_RESET_S = 5.0
AGL_P_MAX = 100.0
#: ArduPilot's decay of the rate towards zero while no range is fused (tau = 2 s): the
#: rate is unobservable then, and extrapolating it drives the vehicle into the seabed
#: (or, with a body-fixed beam tilted past the gate, away from the range for good).
#: Applied once no range has been fused for :data:`AGL_STALE_PINGS` ping periods.
AGL_DECAY_TAU_S = 2.0
#: Margin (deg) of the pitch command limit below the tilt gate, for a body-fixed beam
#: with an AHRS: a pitch held at the envelope would blind the filter (the pitch loop's
#: overshoot is a few degrees).
AGL_GATE_MARGIN_DEG = 5.0
AGL_STALE_PINGS = 2


@dataclass(frozen=True)
class PIDTuning:
    """Gains of the altitude hold (see :class:`PIDController`).

    Attributes
    ----------
    kf_depth_noise : float
        Process noise of the seabed depth in the altitude-over-ground filter,
        a random walk in the distance travelled (m / sqrt(m)): variance
        ``kf_depth_noise^2 V_d dt`` per period (ArduSub's "terrain process noise
        grows with the horizontal distance travelled").
    kf_slope_noise : float
        Process noise of the seabed slope (1 / sqrt(m)): the filter's rate
        ``v = V_d slope`` gets variance ``(V_d kf_slope_noise)^2 V_d dt`` per period.
    tau_depth : float
        Time constant (s) of the first-order low-pass on the depth sensor.
    Kp, Ki, Kd : float
        Outer depth loop: ``theta_c = Kp e + Ki int e + Kd de/dt + K_ff theta_ff``
        (rad/m, rad/(m s), rad s/m) with ``e = depth - target`` (positive too deep,
        so a positive pitch command, nose up, climbs).
    tau_d : float
        Time constant (s) of the low-pass on the error derivative.
    K_ff : float
        Weight (0 to 1) of the seabed-rate feed-forward ``theta_ff = atan(-v / V_d)``,
        the pitch that makes the vehicle's depth rate equal the seabed's.
    K_theta : float
        Inner pitch loop ``q_ref = K_theta (theta_c - theta)`` (1/s).
    theta_max_deg : float or None
        Pitch command limit (deg); ``None`` uses ``limits.theta_max_deg``.
    int_max : float
        Anti-windup clamp on ``Ki int e`` (rad).
    """

    kf_depth_noise: float = 0.05
    kf_slope_noise: float = 0.02
    tau_depth: float = 0.45
    Kp: float = 2.0
    Ki: float = 0.02
    Kd: float = 6.0
    tau_d: float = 5.6
    K_ff: float = 0.0
    K_theta: float = 2.0
    theta_max_deg: float | None = None
    int_max: float = 0.3


#: The gains of the ideal-altimeter search that ``pid`` was flown with before it had
#: the altitude-over-ground filter (its low-pass ``tau_seabed = 0.1 s`` and 3 m glitch
#: gate are replaced by the filter): the start of the search and the fallback of a
#: sensor without a tuned entry (:func:`tuned_pid`).
PID_DEFAULTS = PIDTuning()

PID_TUNING_NOTE = (
    "Gains per sensor preset, with and without an AHRS (designer/controller/pid_gains.py), "
    "found by one search with one objective and budget for every preset "
    "(designer/sim/pid_search.py, 40 candidates of 9 gains: the start, 19 uniform draws, "
    "20 draws around the incumbent; regenerate with `python -m benchmarks.tune_baselines "
    "--write`). Training: per tuning seed (benchmarks/seeds.py TUNING_SEEDS) a random "
    "Monterey cut and a synthetic family member (sand waves, boulders, ramps, steps, "
    "seamounts in turn), 300 s runs on real_seabed.toml with the disturbed scenario and "
    "the preset's instrument, the seed as noise seed. Feasible: no contact (altitude >= "
    "1 m), no divergence, q_ref at its limit at most 5 % of the window on average; "
    "ranked by the rules' violation, then by the mean log e_ss_rms. Report seeds are "
    "never flown by the search. `bottomfollow tune` runs the same search on the survey's "
    "training cuts."
)

#: Order of the ``pid`` controller's parameter vector (C core and Python).
PID_FIELDS = (
    "V_d", "h_d", "dt", "tau_depth", "Kp", "Ki", "Kd", "tau_d", "K_ff", "K_theta",
    "theta_max", "q_max", "u_max", "altitude_max", "int_max",
    "kf_q_z", "kf_q_v", "kf_r", "kf_gate", "kf_cos_min", "kf_reset", "kf_p_max",
    "kf_p_v0", "kf_v_max", "kf_stale", "kf_decay", "kf_range_max",
)


def agl_noise(cfg: Config, sensors: Sensors | None) -> float:
    """Standard deviation (m) of the filter's measurement ``depth + range cos(tilt)``.

    Independent noises add in variance: the roughness of the stated seabed model (its
    long-run variance at the sensor's ping interval, :func:`..design.seabed_model.seabed_noise`,
    as the regulator's estimator takes it), the
    instrument's constant part ``noise_m``, the ``[disturbance]`` altitude noise (uniform
    within its bound: std ``b / sqrt 3``), plus ``noise_rel h_d``; and the depth sensor's
    ``depth_noise_m`` with the ``[disturbance]`` depth noise. The regulator's range
    observer reads the same figures (:func:`..design.range_observer.range_params`).
    ``sensors = None``: the ideal altimeter.
    """
    e_noise = e_rel = d_noise = 0.0
    if sensors is not None:
        e_noise, e_rel = float(sensors.echo.noise_m), float(sensors.echo.noise_rel)
        d_noise = float(sensors.depth.noise_m)
    d = cfg.disturbance
    dt = float(cfg.sampling.dt_control)
    ping_s = (float(cfg.sampling.dt_altimeter) if sensors is None
              else ping_steps(sensors, float(cfg.sampling.dt_altimeter), dt) * dt)
    rough = seabed_noise(cfg, dt, ping_s).roughness_r
    sig_r = math.sqrt(rough + e_noise ** 2
                      + d.noise_altitude ** 2 / 3.0) + e_rel * cfg.mission.h_d
    return math.sqrt(sig_r ** 2 + d_noise ** 2 + d.noise_depth ** 2 / 3.0)


def pid_params(cfg: Config, tuning: PIDTuning | None = None,
               sensors: Sensors | None = None) -> dict[str, float]:
    """Parameters of the ``pid`` controller for the instrument ``sensors`` flies.

    ``tuning = None``: :data:`PID_DEFAULTS`. The filter's measurement noise is
    :func:`agl_noise`; its process noises are the tuning's, per period. With a
    body-fixed beam and an AHRS the pitch command limit is at most the tilt gate's
    angle less the mount angle and :data:`AGL_GATE_MARGIN_DEG`.
    """
    t = tuning or PID_DEFAULTS
    th_max = t.theta_max_deg if t.theta_max_deg is not None else cfg.limits.theta_max_deg
    if sensors is not None and not sensors.echo.vertical and sensors.ahrs_available:
        gate_deg = math.degrees(math.acos(AGL_COS_TILT_MIN))  # 44.8 deg
        th_max = min(th_max, gate_deg - abs(sensors.echo.mount_deg) - AGL_GATE_MARGIN_DEG)
    d = {k: v for k, v in asdict(t).items()
         if k not in ("theta_max_deg", "kf_depth_noise", "kf_slope_noise")}
    V_d, dt = cfg.mission.V_d, cfg.sampling.dt_control
    d.update({
        "V_d": V_d, "h_d": cfg.mission.h_d, "dt": dt,
        "theta_max": math.radians(th_max), "q_max": cfg.limits.q_max,
        "u_max": cfg.limits.u_max, "altitude_max": cfg.limits.altitude_max,
        "kf_q_z": t.kf_depth_noise ** 2 * V_d * dt,
        "kf_q_v": (V_d * t.kf_slope_noise) ** 2 * V_d * dt,
        "kf_r": agl_noise(cfg, sensors) ** 2,
        "kf_gate": AGL_GATE_SIGMAS, "kf_cos_min": AGL_COS_TILT_MIN,
        "kf_reset": float(round(AGL_RESET_S / dt)), "kf_p_max": AGL_P_MAX,
        "kf_stale": float(AGL_STALE_PINGS * ping_steps(
            sensors or PRESETS["ideal"], cfg.sampling.dt_altimeter, dt)),
        "kf_decay": math.exp(-dt / AGL_DECAY_TAU_S),
        # a reading at the instrument's maximum range is no echo (the Imagenex 852
        # reports its range scale), as ArduPilot's rangefinder status OutOfRangeHigh
        "kf_range_max": sensor_range_max(sensors),
        # after a reset: the rate unknown to one seabed slope of 45 deg (std V_d)
        "kf_p_v0": V_d * V_d,
        # the seabed rate a 45-degree envelope can follow at most
        "kf_v_max": V_d,
    })
    return {k: float(d[k]) for k in PID_FIELDS}


def pid_param_vector(p: dict[str, float]) -> np.ndarray:
    """The ``pid`` parameters as the flat array the C core reads."""
    return np.array([p[k] for k in PID_FIELDS], dtype=float)


class PIDController:
    """Altitude hold with an altitude-over-ground Kalman filter (the conventional baseline).

    The seabed below the vehicle is tracked by a two-state Kalman filter
    ``x = [z_s, v]`` (seabed depth, m, and its rate along the track, m/s), the
    design of ArduSub's AGL filter (``AP_AglKalmanFilter``, ArduPilot PR 32389) with
    the depth sensor in place of the accelerometer: the vehicle's depth is measured,
    so the seabed depth ``depth + range cos(tilt)`` is the measurement. Per control
    period ``dt``::

        predict:  z_s += v dt;  P = F P F' + diag(q_z, q_v),  F = [[1, dt], [0, 1]]
                  (P00, P11 capped at p_max)
        on a fresh, valid range r (finite, in (0, altitude_max], below the instrument's
        maximum range: a reading at it is no echo) and a finite depth:
            tilt = AHRS pitch + mount (NaN: no AHRS, r used as it is; 0: the vertical
            altimeter); cos(tilt) < cos_min: not used (ALT_INVALID), as ArduSub;
            y = depth + r cos(tilt)
            no range fused for kf_reset periods: hard reset z_s = y, v = 0,
                P = diag(R, p_v0) (REINIT)
            else innovation nu = y - z_s, S = P00 + R;
                nu^2 > gate^2 S: rejected (ALT_OUTLIER), P00 and P11 doubled (capped)
                else K = P[:, 0] / S; x += K nu; Joseph form P = (I-KH) P (I-KH)' + K R K'
        no range fused for kf_stale periods (AGL_STALE_PINGS pings): v *= exp(-dt / 2 s)
        |v| <= v_max
        z_f  += c (depth - z_f),  c = dt / (tau_depth + dt)    (held if depth is not finite)
        e     = z_f - (z_s - h_d)                               (positive: too deep)
        de_f += b ((e - e_prev) / dt - de_f),  b = dt / (tau_d + dt)
        theta_c = sat(Kp e + I + Kd de_f + K_ff atan(-v / V_d), theta_max)
                  (I += Ki e dt clamped to int_max, frozen while theta_c saturates in
                  the direction of e: anti-windup)
        q_ref   = sat(K_theta (theta_c - theta), q_max),   u_ref = V_d

    ``theta`` is the measured pitch (:meth:`set_pitch`; a non-finite pitch counts as 0),
    ``tilt`` the beam's tilt (:meth:`set_tilt`). The filter's ``R`` comes from the
    instrument's figures (:func:`agl_noise`), ``q_z`` and ``q_v`` from the tuning.
    """

    uses_pitch = True

    def __init__(self, params: dict[str, float]) -> None:
        self.p = dict(params)
        self.theta = 0.0
        self.tilt = 0.0
        self.zs = 0.0
        self.v = 0.0
        self.P = [0.0, 0.0, 0.0]  # P00, P01, P11
        self.zf = 0.0
        self.integ = 0.0
        self.e_prev = 0.0
        self.de = 0.0
        self.since = 0.0

    def set_pitch(self, theta: float) -> None:
        """The attitude sensor's pitch (rad) for the coming step."""
        self.theta = theta

    def set_tilt(self, tilt: float) -> None:
        """The beam's angle from the vertical (rad) for the coming step; NaN: unknown."""
        self.tilt = tilt

    def seabed_estimate(self) -> float:
        """The filter's seabed depth (m), as the C core logs it."""
        return self.zs

    def init(self, depth: float, altitude: float) -> None:
        """Start the filters at the first measurements."""
        p = self.p
        ok = range_valid(altitude, p["altitude_max"], p["kf_range_max"]) \
            and math.isfinite(depth)
        c = math.cos(self.tilt) if math.isfinite(self.tilt) else 1.0
        d0 = depth if math.isfinite(depth) else 0.0
        self.zs = d0 + altitude * c if ok else d0 + p["h_d"]
        self.v = 0.0
        self.P = [p["kf_r"], 0.0, p["kf_p_v0"]]
        self.zf = d0
        self.integ = 0.0
        self.e_prev = d0 - (self.zs - p["h_d"])
        self.de = 0.0
        # no range yet: the first valid one resets the filter (as after an outage)
        self.since = 0.0 if ok else p["kf_reset"]

    def _fuse(self, y: float) -> int:
        """The measurement update with seabed depth ``y`` (m); returns flags."""
        p = self.p
        P00, P01, P11 = self.P
        r = p["kf_r"]
        if self.since > p["kf_reset"]:
            self.zs = y
            self.v = 0.0
            self.P = [r, 0.0, p["kf_p_v0"]]
            self.since = 0.0
            return FLAG_REINIT
        nu = y - self.zs
        s = P00 + r
        if nu * nu > p["kf_gate"] * p["kf_gate"] * s:
            self.P = [min(2.0 * P00, p["kf_p_max"]), P01, min(2.0 * P11, p["kf_p_max"])]
            return FLAG_GLITCH
        k0 = P00 / s
        k1 = P01 / s
        self.zs += k0 * nu
        self.v += k1 * nu
        om = 1.0 - k0
        n00 = om * om * P00 + k0 * k0 * r
        n01 = om * (P01 - k1 * P00) + k0 * k1 * r
        n11 = P11 - 2.0 * k1 * P01 + k1 * k1 * s
        self.P = [max(n00, 0.0), n01, max(n11, 0.0)]
        self.since = 0.0
        return 0

    def step(self, depth: float, altitude: float, fresh: int) -> tuple[float, float, int]:
        """One control period; returns ``(u_ref, q_ref, flags)``."""
        p = self.p
        dt = p["dt"]
        flags = 0
        self.since += 1.0
        P00, P01, P11 = self.P
        self.zs += self.v * dt
        P00 = P00 + dt * (P01 + P01) + dt * dt * P11 + p["kf_q_z"]
        P01 = P01 + dt * P11
        P11 = P11 + p["kf_q_v"]
        self.P = [min(P00, p["kf_p_max"]), P01, min(P11, p["kf_p_max"])]
        depth_ok = math.isfinite(depth)
        if not depth_ok:
            flags |= FLAG_DEPTH_INVALID
        if fresh:
            c = math.cos(self.tilt) if math.isfinite(self.tilt) else 1.0
            if range_valid(altitude, p["altitude_max"], p["kf_range_max"]) and depth_ok \
                    and c >= p["kf_cos_min"]:
                flags |= self._fuse(depth + altitude * c)
            else:
                flags |= FLAG_DROPOUT
        if self.since > p["kf_stale"]:
            self.v *= p["kf_decay"]
        self.v = _sat(self.v, p["kf_v_max"])
        if depth_ok:
            self.zf += dt / (p["tau_depth"] + dt) * (depth - self.zf)
        e = self.zf - (self.zs - p["h_d"])
        b = dt / (p["tau_d"] + dt)
        self.de += b * ((e - self.e_prev) / dt - self.de)
        self.e_prev = e
        th_max = p["theta_max"]
        ff = p["K_ff"] * math.atan(-self.v / p["V_d"])
        unsat = p["Kp"] * e + self.integ + p["Kd"] * self.de + ff
        if not ((unsat >= th_max and e > 0.0) or (unsat <= -th_max and e < 0.0)):
            self.integ = _sat(self.integ + p["Ki"] * e * dt, p["int_max"])
        th_c = _sat(p["Kp"] * e + self.integ + p["Kd"] * self.de + ff, th_max)
        th = self.theta if math.isfinite(self.theta) else 0.0
        qr = p["K_theta"] * (th_c - th)
        q = _sat(qr, p["q_max"])
        if q != qr:
            flags |= FLAG_Q_SAT
        u = _sat(p["V_d"], p["u_max"])
        return u, q, flags


def tuned_pid(sensors: Sensors | None) -> PIDTuning:
    """The tuned gains of ``pid`` for the instrument ``sensors`` (``None``: ideal).

    The entry of :data:`.pid_gains.PID_GAINS` for the preset the sensors are built
    from (a name's ``+custom`` / ``+no-ahrs`` suffixes dropped: a preset with
    overrides flies its preset's gains) and for whether the vehicle has an AHRS;
    :data:`PID_DEFAULTS` when the table has no such entry.
    """
    name = "ideal" if sensors is None else sensors.name.split("+", 1)[0]
    ahrs = True if sensors is None else bool(sensors.ahrs_available)
    entry = PID_GAINS.get(f"{name}{'' if ahrs else '+no-ahrs'}")
    if entry is None:
        return PID_DEFAULTS
    return PIDTuning(**entry)
