"""The echo-sounder measurement model (designer/sim/sensors.py, csrc/sensors.c).

Ray casting against closed-form geometry, Python vs C (the caster and whole
runs with each preset), ``ideal`` reproducing the vertical altimeter, latency,
bad inputs (exit 2 naming the field) and the pitch-activity metrics.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import HAVE_CC, needs_cc, write_transect_csv

from bottomfollow.designer import sim as S
from bottomfollow.designer.cli import main
from bottomfollow.designer.config import SENSOR_PRESETS, ConfigError, default_config, load_config
from bottomfollow.designer.seabed import load_csv, resolve_seabed
from bottomfollow.designer.sim import sensors as sns
from bottomfollow.designer.sim.core import sounder_cast_c

CFG = default_config()
PRESETS = tuple(sns.PRESETS)


@pytest.fixture(scope="module")
def steep(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """A 22.8 deg slope: normal incidence for PSA-916's backward side lobe."""
    x = np.arange(0.0, 301.0)
    m = math.tan(math.radians(sns.PRESETS["psa916"].echo.sidelobe_deg))
    return load_csv(write_transect_csv(tmp_path_factory.mktemp("sb") / "steep.csv", x,
                                       10.0 + m * x))


@pytest.fixture(scope="module")
def lib() -> Any:
    return S.build_core(None)


def _sensors(**echo: Any) -> sns.Sensors:
    """An echo sounder; a pencil beam (the axis ray alone) unless a beam width is given."""
    if "beam_deg" not in echo:
        echo.setdefault("n_rays", 1)
    return sns.Sensors("test", sns.EchoSounder(**echo))


def _spec(seabed: Any, sensor: sns.Sensors | str, **kw: Any) -> S.RunSpec:
    setup = S.make_controller("simple", CFG)
    opts = S.SimOptions(t_final=kw.pop("t_final", 1.0), sensor=sensor, **kw)
    sb = resolve_seabed(seabed) if isinstance(seabed, str) else seabed
    return S.build_spec(CFG, sb, "simple", opts, setup.params)


def _both(spec: S.RunSpec, lib: Any, x: float, z: float, th: float) -> float:
    """The Python caster's range, checked against the C caster's."""
    r_py = sns.cast(spec.P, spec.seabed, x, z, th)
    if HAVE_CC:
        r_c = sounder_cast_c(lib, spec, x, z, th)
        assert r_c == pytest.approx(r_py, rel=1e-12, abs=1e-12) or (r_c == r_py == math.inf)
    return r_py


# ------------------------------------------------------------------ presets


def test_presets_agree_with_the_config_and_validate() -> None:
    assert PRESETS == SENSOR_PRESETS
    for name in PRESETS:
        sns.resolve(name).validate()
    ideal = sns.PRESETS["ideal"]
    assert ideal.echo.vertical and ideal.ahrs is None and ideal.depth.rate_hz is None
    for name, beam in (("imagenex852", 10.0), ("ping2", 25.0), ("psa916", 14.0)):
        assert sns.PRESETS[name].echo.beam_deg == beam
    assert sns.PRESETS["ping2"].echo.min_range_m == 0.5
    assert sns.PRESETS["ping2"].echo.processing_delay_s == 0.8


@pytest.mark.parametrize(("field", "value"), [
    ("beam_deg", 90.0), ("beam_deg", -1.0), ("mount_deg", 46.0), ("mount_deg", -50.0),
    ("rate_hz", -5.0), ("rate_hz", 0.0), ("processing_delay_s", -0.1), ("noise_m", -0.01),
    ("noise_rel", -0.1), ("dropout_prob", 1.5), ("min_range_m", -1.0),
    ("sound_speed_mps", 0.0), ("n_rays", 0), ("beam_deg", 0.0),
])
def test_bad_sounder_fields_name_the_field(field: str, value: Any) -> None:
    with pytest.raises(ConfigError, match=f"sensor.{field}"):
        sns.EchoSounder(**{field: value}).validate()


