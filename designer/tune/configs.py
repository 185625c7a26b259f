"""Candidate configurations of ``bottomfollow tune`` as TOML, and the survey's digest."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tomllib
from enum import Enum
from pathlib import Path
from typing import Any

from ..config import Config, ConfigError, GainMode, Sensor, from_dict
from ..design.seabed_model import ride_over_wavenumber
from ..seabed.analysis import Candidate
from ..seabed.model_fit import seabed_fit
from ..seabed.relief import Spectrum
from .options import DEFAULT_SENSOR


def _toml_value(v: Any) -> str:
    if isinstance(v, Enum):
        v = v.value
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ConfigError("config", f"cannot write the non-finite number {v!r} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ConfigError("config", f"cannot write {type(v).__name__} {v!r} to TOML")


def config_toml(cfg: Config) -> str:
    """``cfg`` as TOML that :func:`load_config` reads back to an equal configuration.

    Every section with every key (:meth:`Config.to_dict`, so the resolved collocation
    method, box and grid), keys whose value is ``None`` left out; ``gains.L2`` is left
    out when ``gains.L2_poles`` replaces it and its shape does not fit ``N``.
    """
    d = cfg.to_dict()
    lines = [f"name = {_toml_value(cfg.name)}"]
    for section, values in d.items():
        if not isinstance(values, dict):
            continue
        lines.append("")
        lines.append(f"[{section}]")
        for key, value in values.items():
            if value is None:
                continue
            if (section == "gains" and key == "L2" and cfg.gains.L2_poles is not None
                    and len(cfg.gains.L2) != 2 * cfg.exo.N + 1):
                continue
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _parse_toml(text: str, name: str) -> Config:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:  # our own writer: a programming error
        raise ConfigError("config", f"generated TOML does not parse: {exc}") from None
    return from_dict(data, name=name)


def _poles_for(base: Config, n: int) -> tuple[float, ...] | None:
    """``gains.L2_poles`` for ``N = n``: the base's, extended by its first spacing."""
    poles = base.gains.L2_poles
    if poles is None:
        return None
    if len(poles) == 2 * n + 1:
        return tuple(poles)
    step = poles[1] - poles[0] if len(poles) > 1 else -0.1
    return tuple(poles[0] + k * step for k in range(2 * n + 1))


def mount_toml(base: Config, name: str, mount_deg: float) -> str:
    """The TOML of ``base`` with the echo sounder mounted at ``mount_deg`` (deg,
    ``sensor.mount_deg``); everything else the base's."""
    d = base.to_dict()
    d["sensor"]["mount_deg"] = float(mount_deg)
    data: dict[str, Any] = {sec: {k: v for k, v in vals.items() if v is not None}
                            for sec, vals in d.items() if isinstance(vals, dict)}
    data["name"] = name
    return config_toml(from_dict(data, name=name))


