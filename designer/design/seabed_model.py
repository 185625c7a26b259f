"""The stated stochastic seabed model (``[seabed]``) and the Kalman filter's noises
that follow from it (issue 20, item 1; equations: ``docs/seabed-model.md``).

All processes run in the distance travelled ``x`` (m); the vehicle covers
``V_d dt`` per control period, so a random walk of intensity ``w`` (per sqrt(m))
adds the variance ``w^2 V_d dt`` per period:

* the mean depth ``xi_0``: a random walk, ``mean_walk`` (m/sqrt(m));
* each harmonic ``i`` (1-based) of the exo-system, both coefficients: a random walk
  ``harmonic_walk / i`` reverting to zero at ``harmonic_reversion`` per metre (a
  first-order Gauss-Markov process in ``x``): ``Phi``'s harmonic blocks are damped by
  ``rho = exp(-harmonic_reversion V_d dt)``;
* the local slope: a random walk ``slope_walk`` (1/sqrt(m)), the plane's slope ``s``,
  the exo-state's last element (``xi_0' = s`` in ``x``: planes meeting at breaks); the
  slope below the vehicle is ``s + sum_i Omega_i xi_b,i``; ``slope_walk = 0``: no slope
  process, no plane;
* the roughness ``r(x)``, the relief the regulator rides over: above both the
  exo-system's band, ``(N + 1/2) 2 pi / T_x``, and the wavenumber ``omega_cl / V_d`` of
  the vehicle's closed-loop bandwidth (the modulus of the slowest eigenvalue of
  ``A_p + B_p K``: relief the closed loop cannot follow whatever the estimate says),
  ``k_lo`` the larger of the two; one-sided spectrum ``S(k) = C k^-beta`` on
  ``[k_lo, k_hi]``, variance

      ``sigma_r^2 = C (k_lo^(1 - beta) - k_hi^(1 - beta)) / (beta - 1)``
      (``C ln(k_hi / k_lo)`` at ``beta = 1``),

  taken as a first-order Gauss-Markov process in ``x`` of that variance and
  correlation length ``L = 1 / k_lo`` (most of a red spectrum's variance is at its
  lowest wavenumber). Sampled every ``ds = V_d T_ping`` it is an AR(1) sequence of
  correlation ``a = exp(-ds / L)``; a Kalman filter that takes it as white noise must
  give it the variance with the same low-frequency density, the long-run variance
  of the AR(1) sequence: ``R_r = sigma_r^2 (1 + a) / (1 - a)``. Correlated samples
  carry the information of fewer independent ones, and this is that count.

The sensor's own errors (``[sensor]``, ``[disturbance]``) add in variance:
``sigma0^2 = R_r + noise_m^2 + noise_altitude^2 / 3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import Config


@dataclass(frozen=True)
class SeabedNoise:
    """The filter's noises, per control period.

    Attributes
    ----------
    q_dt : list of float
        Diagonal of ``Q dt`` of the exo-state ``[xi_0, xi_a1, xi_b1, ...]`` (m^2).
    rho : float
        Damping of each harmonic block of ``Phi`` over one period (-).
    tracker : bool
        The model has a slope process, and so a slope tracker.
    trk_q_dt : list of float
        The tracker's ``Q dt``: depth (m^2), slope (-).
    k_lo : float
        Bottom of the roughness band (rad/m).
    roughness_var : float
        ``sigma_r^2`` (m^2).
    roughness_len : float
        ``L`` (m).
    roughness_r : float
        ``R_r`` (m^2), the roughness's share of the measurement noise.
    """

    q_dt: list[float]
    rho: float
    tracker: bool
    k_lo: float
    roughness_var: float
    roughness_len: float
    roughness_r: float


def exo_band_top(N: int, T_x: float) -> float:
    """``k_lo = (N + 1/2) 2 pi / T_x`` (rad/m): where the exo-system's band ends."""
    return (int(N) + 0.5) * 2.0 * math.pi / float(T_x)


