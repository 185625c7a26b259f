"""Design configuration, the loading: TOML to a validated :class:`~.schema.Config`.

A configuration is read from a TOML file (stdlib ``tomllib``) into the frozen
dataclasses of :mod:`.schema`, its types converted here and its values checked
by :func:`~.validate.validate`, once. Unknown keys are errors, so that a typo
cannot pass silently. With no file, :func:`default_config` gives the paper's
configuration (Tables 1 and 2, ``N = 1``, ``T_x = 100 m``).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import Any

from .schema import (
    SENSOR_PRESETS,
    Autopilot,
    Collocation,
    CollocationMethod,
    Config,
    ConfigError,
    Disturbance,
    Exo,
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

_SECTIONS: dict[str, type] = {
    "vehicle": Vehicle,
    "mission": Mission,
    "limits": Limits,
    "exo": Exo,
    "collocation": Collocation,
    "gains": Gains,
    "sampling": Sampling,
    "autopilot": Autopilot,
    "disturbance": Disturbance,
    "safety": Safety,
    "sensor": Sensor,
    "range_observer": RangeObserver,
    "seabed": Seabed,
}


#: The ``[range_observer]`` keys that were hand-set gains and now follow from the
#: ``[seabed]`` model (issue 20, item 1): the message names what replaces each.
MOVED_TO_SEABED: dict[str, str] = {
    "process_gain": "removed: the harmonics' process noise follows from [seabed] "
                    "harmonic_walk (docs/seabed-model.md)",
    "slope_process_gain": "removed: the slope states' process noise follows from [seabed] "
                          "harmonic_walk and slope_walk (docs/seabed-model.md)",
    "mean_process_gain": "removed: the mean depth's process noise follows from [seabed] "
                         "mean_walk (docs/seabed-model.md)",
    "sigma_min_m": "removed: the noise beyond the sensor's figures follows from the "
                   "[seabed] roughness (roughness_c, roughness_beta, roughness_k_hi)",
    "harmonic_damping": "removed: the harmonics' reversion follows from [seabed] "
                        "harmonic_reversion (per metre)",
    "tracker": "removed: the slope tracker follows from [seabed] slope_walk (0: none)",
    "tracker_slope_noise": "removed: the tracker's slope is the [seabed] slope_walk",
    "tracker_depth_noise": "removed: the depth below walks with the [seabed] mean_walk",
}

#: The ``[seabed]`` keys the model no longer has: the message names what replaces each.
REMOVED_FROM_SEABED: dict[str, str] = {
    "depth_walk": "removed: the plane's slope is the exo-state's, so the depth below is "
                  "xi_0 and walks with seabed.mean_walk (docs/seabed-model.md)",
}


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(name, f"expected a number, got {type(value).__name__} {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(name, f"must be finite, got {value!r}")
    return out


def _integer(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(name, f"expected an integer, got {type(value).__name__} {value!r}")
    return int(value)


def _vector(name: str, value: Any, length: int | None = None) -> tuple[float, ...]:
    if not isinstance(value, list):
        raise ConfigError(name, f"expected a list of numbers, got {type(value).__name__}")
    out = tuple(_number(f"{name}[{i}]", v) for i, v in enumerate(value))
    if length is not None and len(out) != length:
        raise ConfigError(name, f"expected {length} numbers, got {len(out)}")
    return out


def _matrix(name: str, value: Any, rows: int, cols: int) -> tuple[tuple[float, ...], ...]:
    if not isinstance(value, list):
        raise ConfigError(name, f"expected a {rows} x {cols} list of lists")
    if len(value) != rows:
        raise ConfigError(name, f"expected {rows} rows of {cols}, got {len(value)} rows")
    return tuple(_vector(f"{name}[{i}]", row, cols) for i, row in enumerate(value))


def _optional(cls: type, key: str) -> type | None:
    """The value type of a key whose default is ``None`` (``float | None`` gives
    ``float``), from the section's type hints; None when the key has no such type."""
    args = [a for a in typing.get_args(typing.get_type_hints(cls).get(key)) if a is not type(None)]
    return args[0] if len(args) == 1 and isinstance(args[0], type) else None


