"""The vehicle's instruments: echo sounder, AHRS and depth sensor, their presets.

Plain data shared by the design (the controller's measurement model, design notes,
item 15) and the simulator (:mod:`bottomfollow.designer.sim.sensors`, which ray-casts
and draws the errors; its docstring gives the geometry, the timing and the error
model). Each preset figure names its source.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from .config import (
    SENSOR_PRESETS,
    Config,
    ConfigError,
    Sensor,
    check_sensor_value,
)
from .config.parameters import constant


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
        Full beam width (deg) in ``(0, 90)``.
    n_rays : int
        Rays across the cone (1 to 101; odd includes the axis; 1 = the axis ray
        alone, a pencil beam).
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
    beam_deg: float = 10.0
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
    pitch) and depth sensor. ``ahrs_available = False``: the vehicle has no attitude
    sensor; the regulator gets NaN for the pitch (``bf_step_range``: it uses its own
    estimate), ``simple`` gets no tilt compensation and ``pid``'s filter no tilt gating."""

    name: str = "ideal"
    echo: EchoSounder = field(default_factory=lambda: EchoSounder(vertical=True))
    ahrs: Ahrs | None = None
    depth: DepthSensor = field(default_factory=DepthSensor)
    ahrs_available: bool = True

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
                                        "depth_rate_hz", "ahrs"}
    if unknown:
        raise ConfigError(f"sensor.{sorted(unknown)[0]}", "unknown sensor field")
    available = bool(over.get("ahrs", base.ahrs_available))
    name = base.name
    if set(over) - {"ahrs"}:
        name = f"{name}+custom"
    if not available:
        name = f"{name}+no-ahrs"
    out = Sensors(name, echo, ahrs, depth, available)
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


#: Largest history the latency may need (control periods): a bound on the struct
#: (designer/config/parameters.py).
HIST_MAX = int(constant("HIST_MAX"))


def history_length(sensors: Sensors, dt: float) -> int:
    """Control periods of depth/pitch history the latency needs (``BF_HIST``).

    The largest age of a sample is the processing delay plus the two-way travel
    time at the maximum range; the history holds that many periods plus the
    current one.

    Raises
    ------
    ConfigError
        ``sensor.processing_delay_s`` when more than :data:`HIST_MAX` periods.
    """
    e = sensors.echo
    travel = 0.0 if e.vertical or math.isinf(e.sound_speed_mps) else \
        2.0 * e.max_range_m / e.sound_speed_mps
    lat = e.processing_delay_s + travel
    n = int(math.ceil(lat / dt - 1e-9)) + 1
    if n > HIST_MAX:
        raise ConfigError("sensor.processing_delay_s", f"a latency of {lat:g} s is "
                          f"{n - 1} control periods; at most {HIST_MAX - 1} are supported")
    return max(n, 1)


def ping_steps(sensors: Sensors, dt_altimeter: float, dt: float) -> int:
    """Control periods per ping of the echo sounder (at least 1): ``1 / rate_hz``, or
    ``dt_altimeter`` for a sensor without a rate of its own, over ``dt``."""
    period = dt_altimeter if sensors.echo.rate_hz is None else 1.0 / sensors.echo.rate_hz
    return max(1, int(round(period / dt)))
