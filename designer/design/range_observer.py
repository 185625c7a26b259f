"""The echo-sounder path of the controller (``bf_step_range``): its parameters.

A real echo sounder is fixed to the hull and reports a range ``r`` along its
beam, some time after its ping (design notes, item 15). With the pitch
``theta_p`` and depth ``z_p`` at the ping, the mount angle ``mu`` and the
answering direction ``phi`` (``theta_p + mu`` for a narrow beam), the echo comes
from the seabed point

    ``Delta = r sin(phi)`` ahead of the vehicle at the ping, at depth
    ``z_p + r cos(phi)``,

that is ``d = Delta - V_d tau`` ahead of the vehicle now (``tau``: the sample's
age). The exo-system (6) predicts the seabed ``d`` ahead as ``F exp(S d / V_d) xi``
(a rotation of each harmonic pair by ``Omega_i d``), so the sample is a
measurement with the time-varying output row ``H(d) = F exp(S d / V_d)``, not of
``F xi``. The seabed observer is the discrete Kalman filter of the exo-system with
that row:

* predict every control period: ``xi <- Phi xi``, ``P <- Phi P Phi^T + Q dt``,
  ``Phi = exp(S dt)`` with each harmonic block damped by
  ``rho = exp(-seabed.harmonic_reversion V_d dt)`` (``rho`` times the rotation by
  ``Omega_i V_d dt``; the mean depth is not damped);
* update on a valid sample: ``nu = z_pt - H xi``, ``s = H P H^T + sigma(r)^2``,
  ``k = P H^T / s``, ``xi <- xi + k nu``, ``P <- P - s k k^T``.

The process noise ``Q`` comes from the seabed the design covers (each harmonic
amplitude may wander by a fraction of its box over one horizon, the state that
carries the slope below the vehicle and the mean depth, with the altitude as its
scale, by gains of their own, :class:`~bottomfollow.designer.config.RangeObserver`),
the measurement noise from the sensor's figures, so neither gain is placed by hand
and altimeter noise is weighed against the seabed it can hide. A wide beam answers
first from the point of the cone nearest to the vehicle: over a locally plane seabed
of slope ``s = dz_s/dx`` the normal ``-atan(s)`` clamped to the cone; the filter's
own slope estimate at the axis point gives it. The pitch error adds
``r (|sin phi| + |s| cos phi) sigma_theta`` to the range noise the filter assumes.

Two more terms (design notes, item 15): the speed scale ``delta`` (the seabed passes
at ``V_d (1 + delta)``; the ground speed differs from ``V_d`` by the heave estimate's
error times ``sin theta``) is a state of the filter, an extended Kalman filter with
``xi <- Phi (I + delta dt S) xi``; and a side-lobe echo, not predicted (a
mispredicted lobe misplaces the echo by metres), adds the misplacement it would
have to the sample's variance wherever a lobe may be heard. Left over: the curvature
of the seabed across the footprint (the nearest point of a curved seabed is not that
of its tangent plane) and the error of the slope estimate, both of second order in
the beam width.

This module computes the constants (plain data, from the design's ``[sensor]``
and ``[range_observer]``); :mod:`bottomfollow.designer.controller.reference` and
``bf_controller.c.jinja`` run the same operations.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg

from ..config import Config
from ..config.parameters import constant
from ..instruments import from_config, history_length, ping_steps
from ..regulator import linear_regulator
from .clearance import slope_bound
from .seabed_model import seabed_noise

#: Floor of the covariance's diagonal (m^2): keeps it positive in single precision
#: (value and reason: designer/config/parameters.py).
P_MIN = constant("P_MIN")
#: Slowest ping rate (Hz) the estimator covers (issue 19 item 2: 1 to 20 Hz): a
#: correction is spread over the interval since the last accepted sample, at most
#: ``1 / (SLOWEST_PING_HZ dt)`` control periods (``spread_max``).
SLOWEST_PING_HZ = constant("SLOWEST_PING_HZ")


def range_params(cfg: Config, S: np.ndarray, dt: float) -> dict[str, Any]:
    """The constants of the echo-sounder path (units in the keys' comments).

    Parameters
    ----------
    cfg : Config
        The design's configuration (``[sensor]``, ``[range_observer]``, exo-system,
        box, mission).
    S : ndarray, shape (2N+1, 2N+1)
        The exo-system matrix of eq. (6).
    dt : float
        Control period (s).

    Returns
    -------
    dict
        ``vertical`` (the ideal altimeter: the range is the vertical altitude),
        ``mount``, ``half_beam`` (rad), ``range_max`` (m), ``two_over_c`` (s/m),
        ``delay`` (s), ``hist`` (``BF_HIST``), ``spread`` (control periods per ping of
        the design's rate, for the stability analysis), ``spread_max`` (the controller
        applies each Kalman correction over the periods since the last accepted
        sample, at most this many, so that the pings' steps in the estimate do not
        become steps of ``q_ref`` at any ping rate), ``Phi`` (``exp(S dt)`` with the
        harmonic blocks damped by ``exp(-seabed.harmonic_reversion V_d dt)``, row-major
        nested lists), ``q_dt`` (diagonal of ``Q dt``, m^2), ``p0`` (diagonal of the
        prior covariance at a (re)seed, m^2; docs/seabed-model.md, the prior),
        ``Omega`` (harmonic wavenumbers, rad/m), ``damp_m``
        (``seabed.harmonic_reversion``, 1/m: the damping of the harmonics per metre the
        sample lies ahead or behind, as in ``Phi``),
        ``sigma0`` (m), ``sigma_rel`` (-), ``floor_sigmas``, ``gate_sigmas``,
        ``sigma_pitch`` (rad: the pitch the echo is placed with), ``rot_dt``
        (``Omega_i V_d dt``, rad: the blocks of ``dt S``), ``speed_p0`` and
        ``speed_q_dt`` (initial variance and process noise per period of the speed
        scale ``delta``, -), ``speed_max`` (bound of ``|delta|``), ``sidelobe``
        (rad; 0: none) and ``lobe_reach`` (rad: a lobe may answer within it of the
        seabed normal); ``tracker`` (the plane's slope is the exo-state's last element),
        ``n_kf`` (the exo-state's length with it: 2N + 2, else 2N + 1) and
        ``trk_shrink2`` (``tracker_shrink^2``: the law's slope ``s^3 / (s^2 +
        trk_shrink2 P_ss)``; 0: ``s``). ``Phi``, ``q_dt`` and ``p0`` have ``n_kf``
        entries.
    """
    sensors = from_config(cfg)
    e = sensors.echo
    N = int(cfg.exo.N)
    n = 2 * N + 1
    V_d = float(cfg.mission.V_d)
    T_x = float(cfg.exo.T_x)
    Omega = [2.0 * math.pi * (i + 1) / T_x for i in range(N)]
    ro = cfg.range_observer
    hw = float(cfg.half_width)
    rate = V_d / T_x  # horizons per second (1/s)
    spread = ping_steps(sensors, float(cfg.sampling.dt_altimeter), dt)
    # Q, the harmonics' reversion, the plane's slope and the roughness's share of R: the
    # stated seabed model ([seabed], docs/seabed-model.md)
    noise = seabed_noise(cfg, dt, spread * dt)
    rho = noise.rho
    rot_dt = [float(S[1 + 2 * i, 2 + 2 * i]) * dt for i in range(N)]  # blocks of dt S (rad)
    Phi = np.eye(n)
    for i, w in enumerate(rot_dt):
        a, b = 1 + 2 * i, 2 + 2 * i
        Phi[a, a] = rho * math.cos(w)
        Phi[a, b] = rho * math.sin(w)
        Phi[b, a] = -(rho * math.sin(w))
        Phi[b, b] = rho * math.cos(w)
    q_dt = list(noise.q_dt)
    if noise.tracker:
        # the plane's slope s (the exo-state's last element): xi_0' = s in x, so
        # xi_0 gains V_d dt s per period (docs/seabed-model.md)
        Phi = np.pad(Phi, ((0, 1), (0, 1)))
        Phi[n, n] = 1.0
        Phi[0, n] = V_d * dt
    # the prior at a (re)seed: the mean depth within the design's amplitude; each
    # harmonic coefficient within the box (harmonic i: 1/i of it), or the seabed
    # model's stationary variance q / (1 - rho^2) where the harmonics revert and that
    # is smaller (docs/seabed-model.md)
    p0 = [float(cfg.exo.amplitude) ** 2]
    for i in range(N):
        hw_i = hw / (i + 1)
        for q in q_dt[1 + 2 * i:3 + 2 * i]:
            p0.append(min(hw_i * hw_i, q / (1.0 - rho * rho)) if rho < 1.0 else hw_i * hw_i)
    if noise.tracker:
        # the slope, a random walk with no stationary spread: uniform within the
        # guarantee's bound (+/- slope_max: std slope_max / sqrt 3) unless given
        p0.append(tracker_slope_sigma(cfg) ** 2)
    pencil = e.n_rays == 1
    # the direction the echo is placed with: the observer's pitch estimate without
    # an AHRS; with one, its noise and bias, never less than the answering-direction
    # model's own error (the seabed's curvature over the footprint)
    sigma_pitch = math.radians(ro.pitch_sigma_deg)
    if sensors.ahrs_available:
        sigma_pitch = math.radians(ro.direction_sigma_deg)
        if sensors.ahrs is not None:
            sigma_pitch = max(sigma_pitch, math.radians(math.hypot(
                sensors.ahrs.pitch_noise_deg, sensors.ahrs.pitch_bias_deg)))
    return {
        "vertical": bool(e.vertical),
        "ahrs_available": bool(sensors.ahrs_available),
        "mount": 0.0 if e.vertical else math.radians(e.mount_deg),
        "half_beam": 0.0 if (e.vertical or pencil) else 0.5 * math.radians(e.beam_deg),
        "range_max": float(e.max_range_m),
        "two_over_c": 0.0 if math.isinf(e.sound_speed_mps) else 2.0 / e.sound_speed_mps,
        "delay": float(e.processing_delay_s),
        "hist": history_length(sensors, dt),
        "spread": spread,
        "spread_max": max(1, int(round(1.0 / (SLOWEST_PING_HZ * dt)))),
        "Phi": np.asarray(Phi, dtype=float).tolist(),
        "q_dt": q_dt,
        "p0": p0,
        "Omega": Omega,
        # the harmonics' reversion per metre ahead (1/m): the row of a sample d ahead is
        # the prediction's own, exp(-damp_m |d|) on each harmonic (design notes, item 17)
        "damp_m": float(cfg.seabed.harmonic_reversion),
        # independent noises add in variance: the roughness (correlated, as its long-run
        # variance), the instrument's constant part, the [disturbance] altitude noise
        # (uniform within its bound: std b/sqrt 3)
        "sigma0": math.sqrt(noise.roughness_r + e.noise_m ** 2
                            + cfg.disturbance.noise_altitude ** 2 / 3.0),
        "sigma_rel": float(e.noise_rel),
        "floor_sigmas": float(ro.floor_sigmas),
        "gate_sigmas": float(ro.gate_sigmas),
        "sigma_pitch": sigma_pitch,
        "p_min": P_MIN,
        # speed scale delta (design notes, item 15): exp(S dt (1 + delta)) ~ Phi (I + delta dt S)
        "rot_dt": rot_dt,
        "speed_p0": float(ro.speed_sigma) ** 2,
        "speed_q_dt": float(ro.speed_process_gain) * rate * dt,
        "speed_max": float(ro.speed_max),
        # side lobes (none: 0): an echo the lobe at the axis +/- sidelobe may give when
        # the seabed normal is within lobe_reach of it; not predicted, its misplacement
        # is added to the sample's variance
        "sidelobe": 0.0 if e.vertical else math.radians(e.sidelobe_deg),
        "lobe_reach": (math.radians(e.sidelobe_incidence_deg)
                       + constant("LOBE_REACH_SIGMAS") * sigma_pitch),
        # the dive keeps the cone's nearest ray this far inside the range's angle
        # (docs/capture.md): the direction noise's RANGE_KEEP_SIGMAS std
        "keep": constant("RANGE_KEEP_SIGMAS") * sigma_pitch,
        # the collocation box's half-width: a harmonic of at most this amplitude stays
        # in the box at every phase; a larger estimate is projected back onto it
        # (bf_spread, docs/seabed-model.md)
        "amp_max": hw,
        # the echo's dating error for the model test: the latency may be off the
        # design's by up to safety.latency_margin_s, uniform within it (std L / sqrt 3)
        "lat_sigma": float(cfg.safety.latency_margin_s) / math.sqrt(3.0),
        # the roughness's correlation length (m; 0: no roughness): the model test counts
        # correlated gated echoes as fewer independent ones (docs/seabed-model.md)
        "rough_len": float(noise.roughness_len) if noise.roughness_var > 0.0 else 0.0,
        # the plane's slope (the model's slope process, seabed.slope_walk): the
        # exo-state's last element, n_kf = 2N + 2; none: n_kf = 2N + 1
        "tracker": noise.tracker,
        "n_kf": n + (1 if noise.tracker else 0),
        "trk_shrink2": float(ro.tracker_shrink) ** 2,
    }


def steady_gain(rp: dict[str, Any], F: np.ndarray, h_d: float, dt: float
                ) -> tuple[np.ndarray, float]:
    """The steady-state Kalman gain of the echo-sounder path over one ping period, for a
    vertical echo from level flight at ``h_d`` (m) (``H = F``), with the constants ``rp``
    of :func:`range_params`: the gain ``k`` and the period ``T`` (s); ``k / T`` is the
    continuous-time gain it acts like. A state without process noise (a known constant
    of the seabed model) keeps the variance the covariance floor ``P_MIN`` gives it,
    so ``Q_T`` is no smaller than ``P_MIN`` (the Riccati equation of ``Q = 0`` on a
    rotation has no stabilising solution)."""
    n_ping = int(rp["spread"])
    T = n_ping * dt
    Phi_T = np.linalg.matrix_power(np.asarray(rp["Phi"]), n_ping)
    Q_T = np.diag(np.maximum(np.asarray(rp["q_dt"]) * n_ping, P_MIN))
    sigma = rp["sigma0"] + rp["sigma_rel"] * float(h_d)
    Fm = np.asarray(F, dtype=float).reshape(1, -1)
    P = scipy.linalg.solve_discrete_are(Phi_T.T, Fm.T, Q_T, np.array([[sigma * sigma]]))
    k = (P @ Fm.T / float((Fm @ P @ Fm.T)[0, 0] + sigma * sigma)).ravel()
    return k, T


def pitch_coupling(r: float, phi: float, slope: float) -> float:
    """``d(innovation) / d(pitch error)`` (m/rad) of an echo placed with a wrong pitch:
    the point moves by ``-r sin(phi)`` in depth and ``r cos(phi)`` along the track, where
    the seabed rises by ``slope r cos(phi)``: ``-r (sin phi + slope cos phi)``."""
    return -r * (math.sin(phi) + slope * math.cos(phi))


def tilt_coupling(h: float, a: float, slope: float) -> float:
    """``d(range) / d(pitch)`` (m/rad) of a pencil beam at ``a`` from the vertical over a
    plane of ``slope`` at the vertical distance ``h``: ``r = h / (cos a + slope sin a)``.
    What a controller that takes the range for the vertical altitude feeds back."""
    den = math.cos(a) + slope * math.sin(a)
    return -h * (-math.sin(a) + slope * math.cos(a)) / (den * den)


def echo_loop_margins(cfg: Config, model: Any, gains: Any) -> dict[str, Any]:
    """Stability of the pitch / range loop (design notes, item 15), linearised.

    The vehicle (``A_p``, ``B_p``), its observer (``L1``), the law (11c) with the
    linear regulator ``Pi``, ``Gamma`` and a seabed observer, with the autopilot
    ideal (``q = q_r``), closed through the measurement's dependence on the pitch
    at operating points over the envelope: pitch ``theta_0`` in ``+/- theta_env``
    and seabed slope ``s`` in ``+/- tan(theta_env)``:

    * ``range_no_ahrs``: ``bf_step_range`` without an AHRS, the Kalman gain as the
      continuous gain ``k / T``, the echo placed with ``eta_theta``: innovation
      ``+ pitch_coupling(r, phi, s) (eta_theta - theta)``;
    * ``range_ahrs``: the same with an AHRS (no coupling);
    * ``altitude_as_range``: ``bf_step`` fed the raw range as the vertical altitude
      (its own ``L2``): seabed channel ``+ tilt_coupling(h_d, theta_0 + mu, s)
      (theta - theta_0)``, the loop the issue measured on Bering.

    With the plane's slope in the filter's exo-state (``seabed.slope_walk > 0``), the
    ``range_*`` loops carry it in ``eta2`` (``xi_0' = V_d s``), and the law adds it to
    the first harmonic's slope with the shrinkage's slope ``0``, ``1`` or
    ``1.125`` (its range: ``d/ds s^3 / (s^2 + a)`` is within ``[0, 9/8]``); the worst
    of the three is reported.

    Returns the largest real part of the loop's eigenvalues (1/s) for each, and
    the operating point where it occurs; negative: stable at every point; for
    ``altitude_as_range`` also the smallest pitch at which it is unstable over a
    flat seabed (``flat_critical_pitch_deg``, None if none within the envelope).
    """
    n = int(model.n_xi)
    A = np.asarray(model.A_p, dtype=float)
    B = np.asarray(model.B_p, dtype=float).reshape(3, 1)
    S = np.asarray(model.S, dtype=float)
    F = np.asarray(model.F, dtype=float).reshape(1, n)
    Pi, Gam = linear_regulator(model)
    K = np.asarray(gains.K, dtype=float).reshape(1, 3)
    l1 = np.asarray(gains.L1, dtype=float)[:, 0].reshape(3, 1)
    l2 = np.asarray(gains.L2, dtype=float)[:, 1].reshape(n, 1)
    dt = float(cfg.sampling.dt_control)
    rp = range_params(cfg, S, dt)
    h = float(cfg.mission.h_d)
    trk = bool(rp["tracker"])
    nk = int(rp["n_kf"])
    V_d = float(cfg.mission.V_d)
    # the filter's exo-system: S with the plane's slope (xi_0' = V_d s in time)
    S_k = np.zeros((nk, nk))
    S_k[:n, :n] = S
    if trk:
        S_k[0, n] = V_d
    F_k = np.zeros((1, nk))
    F_k[:, :n] = F
    k, T = steady_gain(rp, F_k.ravel(), h, dt)
    mu = float(rp["mount"])
    lq = np.hstack([K, Gam - K @ Pi])  # q = K eta1 + (Gamma - K Pi) eta2
    omega = float(rp["Omega"][0])
    ib = 3 + 2  # column of xi_b (first harmonic) in lq

    def loop1(obs: np.ndarray, c_est: float, c_true: float, ff: float | None) -> float:
        # state [x_p, eta1, eta2]; seabed channel y - F eta2 with
        # y = c_est eta_theta + c_true theta (xi = 0: the loop, not the seabed)
        m_x = nk if obs.shape[0] == nk else n
        nn = 6 + m_x
        law = np.zeros((1, nn))
        law[:, 3:6 + n] = lq
        if ff is not None and m_x > n:  # the plane's slope (times ff) on the first harmonic
            law[0, 6 + n] = lq[0, ib] * ff / omega
        m = np.zeros((nn, nn))
        m[0:3, 0:3] = A
        m[0:3, :] += B @ law
        m[3:6, 3:6] = A
        m[3:6, :] += B @ law
        m[3:6, 0:1] += -l1  # d eta1 = f_p - L1 (z - eta_z), eq. (11a)
        m[3:6, 3:4] += l1
        Sx, Fx = (S_k, F_k) if m_x > n else (S, F)
        m[6:, 6:] = Sx - obs @ Fx
        m[6:, 5] += (obs * c_est).ravel()
        m[6:, 2] += (obs * c_true).ravel()
        return float(np.max(np.linalg.eigvals(m).real))

    def loop(obs: np.ndarray, c_est: float, c_true: float, ranged: bool = True) -> float:
        if not (trk and ranged):
            return loop1(obs, c_est, c_true, None)
        return max(loop1(obs, c_est, c_true, ff) for ff in (0.0, 1.0, 1.125))

    env = float(np.radians(cfg.limits.theta_max_deg - cfg.safety.pitch_margin_deg))
    thetas = np.linspace(-env, env, 9)
    slopes = np.tan(np.linspace(-env, env, 9))
    kc = (k / T).reshape(nk, 1)
    out: dict[str, Any] = {"range_ahrs": {"max_re": loop(kc, 0.0, 0.0)}}
    for key, obs in (("range_no_ahrs", kc), ("altitude_as_range", -l2)):
        worst, at = -math.inf, (0.0, 0.0)
        for th in thetas:
            for s in slopes:
                if key == "range_no_ahrs":
                    a = th + mu
                    r = h / max(math.cos(a) + s * math.sin(a), 0.1)
                    c = pitch_coupling(r, a, float(s))
                    v = loop(obs, c, -c)
                else:
                    v = loop(obs, 0.0, tilt_coupling(h, th + mu, float(s)), ranged=False)
                if v > worst:
                    worst, at = v, (float(np.degrees(th)), float(s))
        out[key] = {"max_re": worst, "at_pitch_deg": at[0], "at_slope": at[1]}
    crit: float | None = None  # over a flat seabed: the smallest pitch at which it goes unstable
    for th in np.linspace(0.0, env, 61):
        if loop(-l2, 0.0, tilt_coupling(h, float(th) + mu, 0.0), ranged=False) > 0.0:
            crit = float(np.degrees(th))
            break
    out["altitude_as_range"]["flat_critical_pitch_deg"] = crit
    out["kalman_gain"] = [float(v) for v in k]
    out["ping_period_s"] = T
    return out


def tracker_slope_sigma(cfg: Config) -> float:
    """The tracker's initial slope std (-): ``range_observer.tracker_slope_sigma``, else
    the guarantee's slope bound taken as uniform, ``slope_max / sqrt 3``
    (docs/seabed-model.md, the prior)."""
    given = cfg.range_observer.tracker_slope_sigma
    return slope_bound(cfg) / math.sqrt(3.0) if given is None else float(given)
