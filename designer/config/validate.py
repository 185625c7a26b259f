"""Design configuration, the validation: every range and cross-field rule, once.

:func:`validate` checks a whole :class:`~.schema.Config` (the loader calls it, so
does :func:`~.load.default_config`); :func:`check_sensor_value` is the range rule
of one ``[sensor]`` field, shared with the sensor overrides of ``simulate``.

Every error is a :class:`~.schema.ConfigError` naming the field, on one line.
"""

from __future__ import annotations

import math
from typing import Any

from .parameters import constant
from .schema import SENSOR_NO_RETURN, CollocationMethod, Config, ConfigError, GainMode


def check_sensor_value(name: str, key: str, value: Any) -> None:
    """The range rule of one sensor field (``key``, see :class:`Sensor`); ``name`` is
    the field as the user wrote it (``sensor.beam_deg``).

    Raises
    ------
    ConfigError
        Naming ``name``: beam width outside ``(0, 90)`` deg, mount angle beyond
        +/-45 deg, ``n_rays`` outside ``[1, 101]``, an ``ahrs`` that is not a bool,
        a negative range, rate, latency, noise or probability, a probability above 1, a non-positive
        sound speed or rate, an unknown ``no_return``.
    """
    if key == "no_return":
        if value not in SENSOR_NO_RETURN:
            raise ConfigError(name, f"unknown value {value!r}; choose one of "
                              + ", ".join(repr(v) for v in SENSOR_NO_RETURN))
        return
    if key in ("rate_hz", "depth_rate_hz") and value is None:
        return  # the configuration's sampling period
    if key == "n_rays":
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 101:
            raise ConfigError(name, f"must be an integer in [1, 101] (1 = the axis ray only, "
                              f"a pencil beam), got {value!r}")
        return
    if key == "ahrs":
        if not isinstance(value, bool):
            raise ConfigError(name, f"expected true or false, got {value!r}")
        return
    if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
        raise ConfigError(name, f"expected a number, got {value!r}")
    v = float(value)
    if key == "beam_deg" and not 0.0 < v < 90.0:
        raise ConfigError(name, f"full beam width must be in (0, 90) deg, got {v:g}"
                          + (" (a pencil beam is n_rays = 1)" if v <= 0.0 else ""))
    if key == "mount_deg" and not abs(v) <= 45.0:
        raise ConfigError(name, f"mount angle must be within +/-45 deg, got {v:g}")
    if key == "sidelobe_deg" and not 0.0 <= v < 90.0:
        raise ConfigError(name, f"must be in [0, 90) deg (0 = no side lobe), got {v:g}")
    if key == "sidelobe_incidence_deg" and not 0.0 <= v <= 90.0:
        raise ConfigError(name, f"must be in [0, 90] deg, got {v:g}")
    if key in ("rate_hz", "depth_rate_hz", "sound_speed_mps", "max_range_m") and not v > 0.0:
        raise ConfigError(name, f"must be > 0, got {v:g}")
    if key in ("min_range_m", "processing_delay_s", "noise_m", "noise_rel", "outlier_m",
               "pitch_noise_deg", "depth_noise_m", "dropout_prob", "outlier_prob") and v < 0.0:
        raise ConfigError(name, f"must be >= 0, got {v:g}")
    if key in ("dropout_prob", "outlier_prob") and v > 1.0:
        raise ConfigError(name, f"is a probability, must be <= 1, got {v:g}")
    if key != "sound_speed_mps" and not math.isfinite(v):
        raise ConfigError(name, f"must be finite, got {v!r}")


def _positive(name: str, value: float) -> None:
    if value <= 0.0:
        raise ConfigError(name, f"must be > 0, got {value:g}")


