"""The clearance layer: the pull-up capability of the design, computed once, offline.

Both entry points of the generated controller (``bf_step``, ``bf_step_range``)
end with a supervisory layer that keeps the vehicle at least ``[safety]
clearance_m`` above the seabed under stated assumptions (``docs/clearance.md``).
Each period it predicts the clearance that a maximum pull-up started now
would keep, and raises ``q_ref`` towards ``+q_max`` as that prediction nears
``clearance_m`` (a barrier; flag ``CLEARANCE``). This module computes the
prediction's model part from the design:

Pull-up model (the design's own): the vertical plane of eqs. (1), (2b) with the
heave model ``f_p`` of eq. (7) (:func:`..model.fp_parameters`), the surge at ``u_r``
of eq. (13) (the vehicle advances at ``V_d``), the pitch-rate autopilot of eq. (18)
(``q' = lambda_q (q_c - q)``) and a dead time ``tau``. At ``t = 0`` the vehicle is
at pitch ``theta_0`` and, the worst case, turning down at ``q = -q_max`` with the
heave at rest (``w = 0``); during ``tau`` the command is still ``-q_max`` (within
the lower pitch envelope); then it is the pull-up ``q_c = min(q_max, k_env
(theta_env - theta))`` (``q_max``, capped by the pitch envelope exactly as the law
caps it). The seabed ahead rises at a slope ``s`` from the point below the vehicle;
the table spans the pitch and ``s`` (:func:`slope_grid`), and the online part picks
``s`` from the estimate and the bound ``slope_max``. The altitude lost is
``loss(theta_0) = max_t (s (x(t) - x_0) + z(t) - z_0)`` (m, depth positive down),
integrated by RK4 at 10 ms for 5 s, then 50 ms (within 2 cm of 1 ms throughout) over
``HORIZON_S``. The table's steepest rise is ``tan(RISE_HI theta_env)``; a
``slope_max`` beyond it is refused (exit 2, ``safety.slope_max``).

Dead time ``tau = dt``: the command acts one control period late.

Latency: the seabed information may be ``latency_margin_s`` (``L``) older than the
design assumes (the echo sounder's latency off by up to that much, issue 19
item 2). The seabed below may then have risen ``s V_d L`` more than the estimate
knows, and an echo placed with the depth of the wrong instant is off by the
vehicle's depth change over ``L``: the online prediction subtracts ``(s V_d +
|z'|) L`` with ``z' = -u_r sin theta + eta_w cos theta`` (eq. 1b on the estimates).

Online (C and :mod:`..controller.safety`), with the pitch ``theta`` (the
AHRS's, else ``eta_theta``)::

    clr = (z_low - depth) - loss(theta) - s V_d dt min(age, outage_steps)
          - (s V_d + |z'|) L
    q_ref >= q_max (1 - 2 (clr - clearance_m) / band)

``z_low``: the seabed below, lowered by ``floor_sigmas`` standard deviations
(``bf_step_range``: ``F eta2 - k sqrt(F P F^T)``; ``bf_step``: the held
altimeter sample, which is a measurement); ``age``: control periods since the
last valid sample (the seabed may have risen at ``s`` since; beyond the outage
time the outage mode climbs instead). ``band`` (m): the layer starts raising
``q_ref`` when the predicted clearance is within ``band`` of ``clearance_m``, and
commands the full pull-up at ``clearance_m``; ``band = loss(0)``, the altitude a
pull-up from level flight loses (at least ``BAND_MIN_M``), so the layer has
released completely once the vehicle has one level pull-up of margin. It is
continuous in the prediction: no switching, hence no chattering between the
law and the pull-up.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np

from .. import cache as disk_cache
from ..config import Config, ConfigError
from ..config.parameters import constant
from ..instruments import from_config
from ..model import fp_parameters

#: Bound (deg) of the controller's pitch estimate (at least ``limits.theta_max_deg``);
#: the loss table spans it (value and reason: designer/config/parameters.py).
THETA_EST_MAX_DEG = constant("THETA_EST_MAX_DEG")
#: Points of the loss table over the pitch (uniform in ``[-theta_est_max, theta_est_max]``).
N_THETA = 33
#: Rise slopes of the table (``N_SLOPE`` points over ``[-tan theta_env, tan(RISE_HI
#: theta_env)]``): the steepest rise covered leaves a fifth of the envelope's pitch to
#: outrun it (beyond, the table's last row is used: not covered).
N_SLOPE = 17
RISE_HI = constant("CLEARANCE_RISE_FRACTION")
#: Integration step (s) and horizon (s) of the pull-up.
DT_PULLUP = 1.0e-2
HORIZON_S = 120.0
#: After ``FINE_S`` (the pull-up's fast part, the autopilot at ``lambda_q``) the slow heave
#: settles: the step grows ``COARSE`` times.
FINE_S = 5.0
COARSE = 5
#: A run has climbed away once this far (m) below its worst point and still gaining.
RELEASE_M = 0.5
#: Smallest band (m) over which the barrier releases (a floor for the degenerate case
#: of a zero-loss level pull-up: the barrier's slope stays finite).
BAND_MIN_M = 0.05


def default_clearance(cfg: Config) -> float:
    """``[safety] clearance_m`` when not given: ``0.4 h_d`` (docs/clearance.md)."""
    return 0.4 * float(cfg.mission.h_d)


def default_slope(cfg: Config) -> float:
    """``[safety] slope_max`` when not given: ``tan(theta_max / 2)`` (docs/clearance.md)."""
    return math.tan(0.5 * math.radians(float(cfg.limits.theta_max_deg)))


def slope_bound(cfg: Config) -> float:
    """The guarantee's seabed slope bound (-): ``[safety] slope_max``, else
    :func:`default_slope`."""
    sf = cfg.safety
    return default_slope(cfg) if sf.slope_max is None else float(sf.slope_max)


def pullup_loss(theta0: Any, *, V_d: float, fp: list[float], q_max: float, lam_q: float,
                theta_env: float, k_env: float, u_max: float, slope: Any, tau: float,
                dt: float = DT_PULLUP, horizon: float = HORIZON_S) -> np.ndarray:
    """Altitude (m) a maximum pull-up from pitch ``theta0`` loses against a seabed rising
    at ``slope`` (module docstring); ``inf`` where it does not outrun the slope in ``horizon``.

    Parameters
    ----------
    theta0 : float or array
        Initial pitch (rad, nose up); one loss per value.
    V_d : float
        Horizontal speed (m/s).
    fp : list of 4 floats
        :func:`..model.fp_parameters` (``[V_d, Z_w/m_w, Z_ww/m_w, m_u/m_w]``).
    q_max, lam_q, theta_env, k_env, u_max : float
        Pitch-rate limit (rad/s), autopilot bandwidth (1/s), envelope (rad), envelope
        gain (1/s), surge limit (m/s).
    slope : float or array
        Slope (rise over run, -) of the seabed ahead; an array pairs with ``theta0``.
    tau : float
        Dead time before the pull-up (s).

    Returns
    -------
    ndarray
        The loss per initial pitch (m). A run ends once it climbs away: past the dead
        time, turning up (``q >= 0``) or at the envelope, and ``RELEASE_M`` below its
        worst point while still gaining (the climb then only steepens towards the
        envelope, or holds it).
    """
    c_w, c_ww, c_q = fp[1], fp[2], fp[3]
    th0, sl = np.broadcast_arrays(np.atleast_1d(np.asarray(theta0, dtype=float)),
                                  np.asarray(slope, dtype=float))
    th0 = th0.copy()

    def rhs(s: np.ndarray, qc: np.ndarray) -> np.ndarray:
        w, th, q = s[2], s[3], s[4]
        sn, cs = np.sin(th), np.cos(th)
        u = np.clip((V_d - w * sn) / cs, -u_max, u_max)
        return np.array([u * cs + w * sn, -u * sn + w * cs,
                         c_q * u * q + c_w * w + c_ww * w * np.abs(w), q, lam_q * (qc - q)])

    s = np.array([np.zeros_like(th0), np.zeros_like(th0), np.zeros_like(th0), th0,
                  np.full_like(th0, -q_max)])
    worst = np.zeros_like(th0)
    done = np.zeros(th0.shape, dtype=bool)
    t = 0.0
    while t < horizon:
        h = dt if t < FINE_S else COARSE * dt
        qc = np.maximum(-q_max, k_env * (-theta_env - s[3])) if t < tau else \
            np.minimum(q_max, k_env * (theta_env - s[3]))
        k1 = rhs(s, qc)
        k2 = rhs(s + 0.5 * h * k1, qc)
        k3 = rhs(s + 0.5 * h * k2, qc)
        k4 = rhs(s + h * k3, qc)
        s = s + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        t = t + h
        lost = sl * s[0] + s[1]
        rate = sl * k4[0] + k4[1]
        worst = np.where(done, worst, np.maximum(worst, lost))
        steady = (s[4] >= 0.0) | (s[3] >= theta_env - 1.0e-3)
        done |= (t > tau) & steady & (lost < worst - RELEASE_M) & (rate < 0.0)
        if done.all():
            break
    return np.where(done, worst, np.inf)


def blind_zone(cfg: Config) -> dict[str, float]:
    """The beam's reach ahead at ``h_d`` in level flight, and how late it sees a step.

    ``lookahead_m = h_d tan(mount + beam / 2)``: the farthest seabed ahead of the
    vehicle the cone meets (0 for the ideal vertical altimeter); beyond it the
    seabed is the beam's blind zone. A step there is first seen ``lookahead_m /
    V_d`` s (``warning_s``) before the vehicle is over it.
    """
    sensors = from_config(cfg)
    e = sensors.echo
    h = float(cfg.mission.h_d)
    reach = 0.0 if e.vertical else math.radians(e.mount_deg + 0.5 * e.beam_deg)
    look = max(0.0, h * math.tan(reach))
    return {"lookahead_m": look, "warning_s": look / float(cfg.mission.V_d)}


def slope_grid(theta_env: float) -> np.ndarray:
    """The rise slopes of the loss table: ``[-tan theta_env, tan(RISE_HI theta_env)]``."""
    return np.linspace(-math.tan(theta_env), math.tan(RISE_HI * theta_env), N_SLOPE)


@cache
def _tables(key: tuple[Any, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The pitch grid, the slope grid, the loss over both (``(N_SLOPE, N_THETA)``) and the
    loss from level flight at the slope bound (cached: a design and its ``design.json``
    share one computation; and on disk, :mod:`..cache`, keyed by ``key`` and
    this module's source)."""
    V_d, fp, q_max, lam_q, theta_env, k_env, u_max, slope, tau, th_max = key
    kw = {"V_d": V_d, "fp": list(fp), "q_max": q_max, "lam_q": lam_q, "theta_env": theta_env,
          "k_env": k_env, "u_max": u_max, "tau": tau}

    def compute() -> dict[str, Any]:
        thetas = np.linspace(-th_max, th_max, N_THETA)
        slopes = slope_grid(theta_env)
        TH, SL = np.meshgrid(thetas, slopes)
        loss = pullup_loss(TH.ravel(), slope=SL.ravel(), **kw).reshape(TH.shape)
        return {"thetas": thetas, "slopes": slopes, "loss": loss,
                "loss0": float(pullup_loss(0.0, slope=slope, **kw)[0])}

    r = disk_cache.arrays("clearance", disk_cache.digest(disk_cache.source_text(__file__), key),
                          ("thetas", "slopes", "loss", "loss0"), compute)
    return r["thetas"], r["slopes"], r["loss"], float(r["loss0"])


