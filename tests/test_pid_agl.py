"""The ``pid`` baseline's altitude-over-ground Kalman filter, its gains table and search."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
from conftest import needs_cc

from bottomfollow.designer import sim as S
from bottomfollow.designer.config import default_config
from bottomfollow.designer.controller import baselines as B
from bottomfollow.designer.controller.flags import FLAGS
from bottomfollow.designer.controller.pid_gains import PID_GAINS
from bottomfollow.designer.instruments import PRESETS, with_overrides
from bottomfollow.designer.model import build_model
from bottomfollow.designer.seabed import resolve_seabed
from bottomfollow.designer.sim import pid_search

CFG = default_config()
N_PING = int(round(CFG.sampling.dt_altimeter / CFG.sampling.dt_control))


def _pid(sensors=None, **tuning: float) -> B.PIDController:  # type: ignore[no-untyped-def]
    t = dataclasses.replace(B.PID_DEFAULTS, **tuning)
    return B.PIDController(B.pid_params(CFG, t, sensors))


def _converge(c: B.PIDController, depth: float, alt: float, pings: int = 400) -> None:
    c.set_pitch(0.0)
    c.set_tilt(0.0)
    c.init(depth, alt)
    for k in range(pings * N_PING + 1):  # ends on a fused ping
        c.step(depth, alt, int(k % N_PING == 0))


def test_steady_state_covariance_is_the_dare_solution() -> None:
    """Fed a ping every n periods, the filter's covariance after an update converges to
    the posterior of the discrete algebraic Riccati equation over one ping period:
    ``F_T = F^n``, ``Q_T = sum_k F^k Q F^k'``, ``H = [1, 0]``, ``R`` from the figures."""
    c = _pid(kf_depth_noise=0.05, kf_slope_noise=0.03)
    p = c.p
    _converge(c, 40.0, 5.0)
    dt = p["dt"]
    F = np.array([[1.0, dt], [0.0, 1.0]])
    Q = np.diag([p["kf_q_z"], p["kf_q_v"]])
    F_T, Q_T = np.eye(2), np.zeros((2, 2))
    for _ in range(N_PING):
        Q_T = F @ Q_T @ F.T + Q
        F_T = F @ F_T
    H = np.array([[1.0, 0.0]])
    R = np.array([[p["kf_r"]]])
    prior = scipy.linalg.solve_discrete_are(F_T.T, H.T, Q_T, R)
    K = prior @ H.T / float(prior[0, 0] + R[0, 0])
    post = (np.eye(2) - K @ H) @ prior
    got = np.array([[c.P[0], c.P[1]], [c.P[1], c.P[2]]])
    assert np.allclose(got, post, rtol=1e-9, atol=0.0)
    assert p["kf_r"] == pytest.approx(B.agl_noise(CFG, None) ** 2)


def test_measurement_noise_follows_the_instrument() -> None:
    """R adds the instrument's and the scenario's noises in variance (the regulator's
    figures): ping2's 0.25 m dominates, the ideal altimeter has the seabed model's
    roughness and the ``[disturbance]`` noises only. The roughness, closed form for the
    default's ``beta = 2``: ``C (1 / k_lo - 1 / k_hi)``, its AR(1) long-run variance at
    the ping spacing ``V_d T_ping`` with the correlation length ``1 / k_lo``; ``k_lo`` the
    larger of the exo band's top and the closed loop's bandwidth (the slowest pole of
    ``A_p + B_p K``) over ``V_d``."""
    d, sb = CFG.disturbance, CFG.seabed
    assert sb.roughness_beta == 2.0
    model = build_model(CFG)
    w_cl = min(abs(np.linalg.eigvals(np.asarray(model.A_p) + np.asarray(model.B_p).reshape(3, 1)
                                     @ np.asarray(CFG.gains.K).reshape(1, 3))))
    k_lo = max(1.5 * 2.0 * math.pi / CFG.exo.T_x, w_cl / CFG.mission.V_d)

    def rough(ping_s: float) -> float:
        a = math.exp(-CFG.mission.V_d * ping_s * k_lo)
        return sb.roughness_c * (1.0 / k_lo - 1.0 / sb.roughness_k_hi) * (1.0 + a) / (1.0 - a)

    ideal = math.sqrt(rough(CFG.sampling.dt_altimeter) + d.noise_altitude ** 2 / 3.0
                      + d.noise_depth ** 2 / 3.0)
    assert B.agl_noise(CFG, PRESETS["ideal"]) == pytest.approx(ideal, rel=1e-12)
    ping2 = math.sqrt(rough(1.0 / PRESETS["ping2"].echo.rate_hz) + 0.25 ** 2
                      + d.noise_altitude ** 2 / 3.0 + d.noise_depth ** 2 / 3.0)
    assert B.agl_noise(CFG, PRESETS["ping2"]) == pytest.approx(ping2, rel=1e-12)