def test_unknown_preset_and_inconsistent_ranges() -> None:
    with pytest.raises(ConfigError, match="sensor"):
        sns.resolve("nope")
    with pytest.raises(ConfigError, match="sensor.max_range_m"):
        sns.EchoSounder(min_range_m=5.0, max_range_m=2.0).validate()
    with pytest.raises(ConfigError, match="sensor.rate_hz"):  # 1/3 s is not 10 ms steps
        _spec("sinusoid", _sensors(rate_hz=3.0))
    with pytest.raises(ConfigError, match="sensor.pitch_noise_deg"):
        sns.Ahrs(pitch_noise_deg=-1.0).validate()
    with pytest.raises(ConfigError, match="sensor.depth_rate_hz"):
        sns.DepthSensor(rate_hz=-1.0).validate()


# -------------------------------------------------------------- ray casting


@pytest.mark.parametrize(("mount", "pitch"), [(0.0, 0.0), (0.0, 0.3), (20.0, -0.1),
                                              (-30.0, 0.2), (45.0, 0.0)])
def test_pencil_beam_over_a_flat_seabed(flat: Any, lib: Any, mount: float,
                                        pitch: float) -> None:
    spec = _spec(flat, _sensors(mount_deg=mount))
    h = 6.0
    r = _both(spec, lib, 100.3, 40.0 - h, pitch)
    assert r == pytest.approx(h / math.cos(pitch + math.radians(mount)), rel=1e-12)


@pytest.mark.parametrize(("beam", "n_rays", "pitch"), [(25.0, 15, 0.0), (25.0, 15, 0.31),
                                                       (10.0, 9, -0.4), (30.0, 4, 0.05)])
def test_wide_beam_over_a_flat_seabed_returns_the_ray_nearest_the_vertical(
        flat: Any, lib: Any, beam: float, n_rays: int, pitch: float) -> None:
    spec = _spec(flat, _sensors(beam_deg=beam, n_rays=n_rays))
    half = math.radians(beam) / 2
    rays = [pitch + half * (2.0 * i / (n_rays - 1) - 1.0) for i in range(n_rays)]
    nearest = min(rays, key=abs)
    h = 5.0
    r = _both(spec, lib, 55.5, 40.0 - h, pitch)
    assert r == pytest.approx(h / math.cos(nearest), rel=1e-12)


def test_slope_first_return_is_the_nearest_point_of_the_cone(ramp: Any, lib: Any) -> None:
    x, h = 120.4, 5.0
    z = 20.0 + 0.1 * x - h
    phi = math.atan(0.1)  # the normal to the seabed points back and down at -phi
    # a pencil beam along the normal: the perpendicular distance h cos(phi)
    spec = _spec(ramp, _sensors(mount_deg=-math.degrees(phi)))
    assert _both(spec, lib, x, z, 0.0) == pytest.approx(h * math.cos(phi), rel=1e-12)
    # a cone: the first return is the ray with the shortest distance to the plane
    for beam, pitch in ((25.0, 0.0), (10.0, 0.2), (14.0, -0.3)):
        spec = _spec(ramp, _sensors(beam_deg=beam))
        half = math.radians(beam) / 2
        rays = [pitch + half * (2.0 * i / 14 - 1.0) for i in range(15)]
        want = min(h / (math.cos(a) - 0.1 * math.sin(a)) for a in rays)
        assert _both(spec, lib, x, z, pitch) == pytest.approx(want, rel=1e-12)
        assert want >= h * math.cos(phi)


def test_sinusoid_rays(lib: Any) -> None:
    spec = _spec("sinusoid", _sensors())
    from bottomfollow.designer.seabed import profile as sbm

    def zs(x: float) -> float:
        return sbm.SINUSOID_MEAN_M + sbm.SINUSOID_AMPLITUDE_M * math.sin(
            sbm.SINUSOID_WAVENUMBER * x + sbm.SINUSOID_PHASE_RAD)

    for x in (0.0, 3.3, 11.0, 17.2):
        z = zs(x) - 5.0
        assert _both(spec, lib, x, z, 0.0) == pytest.approx(5.0, abs=1e-10)
        r = _both(spec, lib, x, z, 0.4)  # slanted: a point of the seabed, the first one
        assert zs(x + r * math.sin(0.4)) == pytest.approx(z + r * math.cos(0.4), abs=1e-9)
        rr = np.linspace(0.0, r, 2001)[:-1]
        assert all(zs(x + q * math.sin(0.4)) > z + q * math.cos(0.4) for q in rr)