def clearance_params(cfg: Config, dt: float) -> dict[str, Any]:
    """The clearance layer's compiled-in constants and the guarantee's figures, the loss
    table over the pitch estimate's range (``THETA_EST_MAX_DEG``, at least ``theta_max``).

    ``safety.slope_max`` below ``tan(RISE_HI theta_env)`` is checked by the
    configuration's validation.
    """
    sf = cfg.safety
    h_d = float(cfg.mission.h_d)
    V_d = float(cfg.mission.V_d)
    lim = cfg.limits
    clr = default_clearance(cfg) if sf.clearance_m is None else float(sf.clearance_m)
    slope = slope_bound(cfg)
    tau = dt
    theta_env = math.radians(float(lim.theta_max_deg) - float(sf.pitch_margin_deg))
    theta_est_max = math.radians(max(THETA_EST_MAX_DEG, float(lim.theta_max_deg)))
    key = (V_d, tuple(fp_parameters(cfg)), float(lim.q_max), float(cfg.autopilot.lambda_q),
           theta_env, float(sf.k_env), float(lim.u_max), slope, tau, float(theta_est_max))
    hi = math.tan(RISE_HI * theta_env)
    thetas, slopes, loss, loss0 = _tables(key)
    if not np.all(np.isfinite(loss)):  # pragma: no cover - RISE_HI keeps the climb ahead
        raise ConfigError("limits.theta_max_deg", "a pull-up at the pitch envelope does not "
                          f"outrun a rise of {hi:.4g}")
    band = max(BAND_MIN_M, loss0)
    bz = blind_zone(cfg)
    # a step met in level flight at h_d: the clearance left, less the pull-up loss,
    # plus what the vehicle climbs while the beam warns it (at most the warning time
    # at the climb rate of the envelope)
    lat = float(sf.latency_margin_s)
    climb = V_d * math.tan(theta_env) * max(0.0, bz["warning_s"] - tau - lat)
    step = max(0.0, h_d - clr - loss0 - slope * V_d * lat + climb)
    return {
        "clearance_m": clr,
        "slope_max": slope,
        "latency_margin_s": float(sf.latency_margin_s),
        "dead_time_s": tau,
        "theta0": float(thetas[0]),
        "inv_dtheta": float((N_THETA - 1) / (thetas[-1] - thetas[0])),
        "slope0": float(slopes[0]),
        "inv_dslope": float((N_SLOPE - 1) / (slopes[-1] - slopes[0])),
        "loss": np.asarray(loss, dtype=float).tolist(),
        "band_m": band,
        "slope_top": hi,
        "rise_per_step": slope * V_d * dt,
        "lat_rise": slope * V_d * float(sf.latency_margin_s),
        "loss_level_m": loss0,
        "largest_step_m": step,
        "lookahead_m": bz["lookahead_m"],
        "warning_s": bz["warning_s"],
    }


