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
    samples). ``u_r`` from eq. (13). Same gains ``K``, ``L1`` (first column),
    the same saturations ``|u_r| <= u_max``, ``|q_r| <= q_max``, and the same
    backward-Euler discretisation (design notes, item 10).

``pid``
    A conventional successive-loop altitude hold, the baseline a user would
    fly (Fossen's REMUS 100 depth autopilot structure, Fossen 2021 Sec. 15.2,
    with the target depth taken from the altimeter as in ArduSub's rangefinder
    "surface tracking"): the seabed depth ``depth + altitude`` is glitch-gated
    and low-passed, the depth target is that minus ``h_d``, an outer PID on the
    depth error commands pitch, and an inner P loop on pitch commands the
    pitch rate. **Choice:** the pitch comes from the vehicle's attitude sensor
    (AHRS), i.e. the simulator hands the true pitch to this controller, which
    is what a real pitch autopilot has; the regulator and ``simple`` get only
    depth and altitude. Surge speed is held at ``V_d`` (a conventional
    autopilot flies constant surge speed). Tuning: see :data:`PID_DEFAULTS`.

Every controller has ``init(depth, altitude)`` and
``step(depth, altitude, fresh) -> (u_ref, q_ref, flags)``, the signature of
:class:`designer.reference.ReferenceController`. A controller with
``uses_pitch = True`` also gets ``set_pitch(theta)`` before each step.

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
from ..model import fp_parameters
from .flags import FLAGS
from .observer import observer1_step
from .params import THETA_EST_MAX_DEG

FLAG_U_SAT = FLAGS["U_SATURATED"]
FLAG_Q_SAT = FLAGS["Q_SATURATED"]
FLAG_DROPOUT = FLAGS["ALT_INVALID"]
FLAG_PITCH_ENVELOPE = FLAGS["PITCH_ENVELOPE"]
FLAG_GLITCH = FLAGS["ALT_OUTLIER"]


class Controller(Protocol):
    """What the Python simulation loop needs of a controller."""

    def init(self, depth: float, altitude: float) -> None: ...

    def step(self, depth: float, altitude: float, fresh: int) -> tuple[float, float, int]: ...


