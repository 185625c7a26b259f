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
spaced over ``alpha +/- beam/2`` (an odd number includes the axis; 0 = a
pencil beam, one ray on the axis). The instrument reports the *first* echo:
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

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from bottomfollow.designer.config import (
    SENSOR_PRESETS,
    Config,
    ConfigError,
    Sensor,
    check_sensor_value,
)
from bottomfollow.designer.sim.layout import P

#: Pings that can be in flight at once (the C core's ring buffer, ``SENS_RING``).
RING = 64

#: Smallest marching step (m) on the analytic sinusoid, and the bisections after it.
MARCH_MIN_M = 1e-3
N_BISECT = 50
#: Iteration cap of one ray on the sinusoid (a guard; never reached in practice).
MARCH_MAX = 200000


class NoReturn(StrEnum):
    """What the instrument reports when it hears no echo.

    ZERO
        0 m (Kongsberg 1007D: "no or rejected return outputs 0"; Tritech PA
        with its switch at zero).
    MAX_RANGE
        Its maximum range (Imagenex 852: "no echo reports the range scale").
    NAN
        No number (a reading flagged invalid: the firmware passes NaN).
    """

    ZERO = "zero"
    MAX_RANGE = "max_range"
    NAN = "nan"


@dataclass(frozen=True)
class EchoSounder:
    """A single-beam echo sounder fixed to the hull (model: module docstring).

    Attributes
    ----------
    mount_deg : float
        Axis angle from the body's down axis in the vertical plane (deg,
        positive forward), within +/-45.
    beam_deg : float
        Full beam width (deg) in ``[0, 90)``; 0 = pencil beam (one ray).
    n_rays : int
        Rays across the cone (3 to 101; odd includes the axis).
    min_range_m, max_range_m : float
        Blanking distance and maximum range (m) along the beam.
    rate_hz : float or None
        Ping rate (Hz); ``1 / rate_hz`` must be a multiple of the control
        period. ``None``: the configuration's ``sampling.dt_altimeter``.
    sound_speed_mps : float
        Sound speed for the two-way travel time (m/s; ``inf``: none).
    processing_delay_s : float
        Delay of the instrument's processing and link (s).
    noise_m, noise_rel : float
        Standard deviation of the range noise: constant (m) plus a fraction of
        the range.
    dropout_prob : float
        Probability that a ping hears no echo.
    no_return : NoReturn
        What is reported without an echo.
    outlier_prob, outlier_m : float
        Probability of a spurious earlier echo, and how much earlier at most (m).
    sidelobe_deg : float
        Angle of the first side lobe from the axis (deg); 0 = none.
    sidelobe_incidence_deg : float
        A side-lobe echo is heard when it meets the seabed within this angle of
        normal incidence (deg).
    vertical : bool
        The paper's idealised altimeter (vertical distance, no beam, no gating).
    """

    mount_deg: float = 0.0
    beam_deg: float = 0.0
    n_rays: int = 15
    min_range_m: float = 0.0
    max_range_m: float = 100.0
    rate_hz: float | None = None
    sound_speed_mps: float = 1500.0
    processing_delay_s: float = 0.0
    noise_m: float = 0.0
    noise_rel: float = 0.0
    dropout_prob: float = 0.0
    no_return: NoReturn = NoReturn.NAN
    outlier_prob: float = 0.0
    outlier_m: float = 0.0
    sidelobe_deg: float = 0.0
    sidelobe_incidence_deg: float = 5.0
    vertical: bool = False

    def validate(self, prefix: str = "sensor") -> None:
        """Raise :class:`ConfigError` naming the first bad field (``prefix.field``)."""
        for f in dataclasses.fields(self):
            if f.name == "vertical":
                continue
            v = getattr(self, f.name)
            check_sensor_value(f"{prefix}.{f.name}", f.name,
                               v.value if isinstance(v, NoReturn) else v)
        if not self.max_range_m > self.min_range_m:
            raise ConfigError(f"{prefix}.max_range_m", f"must exceed min_range_m = "
                              f"{self.min_range_m:g}, got {self.max_range_m:g}")

    @property
    def no_return_value(self) -> float:
        """The number reported without an echo (m, or NaN)."""
        return {NoReturn.ZERO: 0.0, NoReturn.MAX_RANGE: self.max_range_m,
                NoReturn.NAN: math.nan}[NoReturn(self.no_return)]


