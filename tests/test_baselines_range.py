"""The baselines read the echo sounder as the regulator does (issue 19 item 5, fair rivals).

A lost echo is not a range: the Imagenex 852 reports its range scale (50 m) when it
hears nothing, the PSA-916 zero, the Ping2 NaN. ``simple`` and ``pid`` take a range
only when it passes the regulator's rule (``bf_range_ok``: finite, in
``(0, altitude_max]``, below the instrument's maximum range) and hold the last valid
seabed otherwise, as the paper's simple controller holds a stale sample.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import needs_cc

from bottomfollow.designer import sim as S
from bottomfollow.designer.config import default_config
from bottomfollow.designer.controller import baselines as B
from bottomfollow.designer.controller.flags import FLAGS
from bottomfollow.designer.instruments import PRESETS, with_overrides
from bottomfollow.designer.seabed import resolve_seabed

CFG = default_config()  # the Imagenex 852: 50 m range scale, no return = 50 m
N_PING = int(round(CFG.sampling.dt_altimeter / CFG.sampling.dt_control))
R_MAX = PRESETS["imagenex852"].echo.max_range_m
DEPTH, ALT = 40.0, 5.0


def _simple(sensor: str | None = "imagenex852") -> B.SimpleController:
    sp = B.simple_params(CFG, np.array(CFG.gains.K), np.array(CFG.gains.L1),
                         None if sensor is None else PRESETS[sensor])
    return B.SimpleController(sp)


def _settled(c: B.SimpleController, pings: int = 20) -> B.SimpleController:
    c.init(DEPTH, ALT)
    for k in range(pings * N_PING):
        c.step(DEPTH, ALT, int(k % N_PING == 0))
    return c


def test_the_rule_is_the_regulators() -> None:
    """range_valid against the regulator's bf_range_ok rule, case by case."""
    amax = CFG.limits.altitude_max
    for r, ok in ((5.0, True), (R_MAX - 1e-9, True), (R_MAX, False), (R_MAX + 3.0, False),
                  (0.0, False), (-1.0, False), (math.nan, False), (math.inf, False)):
        assert B.range_valid(r, amax, R_MAX) is ok, r
    assert not B.range_valid(amax + 1.0, amax, math.inf)  # beyond altitude_max
    assert B.range_valid(R_MAX, amax, math.inf)  # the ideal altimeter has no range scale


def test_range_max_is_the_flown_instruments() -> None:
    assert B.sensor_range_max(None) == math.inf
    assert B.sensor_range_max(PRESETS["ideal"]) == math.inf
    for name in ("imagenex852", "ping2", "psa916"):
        e = PRESETS[name].echo
        assert B.sensor_range_max(PRESETS[name]) == e.max_range_m
        sp = S.make_controller("simple", CFG, sensor=name)
        assert sp.params[B.SIMPLE_FIELDS.index("range_max")] == e.max_range_m
        pp = S.make_controller("pid", CFG, sensor=name)
        assert pp.params[B.PID_FIELDS.index("kf_range_max")] == e.max_range_m
    # no sensor given: the configuration's [sensor] (the Imagenex 852)
    sp = S.make_controller("simple", CFG)
    assert sp.params[B.SIMPLE_FIELDS.index("range_max")] == R_MAX


@pytest.mark.parametrize("bad", [R_MAX, R_MAX + 5.0, math.nan, math.inf, -math.inf, 0.0,
                                 -2.0])
def test_simple_holds_the_seabed_over_a_lost_echo(bad: float) -> None:
    c = _settled(_simple())
    zs = c.zs
    assert zs == pytest.approx(DEPTH + ALT)
    for k in range(10 * N_PING):
        u, q, flags = c.step(DEPTH, bad, int(k % N_PING == 0))
        assert math.isfinite(u) and math.isfinite(q) and abs(q) <= CFG.limits.q_max
        if k % N_PING == 0:
            assert flags & FLAGS["ALT_INVALID"]
        assert c.zs == zs  # held, bit for bit
    # a valid reading afterwards is taken again
    c.step(DEPTH, 7.0, 1)
    assert c.zs == DEPTH + 7.0


def test_simple_takes_a_range_just_below_the_scale() -> None:
    """The rule rejects the no-return value, not long ranges: 49.9 m is a seabed."""
    c = _settled(_simple())
    *_, flags = c.step(DEPTH, R_MAX - 0.1, 1)
    assert not flags & FLAGS["ALT_INVALID"] and c.zs == DEPTH + (R_MAX - 0.1)


def test_the_ideal_altimeter_has_no_range_scale() -> None:
    """Oracle of the rule being the instrument's: with the ideal altimeter a 50 m reading
    is a range (its seabed is taken), with the Imagenex 852 it is no echo."""
    ideal = _settled(_simple(None))
    ideal.step(DEPTH, R_MAX, 1)
    assert ideal.zs == DEPTH + R_MAX
    inx = _settled(_simple())
    inx.step(DEPTH, R_MAX, 1)
    assert inx.zs == pytest.approx(DEPTH + ALT)


