"""The echo-sounder path ``bf_init_range`` / ``bf_step_range`` (design notes, item 15).

* oracles: the measurement row is ``F expm(S d / V_d)``; over a flat seabed the first
  echo of a tilted pencil beam gives ``depth + r cos(theta + mount)``; the Kalman
  filter's covariance stays symmetric and positive;
* C (gcc and clang, double) equals the Python reference bit for bit on seeded
  random sequences with latency, a wide beam and no AHRS; float stays finite,
  saturated and close;
* hostile inputs (NaN, Inf, negative, beyond the maximum range, pitch beyond +/-90
  deg) give finite, saturated outputs in both;
* bad sensor configuration is exit 2 naming the field.
"""

from __future__ import annotations

import dataclasses
import math
import shlex
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm
from test_codegen import INPUT_BITS, TOL_FLOAT, Builds, _cast

from bottomfollow.designer.cli import main
from bottomfollow.designer.config import Sensor, default_config
from bottomfollow.designer.controller.params import controller_params
from bottomfollow.designer.controller.reference import ReferenceController
from bottomfollow.designer.design import Design, run_design
from bottomfollow.designer.model import build_model

HOSTILE = (math.nan, math.inf, -math.inf, -1.0, 0.0, 1e-30, 5.0, 99.99, 100.0, 1e6, -1e6,
           2.0, -2.0, 7.0)


def _design(sensor: Sensor, name: str) -> Design:
    cfg = dataclasses.replace(default_config(), name=name, sensor=sensor)
    return run_design(cfg)


@pytest.fixture(scope="module")
def designs() -> dict[str, Design]:
    return {
        "imagenex852": _design(Sensor(preset="imagenex852"), "rng_imagenex"),
        "ping2": _design(Sensor(preset="ping2"), "rng_ping2"),
        "psa916_noahrs": _design(Sensor(preset="psa916", ahrs=False, mount_deg=10.0),
                                 "rng_psa916"),
        # no roughness in the seabed model: every gated echo is an independent one
        "imagenex852_smooth": run_design(dataclasses.replace(
            default_config(), name="rng_smooth", sensor=Sensor(preset="imagenex852"),
            seabed=dataclasses.replace(default_config().seabed, roughness_c=0.0))),
    }


@pytest.fixture(scope="module")
def builds(tmp_path_factory: pytest.TempPathFactory) -> Builds:
    return Builds(tmp_path_factory.mktemp("bf_range"))


def _with_plane(model: object, V_d: float) -> tuple[np.ndarray, np.ndarray]:
    """The exo-system with the plane's slope ``s`` appended (``xi_0' = V_d s`` in time):
    ``S``, ``F`` of the filter (docs/seabed-model.md), from the model's own."""
    S = np.asarray(model.S, dtype=float)  # type: ignore[attr-defined]
    n = S.shape[0]
    Sk = np.zeros((n + 1, n + 1))
    Sk[:n, :n] = S
    Sk[0, n] = V_d
    Fk = np.append(np.asarray(model.F, dtype=float), 0.0)  # type: ignore[attr-defined]
    return Sk, Fk


def test_measurement_row_is_the_rotated_exo_output() -> None:
    """``H(d)``, ``Phi`` and the slope against ``F exp(S d / V_d)`` of the exo-system with
    the plane's slope (default ``[seabed]``: a slope walk), the harmonics damped."""
    cfg = default_config()
    model = build_model(cfg)
    ref = ReferenceController(controller_params(run_design(cfg)))
    assert ref.tracker and ref.n_kf == ref.n_xi + 1
    Sk, Fk = _with_plane(model, cfg.mission.V_d)
    nh = len(model.F) - 1
    rng = np.random.default_rng(4)
    lam = cfg.seabed.harmonic_reversion  # 1/m, as Phi per V_d dt
    for d in (-7.3, 0.0, 2.5, 41.0):
        # the prediction's own row: the harmonics damped by exp(-lam |d|) (notes, item 17)
        damp_d = np.diag([1.0] + [math.exp(-lam * abs(d))] * nh + [1.0])
        want = Fk @ expm(Sk * d / cfg.mission.V_d) @ damp_d
        assert np.allclose(ref._row(d), want, atol=1e-13)
        xi = rng.normal(size=want.size)
        h = 1e-5
        num = (np.asarray(ref._row(d + h)) @ xi - np.asarray(ref._row(d - h)) @ xi) / (2 * h)
        assert ref._slope(list(xi), d) == pytest.approx(num, rel=1e-6, abs=1e-9)
    # Phi = exp(S dt) with the harmonic blocks damped by exp(-harmonic_reversion V_d dt)
    dt = cfg.sampling.dt_control
    phi = np.asarray(controller_params(run_design(cfg))["range"]["Phi"])
    rho = math.exp(-cfg.seabed.harmonic_reversion * dt * cfg.mission.V_d)
    damp = np.diag([1.0] + [rho] * nh + [1.0])
    assert rho < 1.0
    assert np.allclose(phi, damp @ expm(Sk * dt), atol=1e-15)
    # without the slope walk: no plane, the model's own exo-system
    flat = dataclasses.replace(cfg, seabed=dataclasses.replace(
        cfg.seabed, harmonic_reversion=0.0, slope_walk=0.0))
    phi0 = np.asarray(controller_params(run_design(flat))["range"]["Phi"])
    assert np.allclose(phi0, expm(np.asarray(model.S) * dt), atol=1e-15)


