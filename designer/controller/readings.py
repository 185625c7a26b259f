"""How the baselines read the echo sounder, as fielded altitude holds do: which sample
is usable (the regulator's rule, ``bf_range_ok``) and the tilt compensation of
``simple`` (ArduSub's rangefinder)."""

from __future__ import annotations

import math

from ..instruments import Sensors


def altitude_valid(altitude: float, altitude_max: float) -> bool:
    """A usable altimeter sample: finite and in ``(0, altitude_max]``."""
    return math.isfinite(altitude) and 0.0 < altitude <= altitude_max


def range_valid(r: float, altitude_max: float, range_max: float) -> bool:
    """A usable echo-sounder range (m), the regulator's rule (``bf_range_ok``): finite,
    in ``(0, altitude_max]`` and below ``range_max``, the instrument's maximum range (a
    reading at it is the Imagenex 852's no-return value; ``inf`` for the ideal altimeter)."""
    return altitude_valid(r, altitude_max) and r < range_max


def sensor_range_max(sensors: Sensors | None) -> float:
    """The maximum range (m) the baselines' validity rule compares with: the instrument's
    ``max_range_m``; ``inf`` for the paper's ideal altimeter (``None`` or ``vertical``),
    whose readings are valid up to ``altitude_max``."""
    if sensors is None or sensors.echo.vertical:
        return math.inf
    return float(sensors.echo.max_range_m)


def tilt_factor(tilt: float) -> float:
    """Tilt compensation of a body-fixed beam's range for ``simple``, as firmware does it
    (ArduSub's rangefinder: ``range x max(0.707, cos tilt)``; ``tilt`` = AHRS pitch +
    mount, rad). A non-finite tilt (no AHRS): 1, the range as it is."""
    if not math.isfinite(tilt):
        return 1.0
    c = math.cos(tilt)
    return c if c > 0.707 else 0.707