@pytest.mark.parametrize("no_return", list(sns.NoReturn))
def test_beyond_max_range_gives_the_no_return_value(flat: Any, lib: Any,
                                                    no_return: sns.NoReturn) -> None:
    sensor = _sensors(beam_deg=10.0, max_range_m=30.0, no_return=no_return)
    spec = _spec(flat, sensor)
    assert _both(spec, lib, 50.0, 40.0 - 35.0, 0.0) == math.inf
    assert _both(spec, lib, 50.0, 40.0 - 25.0, 0.0) == pytest.approx(25.0)
    val, travel = sns.measure(spec.P, spec.seabed, 50.0, 5.0, 0.0, np.zeros(4), 0.0)
    assert travel == 30.0
    want = sensor.echo.no_return_value
    assert (math.isnan(val) and math.isnan(want)) or val == want
    if no_return is sns.NoReturn.NAN:
        assert math.isnan(want)
    else:
        assert want == {"zero": 0.0, "max_range": 30.0}[no_return.value]


def test_min_range_blanks_close_echoes(flat: Any, lib: Any) -> None:
    spec = _spec(flat, sns.PRESETS["ping2"])
    assert _both(spec, lib, 50.0, 40.0 - 0.4, 0.0) == math.inf  # 0.4 m < 0.5 m
    assert _both(spec, lib, 50.0, 40.0 - 0.6, 0.0) == pytest.approx(0.6)


def test_side_lobe_over_a_steep_slope(flat: Any, steep: Any, lib: Any) -> None:
    psa = sns.PRESETS["psa916"]
    no_lobe = sns.Sensors("x", dataclasses.replace(psa.echo, sidelobe_deg=0.0))
    x, h = 100.0, 5.0
    m = math.tan(math.radians(psa.echo.sidelobe_deg))
    z = 10.0 + m * x - h
    main_lobe = _both(_spec(steep, no_lobe), lib, x, z, 0.0)
    lobe = _both(_spec(steep, psa), lib, x, z, 0.0)
    assert lobe == pytest.approx(h * math.cos(math.atan(m)), rel=1e-9) and lobe < main_lobe
    # over a flat seabed the side lobe meets it obliquely: not heard
    assert _both(_spec(flat, psa), lib, 60.0, 35.0, 0.0) == pytest.approx(5.0, rel=1e-12)


@needs_cc
@pytest.mark.parametrize("seabed", ["sinusoid", "bering"])
def test_python_and_c_ray_casters_agree(seabed: str, lib: Any) -> None:
    rng = np.random.default_rng(4)
    for name in PRESETS[1:]:
        spec = _spec(seabed, name)
        for _ in range(200):
            x = float(rng.uniform(-20.0, 2100.0))
            zs = sns.seabed_depth(spec.P, spec.seabed, x)
            z = zs - float(rng.uniform(-1.0, 60.0))
            th = float(rng.uniform(-0.8, 0.8))
            r_py = sns.cast(spec.P, spec.seabed, x, z, th)
            r_c = sounder_cast_c(lib, spec, x, z, th)
            assert r_c == r_py or abs(r_c - r_py) <= 1e-12 * max(1.0, abs(r_py)), (name, x, z)


# ------------------------------------------------------------- whole runs


@needs_cc
@pytest.mark.parametrize("sensor", PRESETS)
@pytest.mark.parametrize("seabed", ["sinusoid", "bering"])
def test_c_and_python_loops_agree_with_each_preset(sensor: str, seabed: str) -> None:
    opts = S.SimOptions(t_final=30.0, t_ss=5.0, scenario=S.Scenario.from_config(CFG), seed=5,
                        log_dt=0.05, sensor=sensor)
    a = S.simulate(CFG, seabed, "simple", opts, backend="c")
    b = S.simulate(CFG, seabed, "simple", opts, backend="python")
    assert (a.backend, b.backend) == ("c", "python")
    for col in S.LOG_COLUMNS:
        assert np.allclose(a.log[col], b.log[col], rtol=0, atol=1e-9, equal_nan=True), col
    for key in ("e_ss_2", "e_ss_inf", "altitude_min", "theta_max_deg", "q_ref_rms",
                "theta_rms_deg"):
        assert a.metrics[key] == pytest.approx(b.metrics[key], rel=1e-9, abs=1e-12), key
    assert a.to_json()["sensor"] == sensor


