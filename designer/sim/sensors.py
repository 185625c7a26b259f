"""Sensor models of the simulator: the echo sounder, the AHRS and the depth sensor.

The plant's altimeter used to be the *vertical* distance ``h = z_s(x) - z`` to
the seabed below the vehicle (the paper's assumption, the ``ideal`` preset,
kept bit-for-bit). A real echo sounder is fixed to the hull and measures a
*range along its beam*; this module models one, the same way in Python (here)
and in the C core (``csrc/sensors.c``), both reading the sensor's numbers from
the run's parameter vector (``sn_*`` fields of :data:`..layout.P_FIELDS`).

Geometry (vertical plane, ``x`` forward, ``z`` down, pitch ``theta`` nose up).
The transducer axis is at ``mount_deg`` from the body's down axis, positive
forward, so in NED it points at ``alpha = theta + mount`` from the vertical,
positive forward: direction ``(sin alpha, cos alpha)``. The beam is a
vertical-plane cone of full width ``beam_deg``: ``n_rays`` rays evenly
spaced over ``alpha +/- beam/2`` (an odd number includes the axis; 1 = a
pencil beam, the axis ray alone). The instrument reports the *first* echo:
the shortest range over the rays at which a ray meets the seabed.

Ray casting (:func:`ray_range`), per ray, against the seabed the plant flies
over (the same profile: the sampled seabed with linear interpolation, ends
held, or the analytic sinusoid):

* sampled seabed: the ray is walked segment by segment of the piecewise-linear
  profile (breakpoints every ``dx``); inside a segment the seabed and the ray
  are both linear in the range, so the first crossing is found exactly (to
  rounding), with no step size to choose;
* sinusoid ``m + a sin(k x + phi)``: ``g(r) = z_s(x + r sin alpha) - z - r cos
  alpha`` (height of the seabed below the ray point) has ``|g'| <= L = |a k sin
  alpha| + |cos alpha|``, so marching by ``max(g / L, 1 mm)`` cannot step over
  a crossing (except one where the ray dips into the seabed for less than
  1 mm); the bracketed crossing is then bisected 50 times (to below 1e-12 m).

Range gating: returns closer than ``min_range_m`` are lost (the transducer is
still ringing: blanking) and those beyond ``max_range_m`` are not heard; with
no return the instrument reports its ``no_return`` value (0, its maximum range
or NaN, :class:`NoReturn`).

Side lobes over steep slopes (the PSA-916 manual warns that side lobes cause
errors over steep slopes). A circular
piston transducer of diameter ``D`` has its -3 dB full width at
``sin(beam/2) = 0.514 lambda / D`` and its first side lobe at ``sin = 1.635
lambda / D``, 17.6 dB down (directivity ``2 J1(v) / v``, ``v = pi D sin / lambda``;
Kinsler et al., *Fundamentals of Acoustics*, 4th ed., Sec. 7.5). Modelled: two
extra rays at ``alpha +/- sidelobe_deg``; a side-lobe echo is heard only when
it meets the seabed within ``sidelobe_incidence_deg`` of normal incidence (a
slope facing the transducer returns a strong specular echo that the weak lobe
still detects; over a flat seabed it meets the seabed obliquely and is lost);
it then wins when it is shorter than the main-lobe echo (the instrument
reports too short a range on the upslope side).

Errors, per ping, drawn up front with the run's seeded generator (both back
ends see the same numbers; :func:`draw_ping_randoms`): range noise
``noise_m + noise_rel * r`` times one standard normal; with probability
``outlier_prob`` a spurious earlier echo (fish, bubbles, the water column:
the first echo above threshold wins) at ``r - U(0, outlier_m)``, not below
``min_range_m``; with probability ``dropout_prob`` no echo (the ``no_return``
value). The scenario's additive altimeter error (:class:`..scenario.Scenario`)
is added to the returns.

Timing: a ping every ``1 / rate_hz`` (a multiple of the control period; the
``ideal`` preset keeps the configuration's ``dt_altimeter``) at a control
instant, from the state at that instant. The sample is delivered
``2 r / sound_speed_mps + processing_delay_s`` later (two-way travel time,
for no return the listening time over the maximum range), at the first
control instant at or after that time: the controller at ``t`` gets the range
measured at the ping. Samples wait in a ring buffer of :data:`RING` pings; when
two fall due at the same control step the newer is passed. The controller
is initialised at ``t = 0`` from the first ping undelayed (the instrument was
running before the start).

``vertical = True`` (the ``ideal`` preset) is the paper's altimeter: the
vertical distance below the vehicle, without beam, attitude or range gating
(noise, dropouts, outliers, rate and latency still apply).
"""