def test_flat_seabed_pencil_beam_places_the_echo(designs: dict[str, Design]) -> None:
    d = designs["imagenex852"]
    p = controller_params(d)
    ref = ReferenceController(p)
    depth, h, pitch = 40.0, 6.0, math.radians(20.0)
    r = h / math.cos(pitch)  # the axis ray of a tilted beam over a flat seabed
    ref.init_range(depth, r, pitch)
    # the first echo of a 10-degree cone over a flat seabed is the nearest point: the
    # vertical when the cone holds it; here it does not, so the cone's edge at 15 deg
    edge = pitch - p["range"]["half_beam"]
    assert ref.z_s_hold + ref.z_ref == pytest.approx(depth + r * math.cos(edge), abs=1e-12)
    # steady flight level over the flat seabed at the true range: the estimate settles
    for _ in range(3000):
        ref.step_range(depth, h / math.cos(edge), 1, pitch)
    assert ref.seabed_estimate() == pytest.approx(depth + h, abs=0.05)
    n = ref.n_kf
    P = np.asarray(ref.P).reshape(n, n)
    assert np.array_equal(P, P.T)
    assert np.all(np.linalg.eigvalsh(P) > 0.0)


def _sequence(n: int, seed: int) -> list[tuple[float, float, int, float]]:
    """Plausible-but-rough inputs: a slow climb over a wavy seabed, noise, dropouts,
    outliers, no-return values, pitch noise and NaN pitch spells."""
    g = np.random.default_rng(seed)
    out = []
    for k in range(n):
        t = 0.01 * k
        depth = 45.0 - 0.05 * t + 0.02 * g.standard_normal()
        pitch = 0.3 * math.sin(0.2 * t) + 0.01 * g.standard_normal()
        rng = 5.0 + 2.0 * math.sin(0.1 * t) + 0.1 * g.standard_normal()
        u = g.uniform()
        if u < 0.03:
            rng = math.nan
        elif u < 0.05:
            rng = rng - 3.0 * g.uniform()
        elif u < 0.06:
            rng = 0.0
        elif u < 0.07:
            rng = 200.0
        if 3000 <= k < 3400:
            pitch = math.nan
        out.append((depth, rng, int(k % 10 == 0), pitch))
    return out


# the default sensor in the quick tier; the other two (6000 Python reference steps and
# the float one-step check each) in the slow one
@pytest.mark.parametrize("which", ["imagenex852", pytest.param("ping2", marks=pytest.mark.slow),
                                   pytest.param("psa916_noahrs", marks=pytest.mark.slow)])
def test_c_equals_python_bitwise(which: str, designs: dict[str, Design], builds: Builds
                                 ) -> None:
    design = designs[which]
    seq = _sequence(6000, seed={"imagenex852": 1, "ping2": 2, "psa916_noahrs": 3}[which])
    params = controller_params(design)
    for real in ("double", "float"):
        cast = _cast(real)
        ref = ReferenceController(params)
        ref.init_range(cast(seq[0][0]), cast(seq[0][1]), cast(seq[0][3]))
        out_p = [ref.step_range(cast(a), cast(b), f, cast(p)) for a, b, f, p in seq]
        for cc in ("gcc", "clang"):
            c = builds.controller(design, real, cc)
            c.init_range(seq[0][0], seq[0][1], seq[0][3])
            out_c = [c.step_range(*s) for s in seq]
            uc = np.array(out_c)
            up = np.array(out_p)
            lim = np.array([params["u_max"], params["q_max"]])
            assert np.all(np.isfinite(uc[:, :2])) and np.all(np.abs(uc[:, :2]) <= lim)
            if real == "double":
                assert np.array_equal(uc, up), (which, cc)
                snap_c, snap_p = c.snapshot(), ref.snapshot()
                for key, val in snap_p.items():
                    assert np.array_equal(np.asarray(snap_c[key], dtype=float),
                                          np.asarray(val, dtype=float)), key
            else:
                # single precision: the input flags agree; the commands are compared
                # one step at a time from the C controller's own state (the rounding
                # of one step), as tests/test_codegen.py does for bf_step
                fc, fp = uc[:, 2].astype(int), up[:, 2].astype(int)
                assert np.mean((fc & INPUT_BITS) == (fp & INPUT_BITS)) > 0.99
                c.init_range(seq[0][0], seq[0][1], seq[0][3])
                worst = 0.0
                worst_start = 0.0
                for k, st in enumerate(seq):
                    if k % 50 == 49:
                        ref.restore(c.snapshot())
                        a = np.array(ref.step_range(cast(st[0]), cast(st[1]), st[2],
                                                    cast(st[3]))[:2])
                        b = np.array(c.step_range(*st)[:2])
                        err = float(np.max(np.abs(a - b) / np.maximum(1, abs(a))))
                        if k < 100:
                            worst_start = max(worst_start, err)
                        else:
                            worst = max(worst, err)
                    else:
                        c.step_range(*st)
                print(f"float one-step {which} {cc}: {worst:.2e}, first second "
                      f"{worst_start:.2e}")
                # the first second: the covariance is still near P0 and the altitude floor
                # acts on F P F^T, which comes out of cancelling terms of ~40 m^2 (mean and
                # cosine state anticorrelated): float loses digits there (stop 16 measured
                # 3.8e-4 at step 39 of the ping2 sequence; step 49: 1.6e-4 since the Kalman
                # correction follows the actual ping interval)
                assert worst_start <= 5.0 * TOL_FLOAT, (which, cc, worst_start)
                # the echo's placement adds sinf/cosf of the beam angle and of each
                # harmonic, and the Kalman gain: measured 7e-6 to 1.1e-5 (the same
                # tolerance as bf_step)
                assert worst <= TOL_FLOAT, (which, cc, worst)