@dataclass(frozen=True)
class Ahrs:
    """Pitch as the attitude sensor gives it: ``theta + bias + std N(0, 1)`` per
    control step (deg). Used by the controllers that read the pitch (``pid``)."""

    pitch_noise_deg: float = 0.0
    pitch_bias_deg: float = 0.0

    def validate(self, prefix: str = "sensor") -> None:
        """Raise :class:`ConfigError` naming the first bad field."""
        check_sensor_value(f"{prefix}.pitch_noise_deg", "pitch_noise_deg", self.pitch_noise_deg)
        check_sensor_value(f"{prefix}.pitch_bias_deg", "pitch_bias_deg", self.pitch_bias_deg)


@dataclass(frozen=True)
class DepthSensor:
    """The pressure depth sensor: Gaussian noise ``noise_m`` (m, std, on top of the
    scenario's) at ``rate_hz`` (held between samples; ``None``: every control step)."""

    noise_m: float = 0.0
    rate_hz: float | None = None

    def validate(self, prefix: str = "sensor") -> None:
        """Raise :class:`ConfigError` naming the first bad field."""
        check_sensor_value(f"{prefix}.depth_noise_m", "depth_noise_m", self.noise_m)
        check_sensor_value(f"{prefix}.depth_rate_hz", "depth_rate_hz", self.rate_hz)