@needs_cc
def test_c_and_python_agree_with_ahrs_depth_sensor_and_faults() -> None:
    base = sns.PRESETS["imagenex852"]
    sensor = sns.with_overrides(base, {"pitch_noise_deg": 0.5, "pitch_bias_deg": 1.0,
                                       "depth_noise_m": 0.02, "depth_rate_hz": 20.0,
                                       "dropout_prob": 0.1, "outlier_prob": 0.1,
                                       "outlier_m": 2.0, "noise_rel": 0.01, "mount_deg": 5.0})
    opts = S.SimOptions(t_final=20.0, t_ss=5.0, seed=9, log_dt=0.01, sensor=sensor)
    a = S.simulate(CFG, "bering", "pid", opts, backend="c")
    b = S.simulate(CFG, "bering", "pid", opts, backend="python")
    for col in S.LOG_COLUMNS:
        assert np.allclose(a.log[col], b.log[col], rtol=0, atol=1e-9, equal_nan=True), col
    dm = a.log["depth_meas"]
    assert np.all(dm[1::5] == dm[0::5][: dm[1::5].size])  # held for 5 control steps (20 Hz)
    alt = a.log["altitude_meas"]
    assert np.any(alt == 50.0)  # dropouts report the range scale


@needs_cc
@pytest.mark.parametrize("backend", ["c", "python"])
def test_ideal_is_todays_vertical_altimeter(backend: str) -> None:
    opts = S.SimOptions(t_final=20.0, t_ss=5.0, scenario=S.Scenario.from_config(CFG), seed=5,
                        log_dt=0.05)
    a = S.simulate(CFG, "sinusoid", "simple", opts, backend=backend)
    b = S.simulate(CFG, "sinusoid", "simple", dataclasses.replace(opts, sensor="ideal"),
                   backend=backend)
    assert a.metrics == b.metrics
    for col in S.LOG_COLUMNS:
        assert np.array_equal(a.log[col], b.log[col], equal_nan=True), col
    # the samples are the vertical distance below the vehicle plus the scenario's error
    spec = _spec("sinusoid", "ideal", t_final=20.0, t_ss=5.0,
                 scenario=S.Scenario.from_config(CFG), seed=5)
    fresh = ~np.isnan(a.log["altitude_meas"])
    k = np.round(a.log["t"][fresh] / 0.1).astype(int)
    want = a.log["z_s"][fresh] - a.log["z"][fresh] + spec.alt_add[k]
    ok = ~np.isnan(want)
    assert np.array_equal(a.log["altitude_meas"][fresh][ok], want[ok])


@needs_cc
@pytest.mark.parametrize("backend", ["c", "python"])
def test_latency_shifts_the_samples(flat: Any, backend: str) -> None:
    delay = 0.3
    sensor = _sensors(rate_hz=10.0, processing_delay_s=delay, max_range_m=50.0)
    opts = S.SimOptions(t_final=6.0, t_ss=1.0, z0=35.0, log_dt=0.01, sensor=sensor)
    res = S.simulate(CFG, flat, "simple", opts, backend=backend)
    lg = res.log
    fresh = np.flatnonzero(~np.isnan(lg["altitude_meas"]))
    pings = np.arange(0, lg["t"].size, 10)
    shift = [math.ceil((delay + 2.0 * (40.0 - lg["z"][p]) / math.cos(lg["theta"][p]) / 1500.0)
                       / 0.01 - 1e-9) for p in pings]
    assert set(shift) == {31}  # 0.3 s + 2 x 5 m / 1500 m/s = 0.3067 s -> 31 periods
    want = [p + d for p, d in zip(pings, shift, strict=True) if p + d < lg["t"].size]
    assert list(fresh) == want
    for k in fresh:
        p = k - 31
        r = (40.0 - lg["z"][p]) / math.cos(lg["theta"][p])
        assert lg["altitude_meas"][k] == pytest.approx(r, rel=1e-12)
    # with no processing delay only the travel time is left: one control period
    opts0 = dataclasses.replace(opts, sensor=_sensors(rate_hz=10.0, max_range_m=50.0))
    lg0 = S.simulate(CFG, flat, "simple", opts0, backend=backend).log
    assert list(np.flatnonzero(~np.isnan(lg0["altitude_meas"]))[:3]) == [1, 11, 21]


# --------------------------------------------------------------- CLI, JSON


