"""Safety of the shipped firmware path, ``bf_init_range`` / ``bf_step_range``, with a real
echo sounder (issue 19, item 4 a): the cases of ``tests/test_safety.py`` (capture,
pitch envelope, steep canyon, outage, gate, faults Monte Carlo), flown with every
real preset, with and without an AHRS.

Each (preset, AHRS) pair has its own design (``default_config()`` with that
``[sensor]``: the regulator is built for the instrument it flies), and the
plant measures with the design's instrument (``SimOptions(sensor=None)``): a
beam fixed to the hull, ray-cast, with its rate, latency, noise, blanking and
no-return value. The fast tier flies each pair once on the Bering capture and
the Monterey canyon; the other start altitudes, the Python reference loop, the
sinusoid and the Monte Carlo are ``slow``. The campaign over many seabeds,
timings and faults is ``python -m benchmarks.safety``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from conftest import needs_cc

from bottomfollow.designer.config import Sensor, default_config, load_config
from bottomfollow.designer.controller.flags import FLAGS
from bottomfollow.designer.controller.params import controller_params
from bottomfollow.designer.controller.reference import ReferenceController
from bottomfollow.designer.design import Design, run_design
from bottomfollow.designer.instruments import PRESETS, from_config
from bottomfollow.designer.seabed import bering_transect, monterey_canyon_transect
from bottomfollow.designer.sim import Scenario, SimOptions, make_controller, monte_carlo, simulate

ENVELOPE_DEG = default_config().limits.theta_max_deg
REAL = ("imagenex852", "ping2", "psa916")
PAIRS = [(p, a) for p in REAL for a in (True, False)]
IDS = [f"{p}-{'ahrs' if a else 'no-ahrs'}" for p, a in PAIRS]

#: The Python reference steps about 2 ms per call: the slower of these tests fly two
#: pairs (one with and one without an AHRS) in the fast tier, the others are slow.
PY_PAIRS = [pytest.param(p, a, id=i, marks=() if (p, a) in (("imagenex852", True),
                                                            ("ping2", False))
                         else pytest.mark.slow) for (p, a), i in zip(PAIRS, IDS, strict=True)]

_DESIGNS: dict[tuple[str, bool, str], tuple[Design, Any]] = {}


def _design(preset: str, ahrs: bool, base: str = "default") -> tuple[Design, Any]:
    """The design for ``preset`` with or without an AHRS (built once per module run),
    and its prepared C controller."""
    key = (preset, ahrs, base)
    if key not in _DESIGNS:
        cfg0 = default_config() if base == "default" else load_config(base)
        cfg = dataclasses.replace(cfg0, name=f"safety_{preset}_{'ahrs' if ahrs else 'noahrs'}",
                                  sensor=Sensor(preset=preset, ahrs=ahrs))
        d = run_design(cfg)
        _DESIGNS[key] = (d, make_controller("regulator", cfg, d))
    return _DESIGNS[key]


def _capture(preset: str, ahrs: bool, altitude: float) -> dict[str, Any]:
    d, setup = _design(preset, ahrs)
    sb = bering_transect()
    z0 = float(sb.depth_at(0.0)) - altitude
    r = simulate(d.cfg, sb, "regulator", SimOptions(t_final=800.0, z0=z0, sensor=None,
                                                    log_dt=None),
                 design=d, backend="c", setup=setup)
    return r.metrics


def _check_capture(m: dict[str, Any]) -> None:
    assert m["converged"], m
    assert m["theta_max_deg"] <= ENVELOPE_DEG, m
    assert m["altitude_min"] >= 0.5, m
    assert m["e_ss_inf"] <= 0.3, m


@needs_cc
@pytest.mark.parametrize(("preset", "ahrs"), PAIRS, ids=IDS)
def test_capture_range(preset: str, ahrs: bool) -> None:
    """Generated C (``bf_step_range``) in the loop, Bering transect (51-53 m deep), from
    15 m above the seabed: it converges, the pitch stays within the envelope, the
    altitude above 0.5 m, e_ss_inf within 0.3 m (the instrument's noise and latency)."""
    _check_capture(_capture(preset, ahrs, 15.0))


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize("altitude", [1.0, 1.5, 35.0])
@pytest.mark.parametrize(("preset", "ahrs"), PAIRS, ids=IDS)
def test_capture_range_all_altitudes(preset: str, ahrs: bool, altitude: float) -> None:
    """As :func:`test_capture_range` from 1, 1.5 and 35 m."""
    _check_capture(_capture(preset, ahrs, altitude))


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize(("preset", "ahrs"), PAIRS, ids=IDS)
def test_capture_range_from_50_m(preset: str, ahrs: bool) -> None:
    """From 50 m: an instrument that reaches (ping2 100 m, psa916 99.99 m) captures as
    from 15 m. At the Imagenex 852's 50 m scale the echo is at or beyond the
    maximum range until the seabed comes within it: while there is none the outage
    mode holds depth (flag ALT_OUTAGE), it never dives towards a seabed it cannot
    see; either way, no contact and the pitch within the envelope."""
    m = _capture(preset, ahrs, 50.0)
    if PRESETS[preset].echo.max_range_m > 60.0:
        _check_capture(m)
    elif not m["converged"]:
        assert m["flags_or"] & FLAGS["ALT_OUTAGE"], m
        assert not m["contact"] and m["altitude_min"] >= 45.0, m
    assert m["theta_max_deg"] <= ENVELOPE_DEG and m["altitude_min"] >= 0.5, m


@needs_cc
@pytest.mark.slow
def test_capture_range_python_reference() -> None:
    """The Python reference of ``bf_step_range`` in the Python loop (ping2 without an
    AHRS, the slowest and noisiest pair): the capture from 15 m (first 150 s) keeps
    the envelope and the altitude and gets within 1 m."""
    d, _ = _design("ping2", False)
    sb = bering_transect()
    z0 = float(sb.depth_at(0.0)) - 15.0
    r = simulate(d.cfg, sb, "regulator", SimOptions(t_final=150.0, t_ss=140.0, z0=z0,
                                                    sensor=None, log_dt=None),
                 design=d, backend="python")
    m = r.metrics
    assert m["theta_max_deg"] <= ENVELOPE_DEG, m
    assert m["altitude_min"] >= 0.5, m
    assert m["e_ss_inf"] <= 1.0, m


@pytest.mark.parametrize(("preset", "ahrs"), PY_PAIRS)
def test_capture_range_from_a_bad_observer_state(preset: str, ahrs: bool) -> None:
    """``bf_init_range`` from a range 40 m too long (it believes the seabed at 65 m; it is
    at 25 m), then the true 5 m range at the instrument's rate for 30 s with the
    vehicle held at 20 m: outputs stay within their limits and the seabed estimate
    settles on 25 m (the Kalman filter's initial covariance covers the 40 m error,
    so no gate holds it back, unlike ``bf_step``'s gate). Without an AHRS the echo
    is placed along the controller's own pitch estimate, which this open loop (the
    vehicle held still while the controller commands) drives off the vertical: the
    estimate is then only asked to be within 1.5 m (measured: 24.02 m with the
    Imagenex 852's 10 deg beam, 25.00 m with the Ping2's 25 deg one)."""
    d, _ = _design(preset, ahrs)
    params = controller_params(d)
    ctl = ReferenceController(params)
    pitch = 0.0 if ahrs else math.nan
    ctl.init_range(20.0, 45.0, pitch)
    every = int(round(1.0 / (PRESETS[preset].echo.rate_hz * d.cfg.sampling.dt_control)))
    for k in range(3000):
        u, q, f = ctl.step_range(20.0, 5.0, k % every == 0, pitch)
        assert abs(q) <= params["q_max"] and abs(u) <= params["u_max"]
    assert abs(ctl.seabed_estimate() - 25.0) < (0.1 if ahrs else 1.5)


@needs_cc
@pytest.mark.parametrize(("preset", "ahrs"), PAIRS, ids=IDS)
def test_steep_canyon_range_no_contact(preset: str, ahrs: bool,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """Monterey canyon transect (walls of 46 deg, steeper than the 45 deg envelope),
    flown with the instrument: no contact (altitude above 0.5 m), the pitch within the
    envelope; the figures are printed."""
    d, setup = _design(preset, ahrs)
    sb = monterey_canyon_transect()
    T = 0.98 * sb.length / d.cfg.mission.V_d
    m = simulate(d.cfg, sb, "regulator", SimOptions(t_final=T, sensor=None, log_dt=None),
                 design=d, backend="c", setup=setup).metrics
    with capsys.disabled():
        print(f"\nMonterey canyon, {preset} {'with' if ahrs else 'without'} AHRS: altitude_min "
              f"= {m['altitude_min']:.2f} m, theta_max = {m['theta_max_deg']:.1f} deg, "
              f"e_ss_inf = {m['e_ss_inf']:.2f} m")
    assert m["altitude_min"] > 0.5, m
    assert m["theta_max_deg"] <= ENVELOPE_DEG, m


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize(("preset", "ahrs"), PAIRS, ids=IDS)
def test_monte_carlo_range_with_faults(preset: str, ahrs: bool) -> None:
    """+/-20 % vehicle parameters, 5 % dropouts, 1 % outliers of up to 10 m, noise,
    autopilot disturbances and a vertical current, on top of the instrument's own
    errors: every run converges and none touches the seabed (8 runs per pair)."""
    d, _ = _design(preset, ahrs)
    scn = Scenario(noise_depth=0.05, noise_altitude=0.1, dropout_prob=0.05, outlier_prob=0.01,
                   outlier_size=10.0, b_u=0.01, b_q=0.01, current_amp=0.02)
    mc = monte_carlo(d.cfg, bering_transect(), runs=8, seed=7, workers=1,
                     options=SimOptions(t_final=800.0, scenario=scn, sensor=None),
                     design=d, progress=False)
    j = mc.to_json()
    assert j["sensor"] == from_config(d.cfg).name
    assert j["converged_fraction"] == 1.0, j
    assert j["altitude_min"] > 0.5, j


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize("ahrs", [True, False], ids=["ahrs", "no-ahrs"])
def test_near_seabed_accuracy_range(ahrs: bool) -> None:
    """The paper's sinusoid (``paper_sinusoid``) with the Imagenex 852 through
    ``bf_step_range``: e_ss_inf at most the paper's 0.08 m (issue 12)."""
    d, setup = _design("imagenex852", ahrs, "paper_sinusoid")
    m = simulate(d.cfg, "sinusoid", "regulator", SimOptions(t_final=1000.0, sensor=None,
                                                            log_dt=None),
                 design=d, backend="c", setup=setup).metrics
    assert m["e_ss_inf"] <= 0.08, m
    assert not m["contact"], m


def _settled(preset: str, ahrs: bool, depth: float, rng: float, steps: int
             ) -> tuple[Design, ReferenceController, float]:
    """The pair's Python reference after ``steps`` periods at a steady depth and range
    (a fresh echo every period), and the pitch it is fed (0, or NaN without an AHRS)."""
    d, _ = _design(preset, ahrs)
    ctl = ReferenceController(controller_params(d))
    pitch = 0.0 if ahrs else math.nan
    ctl.init_range(depth, rng, pitch)
    for _ in range(steps):
        ctl.step_range(depth, rng, True, pitch)
    return d, ctl, pitch


@pytest.mark.parametrize(("preset", "ahrs"), PY_PAIRS)
def test_outage_range_climbs_then_holds_depth(preset: str, ahrs: bool) -> None:
    """No echo (NaN range, fresh) for longer than safety.outage_s: ALT_OUTAGE, a
    target outage_climb_m shallower, held; the echo returns: normal mode, the seabed
    re-seeded from the first echo (placed along the AHRS pitch; without one, along
    the controller's own pitch estimate, which this open loop, the vehicle held
    still while the controller commands, leaves off the vertical)."""
    d, ctl, pitch = _settled(preset, ahrs, 40.0, 5.0, 100)
    flags = []
    for _ in range(800):
        _, _, f = ctl.step_range(40.0, math.nan, True, pitch)
        flags.append(f)
    steps = int(round(d.cfg.safety.outage_s / d.cfg.sampling.dt_control))
    assert not flags[steps // 2] & FLAGS["ALT_OUTAGE"]
    assert flags[-1] & FLAGS["ALT_OUTAGE"]
    assert ctl.outage_active == 1
    climb = d.cfg.safety.outage_climb_m
    assert ctl.z_hold + ctl.z_ref - d.cfg.mission.h_d == pytest.approx(40.0 - climb, abs=0.5)
    _, _, f = ctl.step_range(40.0, 6.0, True, pitch)
    assert ctl.outage_active == 0 and not f & FLAGS["ALT_OUTAGE"]
    if ahrs:
        assert ctl.seabed_estimate() == pytest.approx(46.0, abs=0.05)
    else:
        assert 40.0 < ctl.seabed_estimate() <= 46.05


@pytest.mark.parametrize(("preset", "ahrs"), PY_PAIRS)
def test_outliers_are_gated_range(preset: str, ahrs: bool) -> None:
    """A single echo 10 m short (a fish) over a flat seabed is rejected (ALT_OUTLIER)
    and moves the seabed estimate by less than 1 cm."""
    _, ctl, pitch = _settled(preset, ahrs, 30.0, 15.0, 300)
    before = ctl.seabed_estimate()
    _, _, f = ctl.step_range(30.0, 5.0, True, pitch)
    assert f & FLAGS["ALT_OUTLIER"]
    assert abs(ctl.seabed_estimate() - before) < 0.01
    assert np.all(np.isfinite(ctl.state))