# double (bitwise and finite) in the quick tier, float (finite) in the slow one
@pytest.mark.parametrize("real", ["double", pytest.param("float", marks=pytest.mark.slow)])
def test_hostile_inputs_finite_and_saturated(real: str, designs: dict[str, Design],
                                             builds: Builds) -> None:
    design = designs["ping2"]
    p = controller_params(design)
    c = builds.controller(design, real)
    ref = ReferenceController(p)
    cast = _cast(real)
    pitches = (math.nan, math.inf, -math.inf, 2.0, -2.0, math.radians(95.0), 0.1, -0.4)
    for d0 in HOSTILE[:6]:
        for r0 in HOSTILE:
            c.init_range(d0, r0, 0.1)
            ref.init_range(cast(d0), cast(r0), cast(0.1))
            for depth in (40.0, d0):
                for rng in HOSTILE:
                    for pitch in pitches:
                        for fresh in (0, 1):
                            uc, qc, fc = c.step_range(depth, rng, fresh, pitch)
                            up, qp, fp = ref.step_range(cast(depth), cast(rng), fresh,
                                                        cast(pitch))
                            for v, lim in ((uc, p["u_max"]), (qc, p["q_max"]),
                                           (up, p["u_max"]), (qp, p["q_max"])):
                                assert math.isfinite(v) and abs(v) <= lim
                            if real == "double":
                                assert (uc, qc, fc) == (up, qp, fp)
            assert np.all(np.isfinite(c.state()))
    assert c.lib.bf_step_range(None, 1.0, 1.0, 1, 0.0, None, None) != 0
    c.lib.bf_init_range(None, 1.0, 1.0, 0.0)


@pytest.mark.parametrize(("line", "field"), [
    ('preset = "nope"', "sensor.preset"), ("beam_deg = 0.0", "sensor.beam_deg"),
    ("beam_deg = 90.0", "sensor.beam_deg"), ("mount_deg = 46", "sensor.mount_deg"),
    ("mount_deg = -50", "sensor.mount_deg"), ("rate_hz = -5", "sensor.rate_hz"),
    ("processing_delay_s = -0.1", "sensor.processing_delay_s"),
    ("depth_rate_hz = -1", "sensor.depth_rate_hz"), ("ahrs = 3", "sensor.ahrs"),
    ("processing_delay_s = 30.0", "sensor.processing_delay_s"),
])
def test_bad_sensor_config_is_exit_2(line: str, field: str, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"[sensor]\n{line}\n")
    for cmd in (["design", str(cfg), "--out", str(tmp_path / "o")],
                ["simulate", str(cfg), "--seabed", "sinusoid", "--t-final", "5"]):
        code = main(cmd)
        out = capsys.readouterr()
        assert code == 2, (cmd, out.out, out.err)
        assert field in out.err and "Traceback" not in out.err
        assert len(out.err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_unknown_sensor_option_is_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["simulate", "--seabed", "sinusoid", "--sensor", "sonar9000"])
    err = capsys.readouterr().err
    assert code == 2 and "--sensor" in err and "imagenex852" in err