def candidate_toml(base: Config, cand: Candidate, name: str, *,
                   observer_scale: float = 1.0, tracker: bool = True,
                   spectrum: Spectrum | None = None,
                   mount_deg: float | None = None) -> str:
    """The TOML of ``base`` with the candidate's ``[exo]``, collocation box and observer.

    ``exo.N``, ``exo.T_x``, ``exo.amplitude`` and ``collocation.half_width`` are the
    candidate's; the collocation method and grid are left to their defaults for ``N``
    (``method`` and ``n_points`` dropped) unless ``N`` equals the base's; ``L2_poles``
    follow :func:`_poles_for`, multiplied by ``observer_scale`` (0.5: a seabed observer
    half as fast), and the ``[seabed]`` model's random-walk intensities by it (the process
    noise of the Kalman observer of ``bf_step_range`` by its square); ``tracker = False``
    states a seabed without a slope process (``seabed.slope_walk = 0``: no slope
    tracker), else it is the base's. With the survey's ``spectrum`` every ``[seabed]``
    key but ``roughness_k_hi`` (the base's) is fitted to it for the candidate's ``N`` and
    ``T_x`` (:func:`..seabed.model_fit.seabed_fit`: the walks below the fundamental's
    band, the harmonics' walk and reversion from their bands, the roughness above the
    candidate's ride-over wavenumber, :func:`..design.seabed_model.ride_over_wavenumber`),
    before the observer scale and the tracker apply; ``mount_deg`` (deg) replaces
    ``sensor.mount_deg`` (``None``: the base's).

    Raises
    ------
    ConfigError
        If the candidate changes ``N`` or ``observer_scale`` is not 1 but the base has no
        ``gains.L2_poles`` and gives its gains (``mode = "given"``): Table 2's ``L2`` is
        for the base's ``N`` only, and only placed poles can be scaled.
    """
    d = base.to_dict()
    n = int(cand.N)
    if spectrum is not None:  # the whole model from the survey, for this candidate's band
        # the ride-over wavenumber of the candidate: the vehicle's K is the base's
        k_lo = ride_over_wavenumber(base, N=n, T_x=float(cand.T_x))
        fit = seabed_fit(spectrum, n, float(cand.T_x), k_lo, float(base.seabed.roughness_k_hi))
        d["seabed"].update(fit.keys())
    if observer_scale != 1.0 and base.gains.L2_poles is None:
        raise ConfigError("gains.L2_poles", "the base gives no seabed observer poles to scale "
                          f"(observer scale {observer_scale:g})")
    if base.gains.L2_poles is not None:
        d["gains"]["L2_poles"] = [observer_scale * p for p in _poles_for(base, n) or ()]
    # the echo-sounder path's Kalman observer: its bandwidth goes as the square root of
    # the process noise, so the same factor on the bandwidth is the factor on the walks'
    # intensities (their square on the process noise)
    for key in ("mean_walk", "harmonic_walk", "slope_walk"):
        d["seabed"][key] = float(d["seabed"][key]) * observer_scale
    if not tracker:
        d["seabed"]["slope_walk"] = 0.0
    if mount_deg is not None:
        d["sensor"]["mount_deg"] = float(mount_deg)
    d["exo"].update(N=n, T_x=float(cand.T_x), amplitude=float(cand.amplitude))
    d["collocation"]["half_width"] = float(cand.half_width)
    if n != base.exo.N:
        d["collocation"].pop("method")
        d["collocation"].pop("n_points")
        if base.gains.L2_poles is None and base.gains.mode is GainMode.GIVEN:
            raise ConfigError("gains.L2_poles", f"the base gives L2 for N = {base.exo.N}; "
                              f"a candidate with N = {n} needs gains.L2_poles or "
                              "gains.mode = 'lqr' in the base configuration")
        d["gains"].pop("L2")
    data: dict[str, Any] = {sec: {k: v for k, v in vals.items() if v is not None}
                            for sec, vals in d.items() if isinstance(vals, dict)}
    data["name"] = name
    return config_toml(from_dict(data, name=name))


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a survey file; for a folder, of its ``*.tif``/``*.tiff`` tiles' names and
    digests in name order."""
    p = Path(path)
    if p.is_dir():
        h = hashlib.sha256()
        for q in sorted(q for q in p.iterdir() if q.suffix.lower() in (".tif", ".tiff")):
            h.update(q.name.encode())
            h.update(file_sha256(q).encode())
        return h.hexdigest()
    h = hashlib.sha256()
    with p.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()



def with_flown_sensor(base: Config, name: str | None) -> Config:
    """``base`` with the ``[sensor]`` the runs fly: preset ``name`` (no overrides) if given,
    else the base's own section if its preset is not ``ideal``, else
    :data:`DEFAULT_SENSOR`. Every candidate is designed for the instrument it flies with."""
    if name is not None:
        return dataclasses.replace(base, sensor=Sensor(preset=name))
    if base.sensor.preset != "ideal":
        return base
    return dataclasses.replace(base, sensor=Sensor(preset=DEFAULT_SENSOR))