@dataclass(frozen=True)
class Sensors:
    """The vehicle's sensors in one run: echo sounder, AHRS (``None``: the true
    pitch) and depth sensor."""

    name: str = "ideal"
    echo: EchoSounder = field(default_factory=lambda: EchoSounder(vertical=True))
    ahrs: Ahrs | None = None
    depth: DepthSensor = field(default_factory=DepthSensor)

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first bad field."""
        self.echo.validate()
        if self.ahrs is not None:
            self.ahrs.validate()
        self.depth.validate()


# ------------------------------------------------------------------ presets
# Each figure below names its source (the makers' documents, or the code of the named
# project). Where the reference has no figure, the value is a stated choice.
# Sound speed: 1500 m/s (two-way travel time 6.7 ms at 5 m, 67 ms at 50 m).
# AHRS and depth sensor: the reference gives no figures; the presets keep them
# ideal (true pitch, the scenario's depth noise at every control step).

PRESETS: dict[str, Sensors] = {
    # The paper's altimeter: the vertical distance below the vehicle, every
    # sampling.dt_altimeter, undelayed (today's figures, bit for bit).
    "ideal": Sensors("ideal", EchoSounder(vertical=True, sound_speed_mps=math.inf)),
    # Imagenex 852, 675 kHz: full beam 10 deg; practical minimum range 0.15 m;
    # range scales 5-50 m (the 50 m scale here); 5 Hz default (0.1-10 Hz); with
    # no echo it reports the range scale (LSTS/dune src/Sensors/Imagenex852/Task.cpp).
    # Range noise: the 20 mm resolution of the 852-000-145 (330 kHz) variant
    # (Imagenex 852 manual) as a uniform quantisation, std 20 mm / sqrt(12) =
    # 5.8 mm (the 675 kHz unit's figure was not found). Processing delay: not found, 0.
    "imagenex852": Sensors("imagenex852", EchoSounder(
        beam_deg=10.0, min_range_m=0.15, max_range_m=50.0, rate_hz=5.0,
        noise_m=0.02 / math.sqrt(12.0), no_return=NoReturn.MAX_RANGE)),
    # Blue Robotics Ping2, 115 kHz: full beam 25 deg (older guide: 30 deg);
    # minimum range 0.5 m; up to 100 m (older: 30 m); ping interval 50-200 ms
    # (100 ms here) (bluerobotics.com Ping technical guide). It tracks the
    # strongest return with a low-pass filter; users measured up to 0.8 s lag
    # behind the depth sensor (clydemcqueen/ardusub_surftrak PR 1): modelled as
    # a 0.8 s processing delay. Range noise: sigma 0.25 m, the measurement noise
    # ArduSub's AGL Kalman filter assumes for it (ArduPilot PR 32389,
    # AP_AglKalmanFilter). No echo: a reading of low confidence that ArduSub
    # treats as unhealthy (ArduSub/sensors.cpp, RNGFND_SQ_MIN): NaN.
    "ping2": Sensors("ping2", EchoSounder(
        beam_deg=25.0, min_range_m=0.5, max_range_m=100.0, rate_hz=10.0,
        processing_delay_s=0.8, noise_m=0.25, no_return=NoReturn.NAN)),
    # Benthos / Datasonics PSA-916, 200 kHz: full beam 14 deg; output 0.8-99.99 m;
    # 5 Hz as configured on one ship; the manual warns that pitch/roll bias it
    # and side lobes cause errors over steep slopes (PSA-916 manual). First
    # side lobe of a circular piston with a 14 deg -3 dB beam: asin(1.635 /
    # 0.514 sin 7 deg) = 22.8 deg (module docstring); heard within 5 deg of
    # normal incidence (a choice: the manual gives no figure). No echo: not
    # found; 0 (as the Kongsberg 1007D). Noise and delay: not found, 0.
    "psa916": Sensors("psa916", EchoSounder(
        beam_deg=14.0, min_range_m=0.8, max_range_m=99.99, rate_hz=5.0,
        no_return=NoReturn.ZERO,
        sidelobe_deg=math.degrees(math.asin(1.635 / 0.514 * math.sin(math.radians(7.0)))),
        sidelobe_incidence_deg=5.0)),
}
assert tuple(PRESETS) == SENSOR_PRESETS, "config.SENSOR_PRESETS must list the presets"

_ECHO_KEYS = {f.name for f in dataclasses.fields(EchoSounder)} - {"vertical"}


def preset(name: str) -> Sensors:
    """The preset ``name`` (:data:`PRESETS`); :class:`ConfigError` naming ``sensor``."""
    try:
        return PRESETS[str(name)]
    except KeyError:
        raise ConfigError("sensor", f"unknown sensor preset {name!r}; choose one of "
                          + ", ".join(PRESETS)) from None


def with_overrides(base: Sensors, over: Mapping[str, Any]) -> Sensors:
    """``base`` with the fields of ``over`` (keys of :class:`designer.config.Sensor`)
    replaced, validated."""
    echo_kw = {k: v for k, v in over.items() if k in _ECHO_KEYS}
    if "no_return" in echo_kw:
        echo_kw["no_return"] = NoReturn(echo_kw["no_return"])
    echo = dataclasses.replace(base.echo, **echo_kw)
    ahrs = base.ahrs
    if "pitch_noise_deg" in over or "pitch_bias_deg" in over:
        a = ahrs or Ahrs()
        ahrs = Ahrs(float(over.get("pitch_noise_deg", a.pitch_noise_deg)),
                    float(over.get("pitch_bias_deg", a.pitch_bias_deg)))
    depth = DepthSensor(float(over.get("depth_noise_m", base.depth.noise_m)),
                        over.get("depth_rate_hz", base.depth.rate_hz))
    unknown = set(over) - _ECHO_KEYS - {"pitch_noise_deg", "pitch_bias_deg", "depth_noise_m",
                                        "depth_rate_hz"}
    if unknown:
        raise ConfigError(f"sensor.{sorted(unknown)[0]}", "unknown sensor field")
    out = Sensors(base.name if not over else f"{base.name}+custom", echo, ahrs, depth)
    out.validate()
    return out


def from_config(section: Sensor | Config) -> Sensors:
    """The sensors a ``[sensor]`` section describes (preset plus overrides), validated."""
    sec = section.sensor if isinstance(section, Config) else section
    return with_overrides(preset(sec.preset), sec.overrides())


def resolve(sensor: Sensors | str | None) -> Sensors:
    """A :class:`Sensors`, a preset name, or ``None`` (``ideal``), validated."""
    if sensor is None:
        return PRESETS["ideal"]
    out = sensor if isinstance(sensor, Sensors) else preset(sensor)
    out.validate()
    return out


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
        "sn_n_rays": float(e.n_rays if e.beam_deg > 0.0 else 1),
        "sn_rmin": e.min_range_m, "sn_rmax": e.max_range_m, "sn_c": e.sound_speed_mps,
        "sn_delay": e.processing_delay_s, "sn_noise": e.noise_m, "sn_noise_rel": e.noise_rel,
        "sn_drop": e.dropout_prob, "sn_noret": e.no_return_value, "sn_out_p": e.outlier_prob,
        "sn_out_m": e.outlier_m, "sn_sl": math.radians(e.sidelobe_deg),
        "sn_sl_cos": math.cos(math.radians(e.sidelobe_incidence_deg)),
        "sn_ahrs": 0.0 if a is None else 1.0,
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