def test_gate_rejects_an_outlier_and_widens_the_covariance() -> None:
    c = _pid()
    _converge(c, 40.0, 5.0)
    zs, (P00, P01, P11), dt = c.zs, c.P, c.p["dt"]
    *_, flags = c.step(40.0, 5.0 - 3.0, 1)  # a 3 m early echo (fish): beyond 5 sigma
    assert flags & FLAGS["ALT_OUTLIER"]
    assert c.zs == pytest.approx(zs, abs=1e-12)  # not fused (the rate is ~0)
    prior00 = P00 + dt * (P01 + P01) + dt * dt * P11 + c.p["kf_q_z"]
    assert c.P[0] == 2.0 * prior00 and c.P[2] == 2.0 * (P11 + c.p["kf_q_v"])
    *_, flags = c.step(40.0, 5.0 + 0.01, 1)  # a good reading is fused again
    assert not flags & FLAGS["ALT_OUTLIER"] and c.zs > zs + 1e-4


def test_tilt_gating_and_compensation() -> None:
    """A range taken with the beam tilted past ArduSub's cos(tilt) >= 0.71 is not used;
    within it, the range is projected on the vertical (range cos(tilt))."""
    c = _pid()
    _converge(c, 40.0, 5.0)
    zs = c.zs
    c.set_tilt(math.radians(50.0))
    *_, flags = c.step(40.0, 1.0, 1)  # wildly off: would be an outlier, but is not even tried
    assert flags & FLAGS["ALT_INVALID"] and not flags & FLAGS["ALT_OUTLIER"] and c.zs == zs
    c2 = _pid()
    _converge(c2, 40.0, 5.0)
    tilt = math.radians(30.0)
    c2.set_tilt(tilt)
    r = 5.0 / math.cos(tilt)  # the slant range to the same flat seabed
    for k in range(50 * N_PING):
        c2.step(40.0, r, int(k % N_PING == 0))
    assert c2.zs == pytest.approx(45.0, abs=1e-9)
    c3 = _pid()
    _converge(c3, 40.0, 5.0)
    c3.set_tilt(math.nan)  # no AHRS: the range is used as it is
    for k in range(50 * N_PING):
        c3.step(40.0, r, int(k % N_PING == 0))
    assert c3.zs > 45.0 + 0.5 * (r - 5.0)


def test_pitch_command_limit_below_the_tilt_gate() -> None:
    """With a body-fixed beam and an AHRS, pid's pitch command stays below the gate
    (44.8 deg less the mount and the margin); without an AHRS, the envelope's."""
    gate = math.degrees(math.acos(B.AGL_COS_TILT_MIN))
    p = B.pid_params(CFG, None, PRESETS["imagenex852"])
    assert math.degrees(p["theta_max"]) == pytest.approx(min(
        CFG.limits.theta_max_deg, gate - B.AGL_GATE_MARGIN_DEG))
    tilted = with_overrides(PRESETS["imagenex852"], {"mount_deg": 10.0})
    p = B.pid_params(CFG, None, tilted)
    assert math.degrees(p["theta_max"]) == pytest.approx(min(
        CFG.limits.theta_max_deg, gate - 10.0 - B.AGL_GATE_MARGIN_DEG))
    blind = with_overrides(PRESETS["imagenex852"], {"ahrs": False})
    assert math.degrees(B.pid_params(CFG, None, blind)["theta_max"]) == \
        pytest.approx(CFG.limits.theta_max_deg)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0, 0.0, 1e9])
def test_bad_range_keeps_outputs_finite(bad: float) -> None:
    c = _pid()
    _converge(c, 40.0, 5.0, pings=20)
    for k in range(200):
        u, q, flags = c.step(40.0, bad, int(k % N_PING == 0))
        assert math.isfinite(u) and math.isfinite(q) and abs(q) <= CFG.limits.q_max
    assert flags & FLAGS["ALT_INVALID"] or k % N_PING
    assert math.isfinite(c.zs) and all(math.isfinite(v) for v in c.P)


def test_no_echo_at_the_maximum_range_is_not_fused() -> None:
    """The Imagenex 852 reports its range scale when it hears nothing: not a seabed."""
    c = _pid(PRESETS["imagenex852"])
    _converge(c, 40.0, 5.0, pings=20)
    zs, r_max = c.zs, PRESETS["imagenex852"].echo.max_range_m
    for _ in range(int(round(2 * B.AGL_RESET_S / CFG.sampling.dt_control))):
        *_, flags = c.step(40.0, r_max, 1)
        assert flags & FLAGS["ALT_INVALID"]
    assert abs(c.zs - zs) < 1.0


def test_bad_depth_pitch_and_tilt_keep_outputs_finite() -> None:
    c = _pid()
    _converge(c, 40.0, 5.0, pings=20)
    c.set_pitch(math.nan)
    c.set_tilt(math.inf)
    for k in range(300):
        depth = math.nan if k % 3 else 40.0
        u, q, flags = c.step(depth, 5.0, 1)
        assert math.isfinite(u) and math.isfinite(q)
    assert flags & FLAGS["DEPTH_INVALID"]
    c.init(math.nan, math.nan)  # a start without any measurement
    assert all(math.isfinite(v) for v in (c.zs, c.zf, c.e_prev))