def validate(cfg: Config) -> None:
    """Check every range and cross-field rule of ``cfg``.

    Raises
    ------
    ConfigError
        Naming the first offending field.
    """
    v = cfg.vehicle
    _positive("vehicle.mass", v.mass)
    if v.m_u <= 0:
        raise ConfigError("vehicle.X_udot", f"gives m_u = m - X_udot = {v.m_u:g} <= 0")
    if v.m_w <= 0:
        raise ConfigError("vehicle.Z_wdot", f"gives m_w = m - Z_wdot = {v.m_w:g} <= 0")
    if v.Z_w >= 0:
        raise ConfigError("vehicle.Z_w", f"heave damping must be < 0 (dissipative), got {v.Z_w:g}")
    if v.Z_ww > 0:
        raise ConfigError("vehicle.Z_ww", f"quadratic damping must be <= 0, got {v.Z_ww:g}")
    if abs(v.m_w - v.m_u) < 1e-9:
        raise ConfigError("vehicle.Z_wdot",
                          "m_u = m_w makes the zero dynamics singular (design notes, item 7)")
    _positive("mission.V_d", cfg.mission.V_d)
    _positive("mission.h_d", cfg.mission.h_d)
    lim = cfg.limits
    _positive("limits.u_max", lim.u_max)
    if lim.u_max < cfg.mission.V_d:
        raise ConfigError("limits.u_max", f"{lim.u_max:g} m/s is below V_d = {cfg.mission.V_d:g}")
    _positive("limits.q_max", lim.q_max)
    if not 0.0 < lim.theta_max_deg < 85.0:
        raise ConfigError("limits.theta_max_deg",
                          f"must be in (0, 85) deg, got {lim.theta_max_deg:g}")
    if lim.altitude_max <= cfg.mission.h_d:
        raise ConfigError("limits.altitude_max", "must exceed mission.h_d")
    e = cfg.exo
    if e.N < 1:
        raise ConfigError("exo.N", f"must be >= 1, got {e.N}")
    if e.N > 3:
        raise ConfigError("exo.N", f"at most 3 harmonics are supported, got {e.N}")
    _positive("exo.T_x", e.T_x)
    _positive("exo.amplitude", e.amplitude)
    c = cfg.collocation
    if c.half_width is not None:
        _positive("collocation.half_width", c.half_width)
    _positive("collocation.box_margin", c.box_margin)
    if cfg.half_width < e.amplitude:
        raise ConfigError(
            "collocation.half_width",
            f"box half-width {cfg.half_width:g} m does not contain the seabed amplitude "
            f"exo.amplitude = {e.amplitude:g} m",
        )
    if cfg.method is CollocationMethod.ORBIT and e.N != 1:
        raise ConfigError("collocation.method", "'orbit' needs exo.N = 1")
    if c.n_points is not None and not 3 <= c.n_points <= 64:
        raise ConfigError("collocation.n_points", f"must be in [3, 64], got {c.n_points}")
    if not 3 <= c.n_radial <= 64:
        raise ConfigError("collocation.n_radial", f"must be in [3, 64], got {c.n_radial}")
    if c.n_test < 1000:
        raise ConfigError("collocation.n_test", f"must be >= 1000, got {c.n_test}")
    if not 0 < c.tol < 1e-6:
        raise ConfigError("collocation.tol", f"must be in (0, 1e-6), got {c.tol:g}")
    g = cfg.gains
    if len(g.L2) != 2 * e.N + 1 and g.mode is GainMode.GIVEN and g.L2_poles is None:
        raise ConfigError(
            "gains.L2", f"has {len(g.L2)} rows but exo.N = {e.N} needs {2 * e.N + 1}; "
            "give L2 or use gains.mode = 'lqr'",
        )
    if g.mode is GainMode.GIVEN:
        if any(row[1] != 0.0 for row in g.L1):
            raise ConfigError("gains.L1",
                              "second column (seabed innovation) must be zero, eq. (11a)")
        if any(row[0] != 0.0 for row in g.L2):
            raise ConfigError("gains.L2", "first column (depth innovation) must be zero, eq. (11b)")
    if g.L2_poles is not None:
        if len(g.L2_poles) != 2 * e.N + 1:
            raise ConfigError("gains.L2_poles", f"needs 2N + 1 = {2 * e.N + 1} poles, "
                              f"got {len(g.L2_poles)}")
        if any(not p < 0.0 for p in g.L2_poles):
            raise ConfigError("gains.L2_poles", "poles must be negative reals (1/s)")
        if len(set(g.L2_poles)) != len(g.L2_poles):
            raise ConfigError("gains.L2_poles", "poles must be distinct (single-output "
                              "observer: each pole can be placed once)")
    for name in ("Q_K", "Q_L1"):
        if any(q < 0 for q in getattr(g, name)):
            raise ConfigError(f"gains.{name}", "weights must be >= 0")
    for name in ("R_K", "R_L1", "R_L2", "Q_L2"):
        _positive(f"gains.{name}", getattr(g, name))
    s = cfg.sampling
    for name in ("dt_control", "dt_altimeter", "dt_plant"):
        _positive(f"sampling.{name}", getattr(s, name))
    if s.dt_altimeter < s.dt_control:
        raise ConfigError("sampling.dt_altimeter", "must be >= sampling.dt_control")
    if s.dt_plant > s.dt_control:
        raise ConfigError("sampling.dt_plant", "must be <= sampling.dt_control")
    if not 1 <= s.newton_steps <= 10:
        raise ConfigError("sampling.newton_steps", f"must be in [1, 10], got {s.newton_steps}")
    _positive("autopilot.lambda_u", cfg.autopilot.lambda_u)
    _positive("autopilot.lambda_q", cfg.autopilot.lambda_q)
    d = cfg.disturbance
    for name in ("noise_depth", "noise_altitude", "b_u", "b_q"):
        if getattr(d, name) < 0:
            raise ConfigError(f"disturbance.{name}", "must be >= 0")
    sf = cfg.safety
    if sf.depth_error_max is not None:
        _positive("safety.depth_error_max", sf.depth_error_max)
    if not 0.0 <= sf.pitch_margin_deg < lim.theta_max_deg:
        raise ConfigError("safety.pitch_margin_deg", "must be in [0, limits.theta_max_deg)")
    if not 0.0 <= sf.pitch_margin_ahrs_deg < lim.theta_max_deg:
        raise ConfigError("safety.pitch_margin_ahrs_deg",
                          "must be in [0, limits.theta_max_deg)")
    for name in ("k_env", "gate_m", "outage_s", "outage_climb_m", "floor_m"):
        _positive(f"safety.{name}", getattr(sf, name))
    if sf.outage_s < s.dt_altimeter:
        raise ConfigError("safety.outage_s", "must be >= sampling.dt_altimeter")
    if not 0 <= sf.gate_max_reject <= 1000:
        raise ConfigError("safety.gate_max_reject", "must be in [0, 1000]")
    if sf.clearance_m is not None and not 0.0 < sf.clearance_m < cfg.mission.h_d:
        raise ConfigError("safety.clearance_m", f"must be in (0, mission.h_d = "
                          f"{cfg.mission.h_d:g}), got {sf.clearance_m:g}")
    tan_max = math.tan(math.radians(lim.theta_max_deg))
    if sf.slope_max is not None and not 0.0 < sf.slope_max < tan_max:
        raise ConfigError("safety.slope_max", f"must be in (0, tan(limits.theta_max_deg) = "
                          f"{tan_max:.4g}), got {sf.slope_max:g}")
    rise = constant("CLEARANCE_RISE_FRACTION")
    hi = math.tan(rise * math.radians(lim.theta_max_deg - sf.pitch_margin_deg))
    if sf.slope_max is not None and sf.slope_max >= hi:
        raise ConfigError("safety.slope_max", f"must be below tan({rise:g} theta_env) = "
                          f"{hi:.4g}, theta_env = limits.theta_max_deg - "
                          f"safety.pitch_margin_deg (the steepest rise a pull-up at the "
                          f"envelope outruns with margin), got {sf.slope_max:g}")
    if not 0.0 <= sf.latency_margin_s <= 5.0:
        raise ConfigError("safety.latency_margin_s",
                          f"must be in [0, 5] s, got {sf.latency_margin_s:g}")
    ro = cfg.range_observer
    for name in ("floor_sigmas", "gate_sigmas", "pitch_sigma_deg", "direction_sigma_deg"):
        _positive(f"range_observer.{name}", getattr(ro, name))
    if not 0.0 <= ro.tracker_shrink <= 100.0:
        raise ConfigError("range_observer.tracker_shrink",
                          f"must be in [0, 100], got {ro.tracker_shrink:g}")
    if ro.tracker_slope_sigma is not None and not 0.0 < ro.tracker_slope_sigma <= 10.0:
        raise ConfigError("range_observer.tracker_slope_sigma",
                          f"must be in (0, 10], got {ro.tracker_slope_sigma:g}")
    for name in ("speed_sigma", "speed_process_gain"):
        if not 0.0 <= getattr(ro, name) <= 1.0:
            raise ConfigError(f"range_observer.{name}", "must be in [0, 1], got "
                              f"{getattr(ro, name):g}")
    _seabed(cfg)
    if not 0.0 < ro.speed_max <= 0.5:
        raise ConfigError("range_observer.speed_max", f"must be in (0, 0.5], got {ro.speed_max:g}")


