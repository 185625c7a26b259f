"""The table of parameters (``designer/config/parameters.py``, issue 20, item 3).

Every configuration key is listed once, every listed test exists, the stated ranges
are the loader's, the ``[sensor]`` keys marked as the simulator's are exactly those
that never reach the controller, the constants are the controller's, and
``docs/parameters.md`` is the table's. To rewrite the docs after a change of the
table::

    BF_UPDATE_GOLDEN=1 python -m pytest tests/test_parameters.py
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import json
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bottomfollow.designer.config import ConfigError, Sensor, default_config, from_dict, load_config
from bottomfollow.designer.config.parameters import (
    PARAMETERS,
    Kind,
    c_comment,
    c_comments,
    config_keys,
    constant,
    markdown,
)
from bottomfollow.designer.controller import params as controller_params_module
from bottomfollow.designer.controller.emit import render_controller
from bottomfollow.designer.design import range_observer
from bottomfollow.designer.design.range_observer import range_params
from bottomfollow.designer.instruments import from_config
from bottomfollow.designer.model.vertical import build_model

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "parameters.md"


def test_every_config_key_is_listed_once() -> None:
    listed = [p.name for p in PARAMETERS if p.kind is not Kind.CONSTANT]
    assert len(listed) == len(set(listed)), "a key is listed twice"
    assert listed == config_keys()  # every key, in the schema's order
    names = [p.name for p in PARAMETERS]
    assert len(names) == len(set(names))
    for p in PARAMETERS:
        assert p.unit and p.meaning and p.test, p.name
        assert (p.value is not None) is (p.kind is Kind.CONSTANT), p.name
        assert p.kind is not Kind.SCENARIO or p.name.startswith("sensor."), p.name


def _test_functions() -> set[str]:
    out = set()
    for path in sorted((ROOT / "tests").glob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
                out.add(f"tests/{path.name}::{node.name}")
    return out


def test_every_listed_test_exists() -> None:
    known = _test_functions()
    missing = sorted({p.test for p in PARAMETERS} - known)
    assert not missing, missing


def test_docs_table_is_up_to_date() -> None:
    text = markdown()
    if os.environ.get("BF_UPDATE_GOLDEN"):
        DOCS.write_text(text, encoding="utf-8")
    old = DOCS.read_text(encoding="utf-8") if DOCS.exists() else ""
    diff = "".join(difflib.unified_diff(old.splitlines(keepends=True),
                                        text.splitlines(keepends=True),
                                        fromfile="docs/parameters.md (committed)",
                                        tofile="docs/parameters.md (fresh)", n=1))
    assert old == text, ("docs/parameters.md is out of date; run `python3 -m "
                         "bottomfollow.designer.config.parameters > docs/parameters.md`\n"
                         + diff[:5000])


_INTERVAL = re.compile(r"^([\[(])\s*(-?[0-9.e+-]+)\s*,\s*(-?[0-9.e+-]+)\s*([\])])$")
_BOUND = re.compile(r"^(>=|<=|>|<)\s*(-?[0-9.e+-]+)$")


def _outside(rng: str, integer: bool = False) -> list[float] | None:
    """Values just outside a machine-readable range (None: the range is words)."""
    def below(b: float, closed: bool) -> float:
        if integer:
            return math.ceil(b) - 1 if closed else b
        return b - 1e-6 * max(1.0, abs(b)) if closed else b

    def above(b: float, closed: bool) -> float:
        if integer:
            return math.floor(b) + 1 if closed else b
        return b + 1e-6 * max(1.0, abs(b)) if closed else b

    m = _INTERVAL.match(rng)
    if m:
        return [below(float(m[2]), m[1] == "["), above(float(m[3]), m[4] == "]")]
    m = _BOUND.match(rng)
    if m:
        b = float(m[2])
        return [{">": below(b, False), ">=": below(b, True), "<": above(b, False),
                 "<=": above(b, True)}[m[1]]]
    return None


def _inside(rng: str, value: float) -> bool:
    m = _INTERVAL.match(rng)
    if m:
        lo, hi = float(m[2]), float(m[3])
        return ((lo < value if m[1] == "(" else lo <= value)
                and (value < hi if m[4] == ")" else value <= hi))
    m = _BOUND.match(rng)
    assert m
    b = float(m[2])
    return {">": value > b, ">=": value >= b, "<": value < b, "<=": value <= b}[m[1]]


_RANGED = [p for p in PARAMETERS if p.kind is not Kind.CONSTANT and _outside(p.range)]


@pytest.mark.parametrize("p", _RANGED, ids=[p.name for p in _RANGED])
def test_stated_ranges_are_enforced(p: Any) -> None:
    """A value just beyond each stated bound is a one-line ConfigError naming the key;
    the default (or the presets' value) is within the range."""
    section, key = p.name.split(".")
    default = p.default
    integer = isinstance(default, int) and not isinstance(default, bool)
    if section == "sensor":
        integer = key == "n_rays"
        default = None
    for v in _outside(p.range, integer) or []:
        value: float | int = int(v) if integer else v
        with pytest.raises(ConfigError) as err:
            from_dict({section: {key: value}})
        assert err.value.field == p.name, (value, str(err.value))
        assert "\n" not in str(err.value)
    if isinstance(default, int | float) and not isinstance(default, bool):
        assert _inside(p.range, float(default)), (p.name, default)


def _range_params(cfg: Any) -> str:
    S = np.asarray(build_model(cfg).S, dtype=float)
    return json.dumps(range_params(cfg, S, float(cfg.sampling.dt_control)), sort_keys=True)


@pytest.mark.parametrize("section", ["range_observer", "seabed"])
def test_range_observer_keys_reach_the_controller(section: str) -> None:
    """Every [range_observer] and [seabed] key changes the echo-sounder path's constants
    (with an AHRS or, for the no-AHRS pitch noise, without)."""
    with_ahrs = default_config()
    without = dataclasses.replace(with_ahrs, sensor=Sensor(ahrs=False))
    for f in dataclasses.fields(getattr(with_ahrs, section)):
        v = getattr(getattr(with_ahrs, section), f.name)
        new: Any = (not v) if isinstance(v, bool) else (0.5 * v if v else 0.1)
        assert any(_range_params(dataclasses.replace(cfg, **{section: dataclasses.replace(
            getattr(cfg, section), **{f.name: new})})) != _range_params(cfg)
            for cfg in (with_ahrs, without)), f.name


#: A value of each [sensor] key unlike every preset's.
_SENSOR_BUMP: dict[str, Any] = dict(mount_deg=5.0, beam_deg=20.0, n_rays=1, min_range_m=0.9,
                    max_range_m=30.0, rate_hz=2.0, sound_speed_mps=1400.0,
                    processing_delay_s=0.3, noise_m=0.2, noise_rel=0.01, dropout_prob=0.2,
                    no_return="max_range", outlier_prob=0.1, outlier_m=4.0, sidelobe_deg=20.0,
                    sidelobe_incidence_deg=30.0, pitch_noise_deg=3.0, pitch_bias_deg=5.0,
                    depth_noise_m=0.3, depth_rate_hz=2.0, ahrs=False)


def test_sensor_keys_reach_the_controller_or_are_marked() -> None:
    """The [sensor] keys marked SCENARIO in the table are exactly those that change no
    constant of the controller, on every preset (issue 20: seven of them)."""
    keys = [f.name for f in dataclasses.fields(Sensor) if f.name != "preset"]
    assert set(_SENSOR_BUMP) == set(keys)
    base = load_config("real_seabed")
    reaches = set()
    for preset in ("imagenex852", "ping2", "psa916"):
        b = dataclasses.replace(base, sensor=Sensor(preset=preset))
        ref = _range_params(b)
        for k in keys:
            c = dataclasses.replace(base, sensor=Sensor(preset=preset, **{k: _SENSOR_BUMP[k]}))
            if _range_params(c) != ref:
                reaches.add(k)
    scenario = {p.name.split(".")[1] for p in PARAMETERS if p.kind is Kind.SCENARIO}
    assert scenario == set(keys) - reaches
    assert len(scenario) == 7


def test_constants_are_the_controllers(default_design: Any) -> None:
    """The compiled-in constants are the table's: in the generated C and in the modules
    that compute the controller's parameters."""
    c = (ROOT / "generated" / "bf_controller.c").read_text() + \
        (ROOT / "generated" / "bf_controller.h").read_text()

    def macro(name: str) -> float:
        m = re.search(rf"#define {name} (?:BF_R\()?([-0-9.e+]+)", c)
        assert m, name
        return float(m[1])

    assert macro("BF_THETA_EST_MAX") == pytest.approx(math.radians(constant("THETA_EST_MAX_DEG")),
                                                      rel=1e-15)
    for name in ("DEPTH_MAX", "STATE_MAX", "RECENTER_M", "ALT_AGE_CAP", "P_MIN"):
        assert macro(f"BF_{name}") == constant(name), name
    assert macro("BF_HIST") <= constant("HIST_MAX")
    p = controller_params_module.controller_params(default_design)
    cfg = default_design.cfg
    K = cfg.gains.K
    theta_env = math.radians(cfg.limits.theta_max_deg - cfg.safety.pitch_margin_deg)
    assert cfg.safety.depth_error_max is None
    assert p["e_max"] == pytest.approx(
        constant("DEPTH_ERROR_GLIDE_FRACTION") * theta_env * abs(K[2]) / abs(K[0]), rel=1e-15)
    r = p["range"]
    incidence = from_config(cfg).echo.sidelobe_incidence_deg
    assert r["lobe_reach"] == pytest.approx(
        math.radians(incidence) + constant("LOBE_REACH_SIGMAS") * r["sigma_pitch"], rel=1e-15)
    assert range_observer.P_MIN == constant("P_MIN")
    # the C comments come from the table
    assert "deeper than any AUV rating" in c_comment("BF_DEPTH_MAX")
    with pytest.raises(KeyError):
        c_comment("BF_NO_SUCH_MACRO")


def _c_comments_of(text: str) -> dict[str, str]:
    """Name -> comment of every ``#define NAME value  /* comment */`` of ``text`` and of
    every ``static const`` array whose line follows a one-line comment."""
    out = {}
    lines = text.splitlines()
    for i, line in enumerate(lines):
        m = re.match(r"#define (\w+) .*?  /\* (.*) \*/$", line)
        if m:
            out[m.group(1)] = m.group(2)
        m = re.match(r"static const \w+ (\w+)\[", line)
        prev = re.match(r"/\* (.*) \*/$", lines[i - 1])
        if m and prev:
            out[m.group(1)] = prev.group(1)
    return out


@pytest.mark.parametrize("which", ["default_design", "sinusoid_design"])
def test_c_comments_are_the_tables(which: str, request: pytest.FixtureRequest) -> None:
    """Every C macro or array of a table row carries :func:`c_comment` (passed to the
    templates as ``c_docs``); the switches are ``#if`` on ``range_observer.tracker``."""
    design = request.getfixturevalue(which)
    files = render_controller(design)
    found = _c_comments_of(files["bf_controller.h"] + "\n" + files["bf_controller.c"])
    defined = {n: c for n, c in c_comments().items() if n in found}
    assert len(defined) >= 40  # BF_TAB_* depend on the table; BF_SPREAD is no macro
    for name, comment in defined.items():
        assert found[name] == comment, name
    c = files["bf_controller.c"]
    on = design.cfg.seabed.slope_walk > 0.0
    assert f"#define BF_TRACKER {int(on)}  " in c
    assert "#if BF_TRACKER\n" in c
    # no `if` on a compile-time constant
    assert not re.search(r"if \((kf && )?BF_(TRACKER|HALF_BEAM|SIDELOBE|TRK_SHRINK2)\b", c)
    assert "BF_RANGE_VERTICAL ?" not in c
    # the plane's slope in the row, the prediction, the slope, the law and the layer
    assert ("h[BF_N_XI] = d;" in c) and (c.count("#if BF_TRACKER") >= 5)


def test_tracker_follows_from_the_slope_walk() -> None:
    """The plane's slope is the exo-state's filter of the model's slope process: on with
    ``seabed.slope_walk > 0``, off (compiled out) with none (the sinusoid's model); the old
    hand-set keys of ``[range_observer]`` and the removed ``seabed.depth_walk`` are errors
    naming the field and what replaces it."""
    assert json.loads(_range_params(default_config()))["tracker"]
    assert load_config("paper_sinusoid").seabed.slope_walk == 0.0
    assert not json.loads(_range_params(load_config("paper_sinusoid")))["tracker"]
    assert not json.loads(_range_params(from_dict({"seabed": {"slope_walk": 0.0}})))["tracker"]
    for key in ("tracker", "tracker_slope_noise", "process_gain", "sigma_min_m",
                "harmonic_damping"):
        with pytest.raises(ConfigError, match=r"\[seabed\]") as err:
            from_dict({"range_observer": {key: 0.0}})
        assert err.value.field == f"range_observer.{key}"
    with pytest.raises(ConfigError, match="mean_walk") as err:
        from_dict({"seabed": {"depth_walk": 0.01}})
    assert err.value.field == "seabed.depth_walk"