def _convert(section: str, key: str, value: Any, default: Any,
             optional: type | None = None) -> Any:
    """``value`` of ``[section] key`` as the type of its default, or as ``optional``
    (:func:`_optional`) when the default is ``None``."""
    name = f"{section}.{key}"
    if isinstance(default, Enum) or key == "method":
        enum_type = CollocationMethod if key == "method" else type(default)
        if not isinstance(value, str):
            raise ConfigError(name, f"expected a string, got {type(value).__name__}")
        try:
            return enum_type(value)
        except ValueError:
            choices = ", ".join(repr(e.value) for e in enum_type)
            raise ConfigError(name, f"unknown value {value!r}; choose one of {choices}") from None
    if key in ("L1", "L2", "L2_poles"):
        return value  # shape checked once N is known
    if isinstance(default, tuple):
        return _vector(name, value, len(default) if key != "K" else 3)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(name, "expected true or false")
        return value
    if isinstance(default, int) or (default is None and optional is int):
        return _integer(name, value)
    if isinstance(default, float) or (default is None and optional is float):
        return _number(name, value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(name, f"expected a string, got {type(value).__name__}")
        return value
    raise ConfigError(name, "unsupported value")


def from_dict(data: dict[str, Any], name: str = "custom") -> Config:
    """Build and validate a :class:`Config` from parsed TOML data.

    Raises
    ------
    ConfigError
        On an unknown section or key, a wrong type, or a value out of range.
    """
    sections: dict[str, Any] = {}
    for sec, value in data.items():
        if sec == "name":
            if not isinstance(value, str) or not value:
                raise ConfigError("name", "expected a non-empty string")
            name = value
            continue
        if sec not in _SECTIONS:
            known = ", ".join(sorted(_SECTIONS))
            raise ConfigError(sec, f"unknown section; known sections: {known}")
        if not isinstance(value, dict):
            raise ConfigError(sec, "expected a table [" + sec + "]")
        cls = _SECTIONS[sec]
        if cls is Sensor:
            sections[sec] = _sensor_section(value)
            continue
        defaults = cls()
        fields = {f.name for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {}
        for key, v in value.items():
            if sec == "range_observer" and key in MOVED_TO_SEABED:
                raise ConfigError(f"{sec}.{key}", MOVED_TO_SEABED[key])
            if sec == "seabed" and key in REMOVED_FROM_SEABED:
                raise ConfigError(f"{sec}.{key}", REMOVED_FROM_SEABED[key])
            if key not in fields:
                known = ", ".join(sorted(fields))
                raise ConfigError(f"{sec}.{key}", f"unknown key; known keys: {known}")
            default = getattr(defaults, key)
            kwargs[key] = _convert(sec, key, v, default,
                                   _optional(cls, key) if default is None else None)
        sections[sec] = kwargs
    gains_kw = sections.get("gains", {})
    exo = Exo(**sections.get("exo", {}))
    cfg = Config(
        name=name,
        vehicle=Vehicle(**sections.get("vehicle", {})),
        mission=Mission(**sections.get("mission", {})),
        limits=Limits(**sections.get("limits", {})),
        exo=exo,
        collocation=Collocation(**sections.get("collocation", {})),
        gains=_gains(gains_kw, exo),
        sampling=Sampling(**sections.get("sampling", {})),
        autopilot=Autopilot(**sections.get("autopilot", {})),
        disturbance=Disturbance(**sections.get("disturbance", {})),
        safety=Safety(**sections.get("safety", {})),
        sensor=Sensor(**sections.get("sensor", {})),
        range_observer=RangeObserver(**sections.get("range_observer", {})),
        seabed=Seabed(**sections.get("seabed", {})),
    )
    validate(cfg)
    return cfg


def _sensor_section(value: dict[str, Any]) -> dict[str, Any]:
    """``[sensor]``: ``preset`` (a name of :data:`SENSOR_PRESETS`) and overrides."""
    fields = {f.name for f in dataclasses.fields(Sensor)}
    out: dict[str, Any] = {}
    for key, v in value.items():
        name = f"sensor.{key}"
        if key not in fields:
            raise ConfigError(name, "unknown key; known keys: " + ", ".join(sorted(fields)))
        if key == "preset":
            if v not in SENSOR_PRESETS:
                raise ConfigError(name, f"unknown preset {v!r}; choose one of "
                                  + ", ".join(SENSOR_PRESETS))
        elif key in ("no_return", "n_rays", "ahrs"):
            check_sensor_value(name, key, v)
        else:
            v = _number(name, v)
            check_sensor_value(name, key, v)
        out[key] = v
    return out


def _gains(kw: dict[str, Any], exo: Exo) -> Gains:
    out = dict(kw)
    if not isinstance(exo.N, int) or exo.N < 1:
        raise ConfigError("exo.N", f"must be an integer >= 1, got {exo.N!r}")
    if "L1" in out:
        out["L1"] = _matrix("gains.L1", out["L1"], 3, 2)
    if ("L2_poles" in out and "L2" in out and isinstance(out["L2"], list)
            and len(out["L2"]) != 2 * exo.N + 1):
        del out["L2"]  # the placed poles replace L2: an L2 for another N is not needed
    if "L2" in out:
        out["L2"] = _matrix("gains.L2", out["L2"], 2 * exo.N + 1, 2)
    if "L2_poles" in out:
        out["L2_poles"] = _vector("gains.L2_poles", out["L2_poles"], 2 * exo.N + 1)
    return Gains(**out)


def default_config() -> Config:
    """The paper's configuration: Tables 1 and 2, ``N = 1``, ``T_x = 100 m``."""
    cfg = Config()
    validate(cfg)
    return cfg


def shipped_examples() -> list[str]:
    """Names of the example configurations shipped with the package (``paper_real``, ...)."""
    root = resources.files("bottomfollow.examples")
    return sorted(f.name.removesuffix(".toml") for f in root.iterdir()
                  if f.name.endswith(".toml"))


def load_config(path: str | Path | None) -> Config:
    """Read and validate a TOML configuration; ``None`` gives :func:`default_config`.

    ``path`` is a file, or the name of a shipped example without folder or
    suffix (:func:`shipped_examples`: ``paper_real``, ``paper_sinusoid``,
    ``real_seabed``), so that an installed package works from any folder. A
    file of that name in the current folder wins over the example.

    Raises
    ------
    ConfigError
        For a missing or unreadable file, bad TOML, or any invalid value.
    """
    if path is None:
        return default_config()
    p = Path(path)
    if p.is_file():
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError("config", f"cannot read {p}: {exc}") from None
        return _parse(text, str(p), p.stem)
    if p.is_dir():
        raise ConfigError("config", f"{p}: is a folder, not a configuration file (give a TOML "
                          f"file, or a shipped example: {', '.join(shipped_examples())})")
    name = str(path)
    if name in shipped_examples():
        text = (resources.files("bottomfollow.examples") / f"{name}.toml").read_text(
            encoding="utf-8")
        return _parse(text, f"shipped example {name}", name)
    raise ConfigError("config", f"{p}: file not found, and not a shipped example (one of "
                      f"{', '.join(shipped_examples())})")


def _parse(text: str, where: str, name: str) -> Config:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", f"{where} is not valid TOML: {exc}") from None
    return from_dict(data, name=name)