def _seabed(cfg: Config) -> None:
    """``[seabed]``: the stated seabed model (ranges: ``docs/parameters.md``)."""
    sb = cfg.seabed
    for name in ("mean_walk", "harmonic_walk", "slope_walk"):
        if not 0.0 <= getattr(sb, name) <= 1.0:
            raise ConfigError(f"seabed.{name}", f"must be in [0, 1], got {getattr(sb, name):g}")
    if not 0.0 <= sb.harmonic_reversion <= 1.0:
        raise ConfigError("seabed.harmonic_reversion",
                          f"must be in [0, 1] 1/m, got {sb.harmonic_reversion:g}")
    if not 0.0 <= sb.roughness_c <= 10.0:
        raise ConfigError("seabed.roughness_c", f"must be in [0, 10], got {sb.roughness_c:g}")
    if not 0.0 <= sb.roughness_beta <= 6.0:
        raise ConfigError("seabed.roughness_beta",
                          f"must be in [0, 6], got {sb.roughness_beta:g}")
    k_lo = (cfg.exo.N + 0.5) * 2.0 * math.pi / cfg.exo.T_x
    if not k_lo < sb.roughness_k_hi <= 1000.0:
        raise ConfigError("seabed.roughness_k_hi", f"must be in (k_lo, 1000] rad/m, k_lo = "
                          f"(N + 1/2) 2 pi / T_x = {k_lo:.4g}, got {sb.roughness_k_hi:g}")