def closed_loop_bandwidth(cfg: Config) -> float:
    """The vehicle's closed-loop bandwidth (rad/s): the modulus of the slowest eigenvalue
    of ``A_p + B_p K`` (design notes, item 2; eq. 11's gain ``K`` of the design)."""
    from ..model import build_model  # here: the model imports the configuration
    from .gains import design_gains

    model = build_model(cfg)
    K = np.asarray(design_gains(cfg, model).K, dtype=float).reshape(1, -1)
    eig = np.linalg.eigvals(np.asarray(model.A_p, dtype=float)
                            + np.asarray(model.B_p, dtype=float).reshape(-1, 1) @ K)
    return float(np.min(np.abs(eig)))


def ride_over_wavenumber(cfg: Config, N: int | None = None, T_x: float | None = None
                         ) -> float:
    """``k_lo`` (rad/m): the bottom of the relief the regulator rides over, the larger of
    the exo-system's band top :func:`exo_band_top` and the wavenumber of the vehicle's
    closed-loop bandwidth at ``V_d``, ``omega_cl / V_d`` (relief the closed loop cannot
    follow, whatever the estimate). ``N`` and ``T_x`` replace ``cfg.exo``'s (a tune
    candidate's exo-system on the base's vehicle and ``K``)."""
    return max(exo_band_top(cfg.exo.N if N is None else N,
                            cfg.exo.T_x if T_x is None else T_x),
               closed_loop_bandwidth(cfg) / float(cfg.mission.V_d))


def power_law_variance(C: float, beta: float, k_lo: float, k_hi: float) -> float:
    """Variance (m^2) of the one-sided spectrum ``C k^-beta`` over ``[k_lo, k_hi]``."""
    if C == 0.0 or not k_hi > k_lo:
        return 0.0
    if abs(beta - 1.0) < 1e-12:
        return float(C * math.log(k_hi / k_lo))
    e = 1.0 - beta
    return float(C * (k_hi ** e - k_lo ** e) / e)


def equivalent_white_variance(var: float, length: float, ds: float) -> float:
    """The variance a white-noise filter gives a Gauss-Markov sequence of variance
    ``var`` (m^2), correlation length ``length`` (m), sampled every ``ds`` (m): the
    long-run variance ``var (1 + a) / (1 - a)``, ``a = exp(-ds / length)``."""
    if var == 0.0:
        return 0.0
    a = math.exp(-ds / length)
    return float(var * (1.0 + a) / (1.0 - a))


def seabed_noise(cfg: Config, dt: float, ping_s: float) -> SeabedNoise:
    """The filter's noises from ``cfg.seabed`` (see the module docstring).

    Parameters
    ----------
    cfg : Config
        The design (``[seabed]``, ``[exo]``, ``mission.V_d``).
    dt : float
        Control period (s).
    ping_s : float
        Interval between the samples the filter takes (s).
    """
    sb = cfg.seabed
    N = int(cfg.exo.N)
    V_d = float(cfg.mission.V_d)
    dx = V_d * dt  # m per control period
    slope_var = float(sb.slope_walk) ** 2 * dx  # slope variance per period (-)
    q_dt = [float(sb.mean_walk) ** 2 * dx]
    for i in range(N):
        q_h = (float(sb.harmonic_walk) / (i + 1)) ** 2 * dx
        q_dt += [q_h, q_h]
    tracker = bool(sb.slope_walk > 0.0)
    if tracker:
        q_dt.append(slope_var)  # the plane's slope, the exo-state's last element
    k_lo = ride_over_wavenumber(cfg)
    var = power_law_variance(float(sb.roughness_c), float(sb.roughness_beta), k_lo,
                             float(sb.roughness_k_hi))
    length = 1.0 / k_lo
    return SeabedNoise(
        q_dt=q_dt,
        rho=math.exp(-float(sb.harmonic_reversion) * dx),
        tracker=tracker,
        k_lo=k_lo,
        roughness_var=var,
        roughness_len=length,
        roughness_r=equivalent_white_variance(var, length, V_d * float(ping_s)),
    )


__all__ = ["SeabedNoise", "closed_loop_bandwidth", "equivalent_white_variance", "exo_band_top",
           "power_law_variance", "ride_over_wavenumber",
           "seabed_noise"]