from __future__ import annotations

import math

import numpy as np

from ..config import ConfigError
from ..instruments import (
    PRESETS,
    Ahrs,
    DepthSensor,
    EchoSounder,
    NoReturn,
    Sensors,
    from_config,
    preset,
    resolve,
    with_overrides,
)
from .layout import P

#: Re-exported from :mod:`bottomfollow.designer.instruments` (their home).
__all__ = ["PRESETS", "Ahrs", "DepthSensor", "EchoSounder", "NoReturn", "Sensors", "cast",
           "delay_steps", "draw_ping_randoms", "from_config", "measure", "pack", "preset",
           "ray_range", "resolve", "seabed_depth", "with_overrides"]

#: Pings that can be in flight at once (the C core's ring buffer, ``SENS_RING``).
RING = 64

#: Smallest marching step (m) on the analytic sinusoid, and the bisections after it.
MARCH_MIN_M = 1e-3
N_BISECT = 50
#: Iteration cap of one ray on the sinusoid (a guard; never reached in practice).
MARCH_MAX = 200000


def _steps(name: str, rate_hz: float | None, dt_default: float, dt_control: float) -> int:
    """Control steps per sample of a sensor at ``rate_hz`` (``None``: ``dt_default``)."""
    period = dt_default if rate_hz is None else 1.0 / float(rate_hz)
    r = period / dt_control
    n = int(round(r))
    if n < 1 or abs(r - n) > 1e-6 * max(r, 1.0):
        raise ConfigError(name, f"sample period {period:g} s must be an integer multiple of "
                          f"the control period {dt_control:g} s")
    return n


def pack(sensors: Sensors, dt_control: float, dt_altimeter: float) -> dict[str, float]:
    """The ``sn_*`` run parameters (:data:`..layout.P_FIELDS`) of ``sensors``, plus
    ``n_alt`` (control steps per ping) and ``n_depth`` (per depth sample).

    Raises
    ------
    ConfigError
        A rate that is not a multiple of the control period, or a latency that
        would hold more than :data:`RING` pings in flight.
    """
    e = sensors.echo
    n_alt = _steps("sensor.rate_hz", e.rate_hz, dt_altimeter, dt_control)
    n_depth = _steps("sensor.depth_rate_hz", sensors.depth.rate_hz, dt_control, dt_control)
    lat = 2.0 * e.max_range_m / e.sound_speed_mps + e.processing_delay_s
    if lat / (n_alt * dt_control) + 2.0 > RING:
        raise ConfigError("sensor.processing_delay_s", f"a latency of {lat:g} s at one ping "
                          f"every {n_alt * dt_control:g} s holds more than {RING} pings")
    a = sensors.ahrs
    return {
        "n_alt": float(n_alt), "n_depth": float(n_depth),
        "sn_vertical": 1.0 if e.vertical else 0.0,
        "sn_mount": math.radians(e.mount_deg), "sn_half": 0.5 * math.radians(e.beam_deg),
        "sn_n_rays": float(e.n_rays),
        "sn_rmin": e.min_range_m, "sn_rmax": e.max_range_m, "sn_c": e.sound_speed_mps,
        "sn_delay": e.processing_delay_s, "sn_noise": e.noise_m, "sn_noise_rel": e.noise_rel,
        "sn_drop": e.dropout_prob, "sn_noret": e.no_return_value, "sn_out_p": e.outlier_prob,
        "sn_out_m": e.outlier_m, "sn_sl": math.radians(e.sidelobe_deg),
        "sn_sl_cos": math.cos(math.radians(e.sidelobe_incidence_deg)),
        "sn_ahrs": 0.0 if a is None else 1.0,
        "sn_no_ahrs": 0.0 if sensors.ahrs_available else 1.0,
        "reg_range": 0.0 if e.vertical else 1.0,
    }