def _cfg_file(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "cfg.toml"
    p.write_text('name = "s"\n[sensor]\n' + body + "\n")
    return p


@pytest.mark.parametrize(("body", "field"), [
    ('preset = "nope"', "sensor.preset"), ("beam_deg = 90.0", "sensor.beam_deg"),
    ("beam_deg = -3", "sensor.beam_deg"), ("mount_deg = 50", "sensor.mount_deg"),
    ("rate_hz = -1", "sensor.rate_hz"), ("processing_delay_s = -0.5",
                                          "sensor.processing_delay_s"),
    ("noise_m = -0.1", "sensor.noise_m"), ('no_return = "last"', "sensor.no_return"),
    ("colour = 1", "sensor.colour"), ('preset = "ping2"\nmax_range_m = 0.3',
                                      "sensor.max_range_m"),
])
def test_bad_sensor_config_exits_2_naming_the_field(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, field: str) -> None:
    cfg = _cfg_file(tmp_path, body)
    code = main(["simulate", str(cfg), "--seabed", "sinusoid", "--controller", "simple",
                 "--t-final", "1"])
    assert code == 2
    assert field in capsys.readouterr().err


def test_unknown_sensor_name_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    for cmd in (["simulate"], ["montecarlo", "--runs", "2"]):
        code = main([*cmd, "--seabed", "sinusoid", "--controller", "simple", "--t-final", "1",
                     "--sensor", "sonar9000"])
        assert code == 2
        assert "sensor" in capsys.readouterr().err


def test_sensor_section_is_stored(tmp_path: Path) -> None:
    cfg = load_config(_cfg_file(tmp_path, 'preset = "psa916"\nnoise_m = 0.05\nn_rays = 9'))
    assert cfg.sensor.preset == "psa916" and cfg.to_dict()["sensor"]["noise_m"] == 0.05
    s = sns.from_config(cfg)
    assert s.echo.beam_deg == 14.0 and s.echo.noise_m == 0.05 and s.echo.n_rays == 9
    assert default_config().sensor.preset == "imagenex852"  # the default: a real instrument


@needs_cc
def test_json_has_the_sensor_and_pitch_activity(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--seabed", "bering", "--controller", "simple", "--t-final", "30",
                 "--sensor", "ping2", "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["sensor"] == "ping2"
    for key in ("q_ref_rms", "theta_rms_deg"):
        assert isinstance(j[key], float) and math.isfinite(j[key]) and j[key] >= 0.0
    assert main(["montecarlo", "--seabed", "sinusoid", "--controller", "simple", "--runs", "3",
                 "--t-final", "20", "--workers", "1", "--sensor", "imagenex852",
                 "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["sensor"] == "imagenex852"
    for key in ("q_ref_rms", "theta_rms_deg"):
        assert set(j[key]) >= {"mean", "var", "min", "max"}
        assert all(math.isfinite(j[key][s]) for s in ("mean", "var", "min", "max"))


def test_rms_metrics_by_hand() -> None:
    """q_ref_rms over the control steps in the window; theta_rms over the plant samples."""
    class Hold:
        def init(self, depth: float, alt: float) -> None: ...

        def step(self, depth: float, alt: float, fresh: int) -> tuple[float, float, int]:
            return CFG.mission.V_d, 0.02, 0

    spec = _spec("sinusoid", "ideal", t_final=4.0, t_ss=2.0, log_dt=0.01)
    Mv, log = S.run_python(spec, Hold())
    m = S.finish_metrics(Mv, spec, 2.5)
    assert m["q_ref_rms"] == pytest.approx(0.02, rel=1e-12)
    th = log[:, S.LOG_COLUMNS.index("theta")]
    t = log[:, 0]
    assert m["theta_rms_deg"] == pytest.approx(
        math.degrees(math.sqrt(np.mean(th[t >= 2.0] ** 2))), rel=0.02)


def test_baselines_get_tilt_compensation() -> None:
    """simple receives range x max(0.707, cos(pitch + mount)) from a body-fixed beam with
    an AHRS (ArduSub's rule); the ideal altimeter and the regulator do not (pid's filter
    does its own: tests/test_pid_agl.py)."""
    from bottomfollow.designer.controller.baselines import tilt_factor

    assert tilt_factor(0.0) == 1.0
    assert tilt_factor(math.radians(30.0)) == pytest.approx(math.cos(math.radians(30.0)))
    assert tilt_factor(math.radians(60.0)) == 0.707
    assert tilt_factor(-math.radians(80.0)) == 0.707
    assert tilt_factor(math.nan) == 1.0  # no AHRS: the range as it is
