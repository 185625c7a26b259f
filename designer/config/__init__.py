"""Design configuration: typed, frozen, validated once at the boundary.

A configuration is read from a TOML file into frozen dataclasses; every value
is checked once, when it is loaded, and the rest of the toolchain trusts it.
Unknown keys are errors, so that a typo cannot pass silently. With no file,
:func:`default_config` gives the paper's configuration (Tables 1 and 2,
``N = 1``, ``T_x = 100 m``). Every error is a :class:`ConfigError` whose
message names the offending field (``section.key``) and says why, on one line.

The package is cut in three:

* :mod:`.schema` -- the dataclasses (one per TOML section), their enums and
  the sensor preset names;
* :mod:`.validate` -- the range and cross-field rules (:func:`validate`,
  :func:`check_sensor_value`);
* :mod:`.load` -- TOML to a validated :class:`Config` (:func:`load_config`,
  :func:`from_dict`, :func:`default_config`, :func:`shipped_examples`).

Every public name is re-exported here: ``from ..config import Config``.
"""

from .load import default_config, from_dict, load_config, shipped_examples
from .schema import (
    DEFAULT_SENSOR,
    SENSOR_NO_RETURN,
    SENSOR_PRESETS,
    TABLE2_K,
    TABLE2_L1,
    TABLE2_L2,
    Autopilot,
    Collocation,
    CollocationMethod,
    Config,
    ConfigError,
    Disturbance,
    Exo,
    GainMode,
    Gains,
    Limits,
    Mission,
    RangeObserver,
    Safety,
    Sampling,
    Seabed,
    Sensor,
    Vehicle,
)
from .validate import check_sensor_value, validate

__all__ = [
    "DEFAULT_SENSOR",
    "SENSOR_NO_RETURN",
    "SENSOR_PRESETS",
    "TABLE2_K",
    "TABLE2_L1",
    "TABLE2_L2",
    "Autopilot",
    "Collocation",
    "CollocationMethod",
    "Config",
    "ConfigError",
    "Disturbance",
    "Exo",
    "GainMode",
    "Gains",
    "Limits",
    "Mission",
    "RangeObserver",
    "Safety",
    "Seabed",
    "Sampling",
    "Sensor",
    "Vehicle",
    "check_sensor_value",
    "default_config",
    "from_dict",
    "load_config",
    "shipped_examples",
    "validate",
]
