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
  ``Phi = exp(S dt)``;
* update on a valid sample: ``nu = z_pt - H xi``, ``s = H P H^T + sigma(r)^2``,
  ``k = P H^T / s``, ``xi <- xi + k nu``, ``P <- P - s k k^T``.

The process noise ``Q`` comes from the seabed the design covers (each harmonic
amplitude may wander by its box over one horizon, :class:`~bottomfollow.designer.
config.RangeObserver`), the measurement noise from the sensor's figures, so
neither gain is placed by hand and altimeter noise is weighed against the seabed
it can hide. A wide beam answers first from the point of the cone nearest to the
vehicle: over a locally plane seabed of slope ``s = dz_s/dx`` the normal
``-atan(s)`` clamped to the cone; the filter's own slope estimate at the axis
point gives it. Left over: side-lobe echoes over steep slopes (not predicted:
a mispredicted lobe misplaces the echo by metres; the innovation gate takes
them as outliers), the curvature of the
seabed across the footprint (the nearest point of a curved seabed is not that of
its tangent plane) and the error of the slope estimate, both of second order in
the beam width; the pitch error adds ``r (|sin phi| + |s| cos phi) sigma_theta``
to the range noise the filter assumes.

This module computes the constants (plain data, from the design's ``[sensor]``
and ``[range_observer]``); :mod:`.reference` and ``bf_controller.c.jinja`` run
the same operations.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bottomfollow.designer.config import Config
from bottomfollow.designer.instruments import from_config, history_length, ping_steps

#: Floor of the covariance's diagonal (m^2): keeps it positive in single precision.
P_MIN = 1.0e-9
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
        ``delay`` (s), ``hist`` (``BF_HIST``), ``spread`` (control periods per ping:
        each Kalman correction is applied over that many, so that the pings' steps
        in the estimate do not become steps of ``q_ref``), ``Phi`` (``exp(S dt)``, row-major
        nested lists), ``q_dt`` (diagonal of ``Q dt``, m^2), ``p0`` (diagonal of the
        initial covariance, m^2), ``Omega`` (harmonic wavenumbers, rad/m),
        ``sigma0`` (m), ``sigma_rel`` (-), ``floor_sigmas``, ``gate_sigmas``,
        ``sigma_pitch`` (rad: the pitch the echo is placed with).
    """
    sensors = from_config(cfg)
    e = sensors.echo
    N = int(cfg.exo.N)
    n = 2 * N + 1
    V_d = float(cfg.mission.V_d)
    T_x = float(cfg.exo.T_x)
    Omega = [2.0 * math.pi * (i + 1) / T_x for i in range(N)]
    Phi = np.eye(n)
    for i in range(N):
        a, b = 1 + 2 * i, 2 + 2 * i
        w = float(S[a, b]) * dt
        Phi[a, a] = math.cos(w)
        Phi[a, b] = math.sin(w)
        Phi[b, a] = -math.sin(w)
        Phi[b, b] = math.cos(w)
    ro = cfg.range_observer
    hw = float(cfg.half_width)
    rate = V_d / T_x  # horizons per second (1/s)
    q_dt = [ro.mean_process_gain * hw * hw * rate * dt]
    p0 = [float(cfg.exo.amplitude) ** 2]
    for i in range(N):
        hw_i = hw / (i + 1)
        q_dt += [ro.process_gain * hw_i * hw_i * rate * dt] * 2
        p0 += [hw_i * hw_i] * 2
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
        "spread": ping_steps(sensors, float(cfg.sampling.dt_altimeter), dt),
        "Phi": np.asarray(Phi, dtype=float).tolist(),
        "q_dt": q_dt,
        "p0": p0,
        "Omega": Omega,
        # independent noises add in variance: the floor, the instrument's constant
        # part, the [disturbance] altitude noise (uniform within its bound: std b/sqrt 3)
        "sigma0": math.sqrt(ro.sigma_min_m ** 2 + e.noise_m ** 2
                            + cfg.disturbance.noise_altitude ** 2 / 3.0),
        "sigma_rel": float(e.noise_rel),
        "floor_sigmas": float(ro.floor_sigmas),
        "gate_sigmas": float(ro.gate_sigmas),
        "sigma_pitch": sigma_pitch,

        "p_min": P_MIN,
    }