def _speed_run(speed: bool, t_final: float = 700.0) -> tuple[ReferenceController, float]:
    """Level flight over ``z_s = 46 + 1.5 sin(2 pi x / T_x)`` passed 3 % faster than
    ``V_d``, a vertical pencil beam, a filter with almost no process noise: the largest
    seabed-estimate error over the last 100 s (m)."""
    cfg = dataclasses.replace(default_config(), name="rng_speed",
                              sensor=Sensor(preset="imagenex852", n_rays=1))
    sb = dataclasses.replace(cfg.seabed, harmonic_walk=1e-3, slope_walk=0.0, mean_walk=1e-3,
                             harmonic_reversion=0.0)
    ro = cfg.range_observer
    if not speed:
        ro = dataclasses.replace(ro, speed_sigma=0.0, speed_process_gain=0.0)
    p = controller_params(run_design(dataclasses.replace(cfg, range_observer=ro, seabed=sb)))
    ref = ReferenceController(p)
    dt, V_d, n_ping = float(p["dt"]), float(p["V_d"]), int(p["range"]["spread"])
    T_x, depth = cfg.exo.T_x, 40.0

    def z_s(x: float) -> float:
        return 46.0 + 1.5 * math.sin(2.0 * math.pi * x / T_x)

    ref.init_range(depth, z_s(0.0) - depth, 0.0)
    worst = 0.0
    for k in range(int(t_final / dt)):
        x = 1.03 * V_d * k * dt
        ref.step_range(depth, z_s(x) - depth, int(k % n_ping == 0), 0.0)
        if k * dt > t_final - 100.0:
            worst = max(worst, abs(ref.seabed_estimate() - z_s(x)))
    return ref, worst


@pytest.mark.slow  # two 700 s closed loops of the Python reference
def test_speed_scale_state_finds_the_ground_speed() -> None:
    """The extended Kalman filter's speed scale converges to the true 3 % and removes the
    lag of the seabed estimate; without it the same filter lags (design notes, item 15)."""
    ref, err = _speed_run(True)
    assert ref.spd == pytest.approx(0.03, abs=1e-3)
    assert 0.0 <= ref.p_ss < 1e-5
    ref_off, err_off = _speed_run(False)
    assert ref_off.spd == 0.0 and ref_off.p_ss == 0.0
    assert err < 5e-3 < 0.05 < err_off


def _break_run(tracker: bool) -> dict[str, float]:
    """Level flight at 40 m over a level seabed at 46 m that breaks into a 0.1 slope
    at x = 100 m (t = 200 s), a vertical pencil beam, no noise: the time (s) after the
    break at which the plane's slope (the exo-state's last element, ``eta2[n_xi]``) and
    the first harmonic's (``Omega xi_b``) first reach 90 % of it."""
    cfg = dataclasses.replace(default_config(), name="rng_break",
                              sensor=Sensor(preset="imagenex852", n_rays=1))
    if not tracker:
        cfg = dataclasses.replace(cfg, seabed=dataclasses.replace(cfg.seabed, slope_walk=0.0))
    p = controller_params(run_design(cfg))
    ref = ReferenceController(p)
    dt, V_d, n_ping = float(p["dt"]), float(p["V_d"]), int(p["range"]["spread"])
    om = float(p["range"]["Omega"][0])
    depth = 40.0

    def z_s(x: float) -> float:
        return 46.0 + (0.1 * (x - 100.0) if x > 100.0 else 0.0)

    ref.init_range(depth, z_s(0.0) - depth, 0.0)
    t90: dict[str, float] = {}
    for k in range(int(260.0 / dt)):
        ref.step_range(depth, z_s(V_d * k * dt) - depth, int(k % n_ping == 0), 0.0)
        t = k * dt - 200.0
        plane = ref.eta2[ref.n_xi] if ref.tracker else 0.0
        for name, v in (("tracker", plane), ("exo", om * ref.eta2[2])):
            if t > 0.0 and name not in t90 and v >= 0.09:
                t90[name] = t
    t90["trk_end"] = ref.eta2[ref.n_xi] if ref.tracker else 0.0
    t90["exo_end"] = om * ref.eta2[2]
    return t90


@pytest.mark.slow  # two closed loops of the Python reference over a slope break
def test_slope_tracker_follows_a_break() -> None:
    """The plane's slope takes a break of the seabed's slope within 15 s (measured
    12.8 s; the separate tracker took 6.2 s, its depth walk 0.01 against the mean's 0.05)
    and the
    harmonic is left alone (the slope walk is the plane's, not the harmonics'). Without
    the model's slope process (``seabed.slope_walk = 0``) there is no plane's slope
    and the slope is left to the reverting harmonic, which does not reach 90 % of it
    within the 60 s after the break (docs/seabed-model.md)."""
    on = _break_run(True)
    assert on["tracker"] < 15.0 and "exo" not in on
    assert on["trk_end"] == pytest.approx(0.1, abs=2e-3)
    assert abs(on["exo_end"]) < 0.01
    off = _break_run(False)
    assert "tracker" not in off and off["trk_end"] == 0.0
    assert "exo" not in off


def test_echo_loop_with_the_tracker_is_stable() -> None:
    """The pitch / range loop of the stability analysis, with the plane's slope in the
    filter (default ``[seabed]``), is stable with and without an AHRS for every preset;
    the raw range taken as the altitude is not (the loop the issue measured)."""
    for preset, ahrs in (("imagenex852", True), ("imagenex852", False), ("ping2", False),
                         ("psa916", False)):
        cfg = dataclasses.replace(default_config(), name="rng_loop",
                                  sensor=Sensor(preset=preset, ahrs=ahrs))
        el = run_design(cfg).echo_loop
        assert len(el["kalman_gain"]) == 4 and el["kalman_gain"][-1] != 0.0
        assert el["range_ahrs"]["max_re"] < 0.0
        assert el["range_no_ahrs"]["max_re"] < 0.0
        assert el["altitude_as_range"]["max_re"] > 0.0