def clearance_summary(cp: dict[str, Any]) -> dict[str, Any]:
    """The ``design.json`` ``safety.clearance`` object: the guarantee and its assumptions."""
    return {
        "clearance_m": cp["clearance_m"],
        "slope_max": cp["slope_max"],
        "latency_margin_s": cp["latency_margin_s"],
        "dead_time_s": cp["dead_time_s"],
        "band_m": cp["band_m"],
        "loss_level_m": cp["loss_level_m"],
        "rise_table_max": cp["slope0"] + (N_SLOPE - 1) / cp["inv_dslope"],
        "largest_step_m": cp["largest_step_m"],
        "blind_zone": {"lookahead_m": cp["lookahead_m"], "warning_s": cp["warning_s"]},
        "assumptions": [
            "the seabed ahead rises from the point below the vehicle at a slope no steeper "
            "than slope_max above the estimated slope (plus floor_sigmas std), nor steeper "
            "than the larger of that estimate and slope_max",
            "a step higher than largest_step_m (h_d - clearance_m less the level pull-up loss) "
            "met beyond the beam's lookahead_m (its blind zone) cannot be guaranteed",
            "the echo sounder's latency is within latency_margin_s of the design's",
            "samples arrive at least every safety.outage_s (beyond: the outage climb)",
            "the seabed estimate is within floor_sigmas standard deviations below",
            "the vehicle follows the design model: heave f_p (eq. 7), first-order pitch-rate "
            "autopilot lambda_q (eq. 18), surge at u_r (eq. 13)",
        ],
    }
