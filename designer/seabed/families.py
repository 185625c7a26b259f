"""Synthetic seabed families, named by a specification string.

The campaigns of the project (safety, benchmarks against the physical limit)
fly families of seabeds that no shipped survey holds: sand waves, boulder
fields, ramps, steps, seamounts, shelf edges. Each family is a deterministic
function of its parameters (a ``seed`` where it is random), so a run is
replayed from one string on the command line::

    bottomfollow simulate real_seabed --seabed family:sandwaves:wavelength=8,amplitude=1.5

Specification: ``family:NAME[:KEY=VALUE,...]``. Every family takes
``depth`` (the mean or reference depth, m, default 48), ``length`` (m,
default 600) and ``spacing`` (m, default 0.25), besides its own keys
(:data:`FAMILIES`, with defaults and the ranges the campaigns draw from).
Depth is positive down, so a feature that rises towards the vehicle *lowers*
the depth.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .profile import FloatArray, Seabed, SeabedError

#: Keys every family takes: default and allowed range (m).
COMMON: dict[str, tuple[float, float, float]] = {
    "depth": (48.0, 10.0, 5000.0),
    "length": (600.0, 10.0, 100000.0),
    "spacing": (0.25, 0.01, 10.0),
}


@dataclass(frozen=True)
class Family:
    """One family: its keys with (default, low, high) and the profile it draws.

    ``draw`` gives the ranges a campaign samples each key from (a subset of
    the allowed range); keys absent from ``draw`` keep their default.
    """

    keys: dict[str, tuple[float, float, float]]
    draw: dict[str, tuple[float, float]]
    profile: Callable[[FloatArray, dict[str, float]], FloatArray]
    doc: str


def _sandwaves(x: FloatArray, p: dict[str, float]) -> FloatArray:
    phase = np.random.default_rng(int(p["seed"])).uniform(0.0, 2.0 * math.pi)
    return p["depth"] + p["amplitude"] * np.sin(2.0 * math.pi * x / p["wavelength"] + phase)


def _boulders(x: FloatArray, p: dict[str, float]) -> FloatArray:
    rng = np.random.default_rng(int(p["seed"]))
    count = rng.poisson(p["density"] * x[-1] / 100.0)
    z = np.full_like(x, p["depth"])
    for _ in range(int(count)):
        c = rng.uniform(0.0, x[-1])
        h = rng.uniform(0.3, 1.0) * p["height"]
        w = rng.uniform(0.5, 1.0) * p["width"]
        z -= h * np.exp(-(((x - c) / w) ** 2))
    return z


def _periodic_trapezoid(x: FloatArray, up: float, down: float, height: float,
                        top: float, bottom: float, lead: float) -> FloatArray:
    """Height above the base (m) of a train: lead, rise, top, fall, bottom, rise, ..."""
    run_up, run_down = height / up, height / down
    period = run_up + top + run_down + bottom
    s = np.mod(np.maximum(x - lead, 0.0), period)
    # before the lead s = 0, where the train is at its base
    return np.where(s < run_up, s * up,
                    np.where(s < run_up + top, height,
                             np.where(s < run_up + top + run_down,
                                      height - (s - run_up - top) * down, 0.0)))


def _ramp_train(x: FloatArray, p: dict[str, float], slope_deg: float) -> FloatArray:
    """Up by ``height`` at ``slope_deg``, a plateau, down at ``slope_deg``, a plateau, ..."""
    t = math.tan(math.radians(slope_deg))
    return p["depth"] - _periodic_trapezoid(x, t, t, p["height"], p["plateau"], p["plateau"],
                                            p["lead"])


def _ramps(x: FloatArray, p: dict[str, float]) -> FloatArray:
    return _ramp_train(x, p, p["slope_deg"])


def _steps(x: FloatArray, p: dict[str, float]) -> FloatArray:
    # a step is a ramp of 80 degrees (vertical within the sampling)
    return _ramp_train(x, p, 80.0)


def _seamounts(x: FloatArray, p: dict[str, float]) -> FloatArray:
    centres = np.arange(p["lead"] + 2.0 * p["width"], x[-1] + p["spacing_m"], p["spacing_m"])
    z = np.full_like(x, p["depth"])
    for c in centres:
        z -= p["height"] * np.exp(-(((x - c) / p["width"]) ** 2))
    return z


def _shelf(x: FloatArray, p: dict[str, float]) -> FloatArray:
    # flat shelf, an edge that drops at drop_deg, a floor, a rise at rise_deg: the base
    # is the floor, so the shelf is the trapezoid's top seen from below
    down = math.tan(math.radians(p["drop_deg"]))
    up = math.tan(math.radians(p["rise_deg"]))
    # start on the shelf: shift by the rise so that x = 0 is on the top
    shift = p["drop"] / up
    h = _periodic_trapezoid(x + shift, up, down, p["drop"], p["plateau"], p["floor"], 0.0)
    return p["depth"] + p["drop"] - h


def _flat(x: FloatArray, p: dict[str, float]) -> FloatArray:
    return np.full_like(x, p["depth"])


def _sinusoid_flat_start(x: FloatArray, p: dict[str, float]) -> FloatArray:
    # the paper's 48 + 5 sin(0.2 (x - lead) + pi/4) after a flat lead at its start value
    s = np.maximum(x - p["lead"], 0.0)
    return p["depth"] + 5.0 * np.sin(0.2 * s + math.pi / 4.0)


_SEED = (0.0, 0.0, 999999.0)

#: The families by name.
FAMILIES: dict[str, Family] = {
    "flat": Family({}, {}, _flat, "a level seabed"),
    "sandwaves": Family(
        {"wavelength": (8.0, 1.0, 1000.0), "amplitude": (0.5, 0.0, 50.0), "seed": _SEED},
        {"wavelength": (5.0, 40.0), "amplitude": (0.2, 1.5)}, _sandwaves,
        "amplitude * sin(2 pi x / wavelength + phase), the phase drawn from seed"),
    "boulders": Family(
        {"density": (3.0, 0.0, 100.0), "height": (1.0, 0.0, 10.0), "width": (1.5, 0.2, 20.0),
         "seed": _SEED},
        {"density": (1.0, 6.0), "height": (0.3, 1.5), "width": (0.5, 3.0)}, _boulders,
        "Gaussian bumps, density per 100 m (Poisson), height and width up to the given ones"),
    "ramps": Family(
        {"slope_deg": (15.0, 0.1, 80.0), "height": (20.0, 0.0, 500.0),
         "plateau": (60.0, 0.0, 10000.0), "lead": (40.0, 0.0, 10000.0)},
        {"slope_deg": (5.0, 30.0), "height": (5.0, 25.0), "lead": (20.0, 80.0)}, _ramps,
        "up at slope_deg by height, a plateau, down at slope_deg, a plateau, repeated"),
    "steps": Family(
        {"height": (2.0, 0.0, 50.0), "plateau": (80.0, 1.0, 10000.0),
         "lead": (40.0, 0.0, 10000.0)},
        {"height": (0.5, 4.0), "lead": (20.0, 80.0)}, _steps,
        "steps up by height, a plateau, down by height, a plateau, repeated"),
    "seamounts": Family(
        {"height": (15.0, 0.0, 500.0), "width": (30.0, 1.0, 10000.0),
         "spacing_m": (200.0, 10.0, 100000.0), "lead": (0.0, 0.0, 10000.0)},
        {"height": (5.0, 20.0), "width": (20.0, 60.0)}, _seamounts,
        "Gaussian mounts of height and width (1/e half-width), every spacing_m"),
    "shelf": Family(
        {"drop": (4.0, 0.0, 500.0), "drop_deg": (35.0, 0.1, 80.0), "rise_deg": (20.0, 0.1, 80.0),
         "plateau": (60.0, 0.0, 10000.0), "floor": (30.0, 0.0, 10000.0)},
        {"drop": (2.0, 15.0), "drop_deg": (10.0, 45.0), "rise_deg": (5.0, 30.0)}, _shelf,
        "a shelf, an edge dropping by drop at drop_deg, a floor, a rise at rise_deg, repeated"),
    "sinusoid_flat_start": Family(
        {"lead": (30.0, 0.0, 10000.0)}, {"lead": (0.0, 60.0)}, _sinusoid_flat_start,
        "the paper's sinusoid (depth + 5 sin(0.2 s + pi/4)) after a flat lead at its start value"),
}

#: Family names, for messages and ``--help``.
FAMILY_NAMES = tuple(FAMILIES)


def _parse(spec: str) -> tuple[str, dict[str, float]]:
    usage = ("expected family:NAME[:KEY=VALUE,...] with NAME one of "
             + ", ".join(FAMILY_NAMES))
    parts = spec.split(":")
    if len(parts) not in (2, 3) or parts[0].strip().lower() != "family":
        raise SeabedError(f"seabed {spec!r}: {usage}")
    name = parts[1].strip().lower()
    fam = FAMILIES.get(name)
    if fam is None:
        raise SeabedError(f"seabed {spec!r}: unknown family {name!r}; {usage}")
    keys = {**COMMON, **fam.keys}
    values = {k: v[0] for k, v in keys.items()}
    if len(parts) == 3 and parts[2].strip():
        for item in parts[2].split(","):
            key, sep, text = item.partition("=")
            key = key.strip().lower()
            if not sep or key not in keys:
                raise SeabedError(f"seabed {spec!r}: {item.strip()!r} is not KEY=VALUE with KEY "
                                  f"one of {', '.join(keys)}")
            try:
                v = float(text)
            except ValueError:
                raise SeabedError(f"seabed {spec!r}: {key} = {text.strip()!r} is not a number"
                                  ) from None
            lo, hi = keys[key][1], keys[key][2]
            if not (math.isfinite(v) and lo <= v <= hi):
                raise SeabedError(f"seabed {spec!r}: {key} = {text.strip()} is outside "
                                  f"[{lo:g}, {hi:g}]")
            values[key] = v
    if values["spacing"] > values["length"] / 2.0:
        raise SeabedError(f"seabed {spec!r}: spacing must be at most half the length")
    return name, values


def family_seabed(spec: str) -> Seabed:
    """The seabed of a ``family:NAME[:KEY=VALUE,...]`` specification.

    Parameters
    ----------
    spec : str
        See the module docstring; keys and ranges in :data:`FAMILIES` and
        :data:`COMMON`.

    Returns
    -------
    Seabed
        Sampled every ``spacing`` m over ``length`` m, named by the canonical
        specification (every key spelled out), so that it replays exactly.

    Raises
    ------
    SeabedError
        On an unknown family or key, a value that is not a number or is out of
        range, or a profile that would reach above the sea surface.
    """
    name, values = _parse(spec)
    fam = FAMILIES[name]
    n = int(math.floor(values["length"] / values["spacing"] + 1e-9)) + 1
    x = np.arange(n, dtype=np.float64) * values["spacing"]
    depth = fam.profile(x, values)
    canonical = family_spec(name, values)
    if float(np.min(depth)) < 0.0:
        raise SeabedError(f"seabed {spec!r}: the profile reaches above the surface "
                          f"(least depth {float(np.min(depth)):.3g} m); raise depth")
    return Seabed(x=x, depth=depth, name=canonical, source=f"synthetic: {fam.doc}")


def family_spec(name: str, values: dict[str, float]) -> str:
    """The canonical specification of a family member (every key, ``%.6g``)."""
    keys = {**COMMON, **FAMILIES[name].keys}
    return f"family:{name}:" + ",".join(f"{k}={values.get(k, keys[k][0]):.6g}" for k in keys)


def draw_family(name: str, rng: np.random.Generator, **fixed: float) -> str:
    """A random member of a family: its keys drawn uniformly from ``Family.draw``.

    Parameters
    ----------
    name : str
        A key of :data:`FAMILIES`.
    rng : numpy.random.Generator
        The source of randomness (the seed of a random family is drawn from it).
    **fixed : float
        Keys to set instead of drawing them (e.g. ``length``).

    Returns
    -------
    str
        The canonical specification (:func:`family_spec`), for :func:`family_seabed`.
    """
    fam = FAMILIES[name]
    values = {k: v[0] for k, v in {**COMMON, **fam.keys}.items()}
    for key, (lo, hi) in fam.draw.items():
        values[key] = float(rng.uniform(lo, hi))
    if "seed" in fam.keys:
        values["seed"] = float(rng.integers(0, 10**6))  # exact in %.6g
    values.update(fixed)
    return family_spec(name, values)