@pytest.mark.parametrize(("line", "field"), [
    ("tracker_shrink = -1", "range_observer.tracker_shrink"),
    ("tracker_slope_sigma = 0", "range_observer.tracker_slope_sigma"),
    ("speed_sigma = -0.1", "range_observer.speed_sigma"),
    ("speed_process_gain = 2.0", "range_observer.speed_process_gain"),
    ("speed_max = 0.0", "range_observer.speed_max"),
    ("harmonic_damping = 4.0", "range_observer.harmonic_damping"),
    ("process_gain = 1e-4", "range_observer.process_gain"),
])
def test_bad_range_observer_config_is_exit_2(line: str, field: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"[range_observer]\n{line}\n")
    code = main(["design", str(cfg), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and field in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_envelope_on_the_ahrs_pitch(designs: dict[str, Design]) -> None:
    """With an AHRS pitch beyond ``theta_max - pitch_margin_ahrs_deg``, ``q_ref`` turns the
    nose back, whatever the estimate says; without one (NaN) only the estimate's envelope
    acts (``bf_step`` is unchanged)."""
    p = controller_params(designs["imagenex852"])
    te = float(p["theta_env_ahrs"])
    assert te > float(p["theta_env"])
    for sign in (1.0, -1.0):
        ref = ReferenceController(p)
        ref.init_range(40.0, 5.0, 0.0)
        pitch = sign * (te + math.radians(1.0))
        _, q, flags = ref.step_range(40.0, 5.0, 1, pitch)
        assert sign * q <= sign * float(p["k_env"]) * (sign * te - pitch) < 0.0
        assert flags & p["flags"]["PITCH_ENVELOPE"]
        ref = ReferenceController(p)
        ref.init_range(40.0, 5.0, 0.0)
        _, q_nan, _ = ref.step_range(40.0, 5.0, 1, math.nan)
        assert abs(q_nan) < abs(q)


# --- the beam's preview (issue 21, item 3; design notes, item 17) ----------------------


def _plane_range(x_v: float, z_v: float, z0: float, s: float, axis: float, half: float
                 ) -> tuple[float, float]:
    """The first echo of a cone of half-angle ``half`` about ``axis`` (rad from the
    vertical, forward positive) over the plane ``z = z0 + s x`` below ``(x_v, z_v)``:
    the shortest range over the cone's directions, along the normal ``-atan(s)`` when the
    cone holds it, else along the cone's edge nearest to it. Returns ``(r, phi)``."""
    phi = min(max(-math.atan(s), axis - half), axis + half)
    return (z0 + s * x_v - z_v) / (math.cos(phi) - s * math.sin(phi)), phi


def _fly_plane(mount: float, slope: float, t_end: float = 300.0
               ) -> tuple[ReferenceController, list[tuple[float, float, float]],
                          list[tuple[float, float]], float]:
    """``bf_step_range`` (the Python twin) flown at ``V_d``, level, ``h_d`` above the plane
    ``z = 25 + slope x``, with a noise-free Imagenex 852 mounted ``mount`` deg forward (its
    cone, processing delay and travel time; the AHRS gives the exact pitch 0). Returns the
    controller, the placed samples ``(x at the update, d, depth)``, the true echo points
    ``(x, z)`` of the same pings, and the final ``x``."""
    from bottomfollow.designer.design.clearance import clearance_params
    from bottomfollow.designer.sim.sensors import from_config

    base = _design(Sensor(preset="imagenex852"), "rng_oracle")
    cfg = dataclasses.replace(base.cfg, sensor=Sensor(preset="imagenex852", mount_deg=mount))
    design = dataclasses.replace(base, cfg=cfg, clearance=clearance_params(cfg, 0.01))
    ref = ReferenceController(controller_params(design))
    echo = from_config(cfg).echo
    dt, V, h = ref.dt, ref.V_d, ref.h_d
    axis, half = math.radians(mount), math.radians(0.5 * echo.beam_deg)
    z0 = 25.0
    placed: list[tuple[float, float, float]] = []
    orig = ref._row
    x_now = 0.0

    def row(d: float) -> list[float]:
        placed.append((x_now, d, ref.hist_buf[2 * ref.hist_head] + ref.z_ref))
        return orig(d)

    ref._row = row  # type: ignore[method-assign]
    ref.init_range(z0 - h, _plane_range(0.0, z0 - h, z0, slope, axis, half)[0], 0.0)
    assert echo.rate_hz is not None  # the Imagenex 852 pings at a rate
    every = int(round(1.0 / (echo.rate_hz * dt)))
    pings: list[tuple[float, float]] = []
    for k in range(1, int(round(t_end / dt)) + 1):
        x_now = k * dt * V
        fresh = k % every == 0
        r = math.nan
        if fresh:  # the range of the ping whose echo arrives now: dated by its latency
            lat = 0.0
            for _ in range(4):
                x_p = x_now - V * lat
                z_p = z0 + slope * x_p - h
                r, phi = _plane_range(x_p, z_p, z0, slope, axis, half)
                lat = echo.processing_delay_s + 2.0 * r / echo.sound_speed_mps
            pings.append((x_p + r * math.sin(phi), z_p + r * math.cos(phi)))
        ref.step_range(z0 + slope * x_now - h, r, fresh, 0.0)
    return ref, placed, pings, x_now


@pytest.mark.parametrize("slope", [0.0, 0.08])
@pytest.mark.parametrize("mount", [0.0, 20.0, 40.0])
def test_tilted_beam_places_echoes_on_the_seabed(mount: float, slope: float) -> None:
    """Over a flat and a constant-slope plane every accepted echo is placed on the plane
    (its depth is the plane's at the placed point, to the latency's rounding to a control
    period, ``V_d dt`` along the track) and, once the slope is learnt, where the cone's
    first echo came from; the tracker's slope is the plane's; over the flat plane the
    estimate below the vehicle converges to the seabed at every mount."""
    ref, placed, pings, x_end = _fly_plane(mount, slope)
    V, dt = ref.V_d, ref.dt
    assert len(placed) == len(pings) > 1000
    # the answering direction comes from the exo-state's slope: when the cone holds the
    # normal (0 deg on the slope) its error moves the echo until the slope is learnt
    holds = slope != 0.0 and mount == 0.0
    both = list(zip(placed, pings, strict=True))
    late = [(p, q) for p, q in both if p[0] > 0.5 * x_end] if holds else both
    tol = V * dt + (0.2 if holds else 1e-9)
    assert max(abs((x_at + d) - xp) for (x_at, d, _), (xp, _zp) in late) <= tol
    for (x_at, d, _), (_xp, zp) in late:
        assert abs(zp - (25.0 + slope * (x_at + d))) <= abs(slope) * tol + 1e-9
    assert abs(ref.eta2[ref.n_xi] - slope) <= 0.005
    if slope == 0.0:
        assert abs(ref.seabed_estimate() - 25.0) <= 0.01


@pytest.mark.parametrize("mount", [20.0, 40.0])
def test_tilted_beam_estimate_below_on_a_ramp(mount: float) -> None:
    """A forward-tilted beam's samples lie ahead on a steady 0.08 ramp: with the plane's
    slope in the exo-state the estimate below is within 3 cm (design notes, item 17;
    without it, 0.25 m at 40 deg)."""
    ref, _placed, _pings, x_end = _fly_plane(mount, 0.08, 600.0)
    assert abs(ref.seabed_estimate() - (25.0 + 0.08 * x_end)) <= 0.03


def test_vertical_beam_estimate_below_on_a_ramp() -> None:
    """The same ramp seen below the vehicle (0 deg): the estimate lags by a centimetre."""
    ref, _placed, _pings, x_end = _fly_plane(0.0, 0.08, 600.0)
    assert abs(ref.seabed_estimate() - (25.0 + 0.08 * x_end)) <= 0.03


# ------------------------------------------------- the seabed model test (model rejection)

MODEL_RESET = 1 << 15


def test_model_run_follows_from_the_stated_confidence() -> None:
    """``BF_MODEL_RUN`` is the least ``n`` with ``OUTLIER_RATE_MAX^n <= 1 -
    MODEL_CONFIDENCE`` (numpy, not the design's formula), and reaches the C."""
    from bottomfollow.designer.config.parameters import constant
    from bottomfollow.designer.controller.params import model_test_params

    conf, rate = constant("MODEL_CONFIDENCE"), constant("OUTLIER_RATE_MAX")
    n = np.arange(1, 50)
    want = int(n[np.power(rate, n) <= 1.0 - conf][0])
    assert model_test_params()["run"] == want
    assert rate ** want <= 1.0 - conf < rate ** (want - 1)
    c_src = (Path(__file__).resolve().parents[1] / "generated" / "bf_controller.c").read_text()
    assert f"#define BF_MODEL_RUN {want}u" in c_src


def _level_run(design: Design, ranges: list[float], depth: float = 40.0
               ) -> tuple[ReferenceController, list[int], list[float]]:
    """Level flight (pitch 0) with one echo every ``spread`` periods, range ``ranges[i]``
    at the ``i``-th ping; returns the controller, the flags of each ping and the seabed
    estimate after it."""
    p = controller_params(design)
    ref = ReferenceController(p)
    n_ping = int(p["range"]["spread"])
    ref.init_range(depth, ranges[0], 0.0)
    flags, est = [], []
    for r in ranges:
        for k in range(n_ping):
            out = ref.step_range(depth, r, int(k == 0), 0.0)
            if k == 0:
                flags.append(out[2])
                est.append(ref.seabed_estimate())
    return ref, flags, est


def test_agreeing_gated_echoes_reseed_the_estimator(designs: dict[str, Design]) -> None:
    """A seabed that steps 6 m up (more than the gate) under a settled estimate: the first
    ``BF_MODEL_RUN - 1`` echoes are gated, the next re-seeds the estimate on the echo, with
    ``P = P0`` and the flag; afterwards the estimate follows the new seabed (a seabed
    model without roughness: each gated echo is independent evidence)."""
    d = designs["imagenex852_smooth"]
    assert controller_params(d)["range"]["rough_len"] == 0.0
    p = controller_params(d)
    run = int(p["model"]["run"])
    ranges = [8.0] * 300 + [2.0] * 60
    ref, flags, est = _level_run(d, ranges)
    after = flags[300:]
    gated = [bool(f & (1 << 10)) for f in after]
    reset = [bool(f & MODEL_RESET) for f in after]
    assert gated[: run] == [True] * run and reset.index(True) == run - 1
    assert not any(reset[:run - 1]) and not any(reset[run:])
    assert not any(f & MODEL_RESET for f in flags[:300])
    assert est[300 + run - 1] == pytest.approx(42.0, abs=1e-9)  # flat at the echo
    assert ref.seabed_estimate() == pytest.approx(42.0, abs=0.05)
    # the old behaviour (the gate's bypass after gate_max_reject) would take
    # gate_max_reject + 1 pings; the model test acts first
    assert run <= d.cfg.safety.gate_max_reject


def test_two_agreeing_gated_echoes_reach_the_clearance_layer(designs: dict[str, Design]
                                                              ) -> None:
    """The same 6-m step up: one gated echo is an outlier to the clearance layer too, the
    second that agrees with it (outliers with a probability below OUTLIER_RATE_MAX^2) sets
    the layer's innovation, and the layer pulls up before the model test re-seeds."""
    d = designs["imagenex852_smooth"]
    ranges = [8.0] * 300 + [2.0] * 2
    ref, flags, _ = _level_run(d, ranges)
    assert all(f & (1 << 10) for f in flags[300:])
    assert not any(f & MODEL_RESET for f in flags[300:])
    assert ref.nu_last == pytest.approx(-6.0, abs=0.1)
    one, _f1, _e1 = _level_run(d, [8.0] * 300 + [2.0])
    assert abs(one.nu_last) < 0.1
    q_max = float(d.cfg.limits.q_max)
    # the full pull-up after the second; after one, the law's command (a glide down
    # toward h_d from the 8 m the estimate still holds)
    assert ref.step_range(40.0, 2.0, 0, 0.0)[1] == q_max
    assert one.step_range(40.0, 2.0, 0, 0.0)[1] < 0.0


def test_correlated_echoes_count_as_fewer() -> None:
    """The model test's count against its closed form (an independent numpy sum): ``m``
    agreeing gated echoes every ``k`` periods are ``1 + (m - 1) (1 - a) / (1 + a)``
    independent ones, ``a = exp(-V_d dt k / L)``; the rule fires at the first ``m`` where
    that reaches ``BF_MODEL_RUN``; without roughness, at ``m = BF_MODEL_RUN``."""
    params = controller_params(run_design(default_config()))
    for rough_len, k in ((1.85, 20), (1.85, 100), (0.5, 10), (0.0, 20)):
        c = ReferenceController(params)
        c.rough_len = rough_len
        a = math.exp(-c.V_d * c.dt * k / rough_len) if rough_len > 0.0 else 0.0
        m = np.arange(1, 400)
        want = int(m[np.argmax(1.0 + (m - 1) * (1.0 - a) / (1.0 + a) >= c.model_run - 1e-12)])
        c.run_n = 0
        fired = None
        for i in range(1, 400):
            c.alt_age_steps = 7 + k * i
            if c._model_test(-1.0 - 1e-3 * (i % 3), 0.5):
                fired = i
                break
        assert fired == want, (rough_len, k, fired, want)
        assert (fired == c.model_run) == (rough_len == 0.0)
    # an echo of the other sign, or further from the last than the gate, starts a new run
    c.run_n, c.run_nu = 2, -1.0
    c._model_test(1.0, 0.5)
    assert c.run_n == 1
    c._model_test(1.6, 0.5)
    assert c.run_n == 1
    c._model_test(1.7, 0.5)
    assert c.run_n == 2


def test_outliers_do_not_reject_the_model(designs: dict[str, Design]) -> None:
    """Outliers, single or in pairs, of either sign and of sizes that disagree, over a
    flat seabed: gated, never a re-seed (a run needs ``BF_MODEL_RUN`` agreeing echoes)."""
    d = designs["imagenex852_smooth"]
    run = int(controller_params(d)["model"]["run"])
    assert run >= 3  # pairs of agreeing outliers must not be enough
    g = np.random.default_rng(7)
    ranges = [8.0] * 200
    for i in range(200, 1400, 12):
        size = float(g.uniform(3.0, 8.0))
        ranges += [8.0 - size, 8.0 - size + 0.05] if i % 24 == 8 else [8.0 - size]
        ranges += [8.0 + 0.02 * g.standard_normal() for _ in range(10)]
        # two of opposite sign in a row, and two of the same sign that disagree in size
        ranges += [3.0, 13.0, 8.0, 12.0, 17.0, 8.0]
    ref, flags, _ = _level_run(d, ranges + [8.0] * 20)
    assert sum(bool(f & (1 << 10)) for f in flags) > 300
    assert not any(f & MODEL_RESET for f in flags)
    assert ref.seabed_estimate() == pytest.approx(48.0, abs=0.05)


@pytest.mark.parametrize("which", ["imagenex852_smooth", "imagenex852"])
def test_c_equals_python_bitwise_through_model_resets(which: str, designs: dict[str, Design],
                                                       builds: Builds) -> None:
    """C (double) and the Python twin agree bit for bit over steps of the seabed that
    reject the model (without roughness; with it the correlated count and the gate's
    bypass), with noise, outliers and pitch."""
    design = designs[which]
    params = controller_params(design)
    g = np.random.default_rng(11)
    seq = []
    for k in range(8000):
        base = 8.0 if (k // 1500) % 2 == 0 else 3.5  # the seabed steps 4.5 m, up and down
        r = base + 0.05 * g.standard_normal()
        if g.uniform() < 0.03:
            r = r - 5.0 * g.uniform()
        seq.append((40.0 + 0.01 * g.standard_normal(), r, int(k % 10 == 0),
                    0.05 * math.sin(0.01 * k)))
    ref = ReferenceController(params)
    ref.init_range(*seq[0][:2], seq[0][3])
    out_p = np.array([ref.step_range(*s) for s in seq])
    assert np.any(out_p[:, 2].astype(int) & MODEL_RESET) == (which == "imagenex852_smooth")
    c = builds.controller(design, "double", "gcc")
    c.init_range(seq[0][0], seq[0][1], seq[0][3])
    out_c = np.array([c.step_range(*s) for s in seq])
    assert np.array_equal(out_c, out_p)
    for key, val in ref.snapshot().items():
        assert np.array_equal(np.asarray(c.snapshot()[key], dtype=float),
                              np.asarray(val, dtype=float)), key


def test_snapshot_restore_round_trip_and_bad_lengths(designs: dict[str, Design]) -> None:
    """Every member of ``struct bf_controller`` round-trips through snapshot/restore; a
    snapshot with an array of the wrong length is refused and nothing is set."""
    ref = ReferenceController(controller_params(designs["imagenex852"]))
    ref.init_range(40.0, 8.0, 0.0)
    for k in range(50):
        ref.step_range(40.0, 8.0 - 0.01 * k, int(k % 10 == 0), 0.01)
    snap = ref.snapshot()
    other = ReferenceController(controller_params(designs["imagenex852"]))
    other.restore(snap)
    assert other.snapshot() == snap
    before = other.snapshot()
    for key in ("eta2", "P", "hist", "p_xs"):
        bad = dict(snap, **{key: list(snap[key]) + [0.0]})
        bad["q_cmd"] = 123.0
        with pytest.raises(ValueError, match=key):
            other.restore(bad)
        assert other.snapshot() == before


#: A campaign draw (``python -m benchmarks.safety``): 16-m sand waves, one ping a
#: second, the echoes 0.67 s later than the design assumes, 3 % outliers; gated echoes
#: reach the clearance layer here both ways (within their dating error, and as the
#: second of an agreeing pair).
LATE_SANDWAVES = ("real_seabed --seabed family:sandwaves:depth=60,length=200,spacing=0.25,"
                  "wavelength=16.4062,amplitude=1.48232,seed=211967 --sensor imagenex852 "
                  "--t-final 210 --seed 1826666014 --altitude0 2.23 --pitch0 27.6 "
                  "--ping-rate 1 --current 0.0222 --latency-error 0.666 --outliers 0.03 "
                  "--outlier-size 10")


@pytest.mark.slow
def test_gated_echoes_reach_the_clearance_layer_c_equals_python(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A gated echo sets the clearance layer's innovation on this draw (the second of an
    agreeing pair; the gate holds the echoes' dating error), and the C and the Python
    twin agree bit for bit (double) through it."""
    from bottomfollow.designer.cli.sim import simulate_inputs
    from bottomfollow.designer.sim import simulate

    fired = {"pair": 0}
    orig = ReferenceController._model_test

    def counting(self: ReferenceController, nu: float, gate: float) -> bool:
        before = self.nu_last
        r = orig(self, nu, gate)
        if not r and nu < before and self.run_n >= 2:
            fired["pair"] += 1
        return r

    monkeypatch.setattr(ReferenceController, "_model_test", counting)
    cfg, sb, opts, _ = simulate_inputs(shlex.split(LATE_SANDWAVES), {})
    d = run_design(cfg)
    o = dataclasses.replace(opts, log_dt=cfg.sampling.dt_control)
    c = simulate(cfg, sb, "regulator", o, design=d, backend="c")
    py = simulate(cfg, sb, "regulator", o, design=d, backend="python")
    assert fired["pair"] > 0, fired
    for col in ("theta", "q_ref", "z_s_est", "flags"):
        assert np.array_equal(c.log[col], py.log[col]), col