def _sat(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


def altitude_valid(altitude: float, altitude_max: float) -> bool:
    """A usable altimeter sample: finite and in ``(0, altitude_max]``."""
    return math.isfinite(altitude) and 0.0 < altitude <= altitude_max


# ------------------------------------------------------------------ simple

#: Order of the ``simple`` controller's parameter vector (C core and Python).
#: The first four are the parameters of f_p (:data:`bottomfollow.designer.model.FP_PARAMETERS`).
SIMPLE_FIELDS = (
    "V_d", "c_w", "c_ww", "c_q", "h_d", "K0", "K1", "K2", "l0", "l1", "l2",
    "dt", "u_max", "q_max", "theta_max", "altitude_max", "newton_steps", "k_env",
    "theta_est_max",
)



def simple_params(cfg: Config, K: np.ndarray, L1: np.ndarray) -> dict[str, float]:
    """Parameters of the ``simple`` controller: nominal model, gains, limits.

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
    depth (depth + altitude at the altimeter sample). As in the regulator's
    reference (:mod:`..reference`), whose observer step it shares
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

    def seabed_estimate(self) -> float:
        """The held seabed depth the law uses (m), as the C core logs it."""
        return self.zs

    def init(self, depth: float, altitude: float) -> None:
        """Start the observer at the first measurements (``w = theta = 0``)."""
        p = self.p
        self.eta = [depth + p["h_d"], 0.0, 0.0]
        ok = altitude_valid(altitude, p["altitude_max"])
        self.zs = depth + altitude if ok else depth + p["h_d"]
        self.q_prev = 0.0

    def step(self, depth: float, altitude: float, fresh: int) -> tuple[float, float, int]:
        """One control period; returns ``(u_ref, q_ref, flags)``."""
        p = self.p
        flags = 0
        if fresh:
            if altitude_valid(altitude, p["altitude_max"]):
                self.zs = depth + altitude
            else:
                flags |= FLAG_DROPOUT
        zc = depth + p["h_d"]
        dt = p["dt"]
        gain = (p["l0"], p["l1"], p["l2"])
        fp_p = (p["V_d"], p["c_w"], p["c_ww"], p["c_q"])
        eta = observer1_step(self.eta, self.q_prev, zc, 1.0, gain, fp_p, dt,
                             int(p["newton_steps"]), p["theta_est_max"])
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


@dataclass(frozen=True)
class PIDTuning:
    """Gains of the successive-loop altitude hold (see :class:`PIDController`).

    Attributes
    ----------
    tau_seabed : float
        Time constant (s) of the first-order low-pass on the measured seabed
        depth (altimeter noise 0.1 m at 10 Hz).
    tau_depth : float
        Time constant (s) of the first-order low-pass on the depth sensor
        (noise 0.05 m at 100 Hz), the usual pressure-sensor filter.
    Kp, Ki, Kd : float
        Outer depth loop: ``theta_c = Kp e + Ki int e + Kd de/dt`` (rad/m,
        rad/(m s), rad s/m) with ``e = depth - target`` (positive too deep,
        so a positive pitch command, nose up, climbs).
    tau_d : float
        Time constant (s) of the low-pass on the error derivative.
    K_theta : float
        Inner pitch loop ``q_ref = K_theta (theta_c - theta)`` (1/s).
    theta_max_deg : float or None
        Pitch command limit (deg); ``None`` uses ``limits.theta_max_deg``.
    int_max : float
        Anti-windup clamp on ``Ki int e`` (rad).
    gate : float
        Glitch gate (m): a seabed sample farther than this from the filtered
        value is rejected, unless three in a row are (then accepted, as
        ArduSub's rangefinder glitch filter does).
    """

    tau_seabed: float = 0.1
    tau_depth: float = 0.45
    Kp: float = 2.0
    Ki: float = 0.02
    Kd: float = 6.0
    tau_d: float = 5.6
    K_theta: float = 2.0
    theta_max_deg: float | None = None
    int_max: float = 0.3
    gate: float = 3.0


#: The tuning used by default; how it was chosen: :data:`PID_TUNING_NOTE`.
PID_DEFAULTS = PIDTuning()

PID_TUNING_NOTE = (
    "Grid search (4 rounds, ~3600 candidates) over tau_seabed, tau_depth, Kp, Ki, Kd, tau_d "
    "and K_theta, each candidate run on the sinusoid (paper_sinusoid limits, pitch command "
    "limit 60 deg) and on the Portsmouth transect (paper_real, 45 deg), t_f = 500 s, window "
    "[250, 500] s, both nominal and with the disturbed scenario (Scenario.from_config, seed 1). "
    "Objective: the sum of log e_ss_inf over the four runs. Fairness constraint: in the "
    "disturbed runs the q_ref activity (mean |dq_ref/dt|) and the fraction of time q_ref is "
    "saturated must not exceed the regulator's in the same run (sinusoid 6.4 rad/s^2 / 33 %, "
    "Portsmouth 10.7 rad/s^2 / 14 %), and nominally no more saturation than the regulator "
    "(9 % / 0 %); without it the best candidates chatter bang-bang on the noise. "
    "Ki = 0.02 kept (it costs ~3 %) for a real vehicle's buoyancy and current bias."
)

#: Order of the ``pid`` controller's parameter vector (C core and Python).
PID_FIELDS = (
    "V_d", "h_d", "dt", "tau_seabed", "tau_depth", "Kp", "Ki", "Kd", "tau_d", "K_theta",
    "theta_max", "q_max", "u_max", "altitude_max", "int_max", "gate",
)


def pid_params(cfg: Config, tuning: PIDTuning | None = None) -> dict[str, float]:
    """Parameters of the ``pid`` controller."""
    t = tuning or PID_DEFAULTS
    th_max = t.theta_max_deg if t.theta_max_deg is not None else cfg.limits.theta_max_deg
    d = {k: v for k, v in asdict(t).items() if k != "theta_max_deg"}
    d.update({
        "V_d": cfg.mission.V_d, "h_d": cfg.mission.h_d, "dt": cfg.sampling.dt_control,
        "theta_max": math.radians(th_max), "q_max": cfg.limits.q_max,
        "u_max": cfg.limits.u_max, "altitude_max": cfg.limits.altitude_max,
    })
    return {k: float(d[k]) for k in PID_FIELDS}


def pid_param_vector(p: dict[str, float]) -> np.ndarray:
    """The ``pid`` parameters as the flat array the C core reads."""
    return np.array([p[k] for k in PID_FIELDS], dtype=float)


class PIDController:
    """Successive-loop altitude hold (the conventional baseline).

    Per control period::

        on a fresh, valid, non-glitch altimeter sample:
            zs_f += a (depth + altitude - zs_f),  a = dt_alt / (tau_seabed + dt_alt)
        z_f   += c (depth - z_f),  c = dt / (tau_depth + dt)
        e      = z_f - (zs_f - h_d)                        (positive: too deep)
        de_f  += b ((e - e_prev) / dt - de_f),  b = dt / (tau_d + dt)
        I     += Ki e dt  (clamped to int_max; frozen while theta_c saturates
                           in the direction of e: anti-windup)
        theta_c = sat(Kp e + I + Kd de_f, theta_max)
        q_ref   = sat(K_theta (theta_c - theta), q_max),   u_ref = V_d

    ``theta`` is the measured pitch (:meth:`set_pitch`). ``dt_alt`` is the
    time since the previous accepted sample.
    """

    uses_pitch = True

    def __init__(self, params: dict[str, float]) -> None:
        self.p = dict(params)
        self.theta = 0.0
        self.zs = 0.0
        self.zf = 0.0
        self.integ = 0.0
        self.e_prev = 0.0
        self.de = 0.0
        self.glitches = 0
        self.since = 0.0

    def set_pitch(self, theta: float) -> None:
        """The attitude sensor's pitch (rad) for the coming step."""
        self.theta = theta

    def seabed_estimate(self) -> float:
        """The held seabed depth the law uses (m), as the C core logs it."""
        return self.zs

    def init(self, depth: float, altitude: float) -> None:
        """Start the filters at the first measurements."""
        p = self.p
        ok = altitude_valid(altitude, p["altitude_max"])
        self.zs = depth + altitude if ok else depth + p["h_d"]
        self.zf = depth
        self.integ = 0.0
        self.e_prev = depth - (self.zs - p["h_d"])
        self.de = 0.0
        self.glitches = 0
        self.since = 0.0

    def step(self, depth: float, altitude: float, fresh: int) -> tuple[float, float, int]:
        """One control period; returns ``(u_ref, q_ref, flags)``."""
        p = self.p
        dt = p["dt"]
        flags = 0
        self.since += dt
        if fresh:
            if altitude_valid(altitude, p["altitude_max"]):
                zs = depth + altitude
                if abs(zs - self.zs) > p["gate"] and self.glitches < 3:
                    self.glitches += 1
                    flags |= FLAG_GLITCH
                else:
                    self.glitches = 0
                    a = self.since / (p["tau_seabed"] + self.since)
                    self.zs += a * (zs - self.zs)
                    self.since = 0.0
            else:
                flags |= FLAG_DROPOUT
        self.zf += dt / (p["tau_depth"] + dt) * (depth - self.zf)
        e = self.zf - (self.zs - p["h_d"])
        b = dt / (p["tau_d"] + dt)
        self.de += b * ((e - self.e_prev) / dt - self.de)
        self.e_prev = e
        th_max = p["theta_max"]
        unsat = p["Kp"] * e + self.integ + p["Kd"] * self.de
        if not ((unsat >= th_max and e > 0.0) or (unsat <= -th_max and e < 0.0)):
            self.integ = _sat(self.integ + p["Ki"] * e * dt, p["int_max"])
        th_c = _sat(p["Kp"] * e + self.integ + p["Kd"] * self.de, th_max)
        qr = p["K_theta"] * (th_c - self.theta)
        q = _sat(qr, p["q_max"])
        if q != qr:
            flags |= FLAG_Q_SAT
        u = _sat(p["V_d"], p["u_max"])
        return u, q, flags