def draw_ping_randoms(sensors: Sensors, rng: np.random.Generator, n_pings: int,
                      n_ctrl: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sensors' random inputs, drawn after every other input of the run.

    Returns ``(n_pings, 4)`` per ping (a standard normal for the range noise,
    then uniforms for the dropout, the outlier and its size), the AHRS pitch
    error per control step (rad: bias + noise) and the depth sensor's noise per
    control step (m).
    """
    g = rng.standard_normal(n_pings)
    u = rng.uniform(0.0, 1.0, (n_pings, 3))
    ping = np.ascontiguousarray(np.column_stack([g, u]))
    pitch = np.zeros(n_ctrl)
    if sensors.ahrs is not None:
        a = sensors.ahrs
        pitch = math.radians(a.pitch_bias_deg) + math.radians(a.pitch_noise_deg) \
            * rng.standard_normal(n_ctrl)
    depth = np.zeros(n_ctrl)
    if sensors.depth.noise_m > 0.0:
        depth = sensors.depth.noise_m * rng.standard_normal(n_ctrl)
    return ping, np.ascontiguousarray(pitch), np.ascontiguousarray(depth)


# --------------------------------------------------------------- ray casting


def seabed_depth(Pv: np.ndarray, arr: np.ndarray, x: float) -> float:
    """Seabed depth (m) at ``x`` as the plant sees it (twin of ``seabed_depth`` in C)."""
    if Pv[P["seabed_kind"]] == 1.0:
        return float(Pv[P["sb_mean"]]) + float(Pv[P["sb_amp"]]) * math.sin(
            float(Pv[P["sb_k"]]) * x + float(Pv[P["sb_phase"]]))
    r = x / float(Pv[P["sb_dx"]])
    n = arr.shape[0]
    if r <= 0.0:
        return float(arr[0])
    if r >= n - 1:
        return float(arr[n - 1])
    i = int(r)
    f = r - i
    return float(arr[i]) + f * (float(arr[i + 1]) - float(arr[i]))


def _seabed_slope(Pv: np.ndarray, arr: np.ndarray, x: float) -> float:
    if Pv[P["seabed_kind"]] == 1.0:
        a, k = float(Pv[P["sb_amp"]]), float(Pv[P["sb_k"]])
        return a * k * math.cos(k * x + float(Pv[P["sb_phase"]]))
    dx = float(Pv[P["sb_dx"]])
    r = x / dx
    n = arr.shape[0]
    if r < 0.0 or r >= n - 1:
        return 0.0
    i = int(r)
    return (float(arr[i + 1]) - float(arr[i])) / dx


def ray_range(Pv: np.ndarray, arr: np.ndarray, x: float, z: float, a: float,
              r_max: float) -> tuple[float, float]:
    """First range (m) at which the ray from ``(x, z)`` at ``a`` rad from the vertical
    (positive forward) meets the seabed, and the seabed slope ``dz_s/dx`` there;
    ``(inf, 0)`` when it does not within ``r_max`` (method: module docstring)."""
    s, c = math.sin(a), math.cos(a)
    g0 = seabed_depth(Pv, arr, x) - z
    if g0 <= 0.0:
        return 0.0, _seabed_slope(Pv, arr, x)
    if Pv[P["seabed_kind"]] == 1.0:
        amp, k = float(Pv[P["sb_amp"]]), float(Pv[P["sb_k"]])
        lip = abs(amp * k * s) + abs(c)
        r, g = 0.0, g0
        for _ in range(MARCH_MAX):
            step = g / lip
            if step < MARCH_MIN_M:
                step = MARCH_MIN_M
            rn = r + step
            if rn > r_max:
                rn = r_max
            gn = seabed_depth(Pv, arr, x + rn * s) - z - rn * c
            if gn <= 0.0:
                lo, hi = r, rn
                for _ in range(N_BISECT):
                    mid = 0.5 * (lo + hi)
                    if seabed_depth(Pv, arr, x + mid * s) - z - mid * c > 0.0:
                        lo = mid
                    else:
                        hi = mid
                rh = 0.5 * (lo + hi)
                return rh, _seabed_slope(Pv, arr, x + rh * s)
            if rn >= r_max:
                break
            r, g = rn, gn
        return math.inf, 0.0
    dx = float(Pv[P["sb_dx"]])
    n = arr.shape[0]
    step_dir = 1 if s > 1e-12 else (-1 if s < -1e-12 else 0)
    if step_dir > 0:
        j = max(int(math.floor(x / dx)) + 1, 0)
    elif step_dir < 0:
        j = min(int(math.ceil(x / dx)) - 1, n - 1)
    else:
        j = 0
    ra, ga = 0.0, g0
    for _ in range(n + 2):
        if step_dir == 0 or j < 0 or j > n - 1:
            rb = r_max
        else:
            rb = (j * dx - x) / s
            if rb > r_max:
                rb = r_max
        gb = seabed_depth(Pv, arr, x + rb * s) - z - rb * c
        if gb <= 0.0:
            rh = ra + (rb - ra) * (ga / (ga - gb))
            return rh, _seabed_slope(Pv, arr, x + (0.5 * (ra + rb)) * s)
        if rb >= r_max:
            break
        ra, ga = rb, gb
        j += step_dir
    return math.inf, 0.0


def cast(Pv: np.ndarray, arr: np.ndarray, x: float, z: float, theta: float) -> float:
    """The range (m) the instrument hears from ``(x, z)`` at pitch ``theta`` (rad):
    the first echo over the beam's rays and side lobes, gated to
    ``[min_range, max_range]``; ``inf`` for no return (twin of ``sounder_cast`` in C)."""
    rmin, rmax = float(Pv[P["sn_rmin"]]), float(Pv[P["sn_rmax"]])
    axis = theta + float(Pv[P["sn_mount"]])
    half = float(Pv[P["sn_half"]])
    n = int(Pv[P["sn_n_rays"]])
    best = math.inf
    for i in range(n):
        a = axis if n == 1 else axis + half * (2.0 * i / (n - 1) - 1.0)
        r, _ = ray_range(Pv, arr, x, z, a, rmax)
        if rmin <= r <= rmax and r < best:
            best = r
    sl = float(Pv[P["sn_sl"]])
    if sl > 0.0:
        cos_lim = float(Pv[P["sn_sl_cos"]])
        for a in (axis - sl, axis + sl):
            r, m = ray_range(Pv, arr, x, z, a, rmax)
            if not (rmin <= r <= rmax and r < best):
                continue
            cos_inc = (math.cos(a) - math.sin(a) * m) / math.sqrt(1.0 + m * m)
            if cos_inc >= cos_lim:
                best = r
    return best


def measure(Pv: np.ndarray, arr: np.ndarray, x: float, z: float, theta: float,
            rnd: np.ndarray, add: float) -> tuple[float, float]:
    """One ping: the reported range (m) and the range that sets the travel time.

    ``rnd`` is the ping's row of :func:`draw_ping_randoms`; ``add`` the scenario's
    additive error of the sample (twin of ``sounder_measure`` in C).
    """
    vertical = Pv[P["sn_vertical"]] != 0.0
    rmax = float(Pv[P["sn_rmax"]])
    if vertical:
        r = seabed_depth(Pv, arr, x) - z
        hit = True
        travel = r if r > 0.0 else 0.0
        if travel > rmax:
            travel = rmax
    else:
        r = cast(Pv, arr, x, z, theta)
        hit = math.isfinite(r)
        travel = r if hit else rmax
    if hit:
        noise, rel = float(Pv[P["sn_noise"]]), float(Pv[P["sn_noise_rel"]])
        if noise > 0.0 or rel > 0.0:
            r = r + (noise + rel * abs(r)) * float(rnd[0])
        if float(rnd[2]) < float(Pv[P["sn_out_p"]]):
            r = r - float(rnd[3]) * float(Pv[P["sn_out_m"]])
            if not vertical and r < float(Pv[P["sn_rmin"]]):
                r = float(Pv[P["sn_rmin"]])
        if float(rnd[1]) < float(Pv[P["sn_drop"]]):
            hit = False
    out = r + add if hit else float(Pv[P["sn_noret"]])
    return out, travel


def delay_steps(Pv: np.ndarray, travel: float) -> int:
    """Control steps from a ping to its delivery (latency: module docstring)."""
    dtc = float(Pv[P["dt_plant"]]) * float(Pv[P["n_sub"]])
    lat = 2.0 * travel / float(Pv[P["sn_c"]]) + float(Pv[P["sn_delay"]])
    return int(math.ceil(lat / dtc - 1e-9))