def test_long_outage_resets_the_filter() -> None:
    """No range fused for 5 s (ArduSub's timeout): the next valid reading resets the
    filter to it, whatever the gate would say."""
    c = _pid()
    _converge(c, 40.0, 5.0, pings=20)
    for _ in range(int(round(B.AGL_RESET_S / CFG.sampling.dt_control)) + 1):
        c.step(40.0, math.nan, 1)
    *_, flags = c.step(40.0, 12.0, 1)  # the seabed is 7 m deeper now
    assert flags & FLAGS["REINIT"] and c.zs == 52.0 and c.v == 0.0


def test_tuned_gains_per_preset() -> None:
    """Every preset has a tuned entry with and without an AHRS (``ideal`` once), within
    the search's box; a preset with overrides flies its preset's gains."""
    for name in PRESETS:
        keys = [name] if name == "ideal" else [name, f"{name}+no-ahrs"]
        for key in keys:
            assert key in PID_GAINS, key
            for f, (lo, hi, _log) in pid_search.SPACE.items():
                assert lo <= PID_GAINS[key][f] <= hi, (key, f)
    ping2 = B.tuned_pid(PRESETS["ping2"])
    assert ping2 == B.PIDTuning(**PID_GAINS["ping2"])
    custom = with_overrides(PRESETS["ping2"], {"noise_m": 0.1, "ahrs": False})
    assert B.tuned_pid(custom) == B.PIDTuning(**PID_GAINS["ping2+no-ahrs"])
    assert B.tuned_pid(None) == B.PIDTuning(**PID_GAINS["ideal"])


def test_make_controller_flies_the_flown_sensors_gains() -> None:
    a = S.make_controller("pid", CFG, sensor="ping2").params
    b = S.make_controller("pid", CFG, sensor="imagenex852").params
    want = B.pid_param_vector(B.pid_params(CFG, B.tuned_pid(PRESETS["ping2"]),
                                           PRESETS["ping2"]))
    assert np.array_equal(a, want) and not np.array_equal(a, b)


def test_judge_rules() -> None:
    ok = {"diverged": False, "e_ss_rms": 0.1, "q_saturated_fraction": 0.0,
          "altitude_min": 4.0}
    bad, obj, qsat = pid_search.judge([ok, dict(ok, e_ss_rms=0.4)])
    assert bad == 0.0 and obj == pytest.approx(0.5 * (math.log(0.1) + math.log(0.4)))
    assert qsat == 0.0
    assert pid_search.judge([dict(ok, altitude_min=0.5)])[0] == 1.0
    over = pid_search.judge([dict(ok, q_saturated_fraction=0.5)])[0]
    assert over == pytest.approx(0.5 - pid_search.QSAT_BUDGET)
    assert pid_search.judge([dict(ok, diverged=True)])[:2] == (math.inf, math.inf)
    assert pid_search.judge([])[0] == math.inf


@needs_cc
def test_search_is_seeded_and_keeps_the_best() -> None:
    seabed = resolve_seabed("bering")
    kw = {"budget": 3, "t_final": 20.0, "seed": 4}
    a = pid_search.search_pid(CFG, [seabed], [1], PRESETS["imagenex852"], **kw)
    b = pid_search.search_pid(CFG, [seabed], [1], PRESETS["imagenex852"], **kw)
    assert a.tuning == b.tuning and a.objective == b.objective
    assert a.evaluations == 3 and a.runs == 3
    start = pid_search.search_pid(CFG, [seabed], [1], PRESETS["imagenex852"], budget=1,
                                  t_final=20.0)
    assert start.tuning == B.PID_DEFAULTS
    assert (not a.feasible, a.objective) <= (not start.feasible, start.objective)
    with pytest.raises(ValueError, match="budget"):
        pid_search.search_pid(CFG, [seabed], [1], PRESETS["imagenex852"], budget=0)


@needs_cc
@pytest.mark.parametrize("sensor", [
    with_overrides(PRESETS["ping2"], {"ahrs": False, "dropout_prob": 0.2}),
    with_overrides(PRESETS["psa916"], {"mount_deg": 30.0, "outlier_prob": 0.1,
                                       "outlier_m": 3.0}),
])
def test_c_and_python_twins_agree(sensor) -> None:  # type: ignore[no-untyped-def]
    """No AHRS (the tilt unknown, NaN no-returns) and a tilted beam (the tilt gate
    acting): the C core and the Python twin give the same log."""
    opts = S.SimOptions(t_final=30.0, t_ss=5.0, scenario=S.Scenario.from_config(CFG),
                        seed=3, log_dt=0.01, sensor=sensor)
    a = S.simulate(CFG, "bering", "pid", opts, backend="c")
    b = S.simulate(CFG, "bering", "pid", opts, backend="python")
    for col in S.LOG_COLUMNS:
        assert np.allclose(a.log[col], b.log[col], rtol=0, atol=1e-9, equal_nan=True), col
    flags = np.asarray(a.log["flags"], dtype=int)
    assert np.any(flags & FLAGS["ALT_INVALID"])
    assert np.all(np.isfinite(a.log["q_ref"]))