def test_simple_checks_the_raw_range_before_the_tilt_compensation() -> None:
    """With the beam 30 deg off the vertical the no-return value compensated would be
    43 m, inside the scale: the rule reads the raw range."""
    c = _settled(_simple())
    c.set_tilt(math.radians(30.0))
    *_, flags = c.step(DEPTH, R_MAX, 1)
    assert flags & FLAGS["ALT_INVALID"] and c.zs == pytest.approx(DEPTH + ALT)
    c.step(DEPTH, 10.0, 1)
    assert c.zs == pytest.approx(DEPTH + 10.0 * math.cos(math.radians(30.0)), rel=1e-15)
    c.set_tilt(math.nan)  # no AHRS: the range as it is
    c.step(DEPTH, 10.0, 1)
    assert c.zs == DEPTH + 10.0


def test_simple_with_a_bad_depth_stays_finite() -> None:
    c = _settled(_simple())
    zs = c.zs
    for k in range(300):
        depth = math.nan if k % 3 else DEPTH
        u, q, flags = c.step(depth, ALT, 1)
        assert math.isfinite(u) and math.isfinite(q) and abs(q) <= CFG.limits.q_max
        if k % 3:
            assert flags & FLAGS["DEPTH_INVALID"] and flags & FLAGS["ALT_INVALID"]
    assert c.zs == zs and all(math.isfinite(v) for v in c.eta)
    c.init(math.nan, math.nan)  # a start without any measurement
    assert all(math.isfinite(v) for v in (*c.eta, c.zs))
    assert all(math.isfinite(v) for v in c.step(math.nan, math.nan, 1)[:2])


def test_pid_does_not_start_from_a_lost_echo() -> None:
    """A first sample without an echo is not the seabed: the filter starts at h_d below
    and the first valid range resets it (REINIT), however far off."""
    p = B.PIDController(B.pid_params(CFG, None, PRESETS["imagenex852"]))
    p.set_pitch(0.0)
    p.set_tilt(0.0)
    p.init(DEPTH, R_MAX)
    assert p.zs == DEPTH + CFG.mission.h_d
    *_, flags = p.step(DEPTH, 12.0, 1)
    assert flags & FLAGS["REINIT"] and p.zs == DEPTH + 12.0
    q = B.PIDController(B.pid_params(CFG, None, PRESETS["imagenex852"]))
    q.set_tilt(0.0)
    q.init(DEPTH, ALT)  # a valid start is fused as before, no reset
    *_, flags = q.step(DEPTH, ALT, 1)
    assert not flags & FLAGS["REINIT"]


def test_simple_does_not_dive_on_lost_echoes() -> None:
    """Closed loop on the Imagenex 852 with 30 % of the pings and 5 s bursts lost at a
    1 Hz ping rate: every lost echo used to read as a seabed 50 m below (the vehicle
    dove for it, 60-80 m into the seabed on two of these seeds); held, the vehicle
    started at h_d over a flat seabed stays within 1 m of it (loose: it keeps
    0.01 m)."""
    scn = S.Scenario(echo_loss_prob=0.3, burst_s=5.0, burst_every_s=20.0, ping_rate_hz=1.0)
    sb = resolve_seabed("family:flat:length=400")
    for seed in (1, 2, 3):
        opts = S.SimOptions(t_final=200.0, z0=float(sb.depth_at(0.0)) - CFG.mission.h_d,
                            sensor="imagenex852", scenario=scn, seed=seed)
        m = S.simulate(CFG, sb, "simple", opts, backend="auto").metrics
        assert not m["contact"] and m["altitude_min"] > CFG.mission.h_d - 1.0, \
            (seed, m["altitude_min"])


@needs_cc
@pytest.mark.parametrize("sensor", [
    with_overrides(PRESETS["imagenex852"], {"ahrs": False, "dropout_prob": 0.3}),
    with_overrides(PRESETS["imagenex852"], {"mount_deg": 20.0, "dropout_prob": 0.3}),
    with_overrides(PRESETS["psa916"], {"dropout_prob": 0.3}),
])
def test_simple_c_and_python_agree_with_lost_echoes(sensor) -> None:  # type: ignore[no-untyped-def]
    """The C core's simple and its Python twin, bit for bit in the log, with lost echoes,
    without an AHRS and with a tilted beam."""
    opts = S.SimOptions(t_final=40.0, t_ss=5.0, scenario=S.Scenario.from_config(CFG),
                        seed=4, log_dt=0.01, sensor=sensor)
    a = S.simulate(CFG, "bering", "simple", opts, backend="c")
    b = S.simulate(CFG, "bering", "simple", opts, backend="python")
    for col in S.LOG_COLUMNS:
        assert np.array_equal(a.log[col], b.log[col], equal_nan=True), col
    assert np.any(np.asarray(a.log["flags"], dtype=int) & FLAGS["ALT_INVALID"])
