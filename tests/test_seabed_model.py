"""The estimator's Q and R follow from the stated seabed model ([seabed], issue 20 item 1).

The oracles are independent of :mod:`bottomfollow.designer.design.seabed_model`: the
roughness variance is a numerical integral of the spectrum, the long-run variance a sum
of the AR(1) autocovariances, the process noise written out from the model's
statement (docs/seabed-model.md).
"""

from __future__ import annotations

import dataclasses
import math
import shlex
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import needs_cc

from bottomfollow.designer.cli import main
from bottomfollow.designer.cli.sim import simulate_inputs
from bottomfollow.designer.config import default_config, load_config
from bottomfollow.designer.design import run_design
from bottomfollow.designer.design.range_observer import range_params
from bottomfollow.designer.instruments import from_config, ping_steps
from bottomfollow.designer.model import build_model
from bottomfollow.designer.seabed.analysis import roughness_fit
from bottomfollow.designer.seabed.relief import Spectrum
from bottomfollow.designer.sim import simulate

ROOT = Path(__file__).resolve().parents[1]


def _rp(cfg):  # noqa: ANN001, ANN202 - a test helper
    return range_params(cfg, np.asarray(build_model(cfg).S, dtype=float),
                        float(cfg.sampling.dt_control))


@pytest.mark.parametrize(("N", "beta"), [(1, 2.0), (2, 3.0), (2, 1.0)])
def test_q_and_r_follow_from_the_model(N: int, beta: float) -> None:
    base = load_config("real_seabed")  # Table 2's K, the seabed observer's poles placed
    cfg = dataclasses.replace(
        base, exo=dataclasses.replace(base.exo, N=N, T_x=80.0),
        gains=dataclasses.replace(base.gains, L2_poles=tuple(-0.3 - 0.1 * j
                                                             for j in range(2 * N + 1))),
        seabed=dataclasses.replace(base.seabed, mean_walk=0.03, harmonic_walk=0.02,
                                   harmonic_reversion=0.01, slope_walk=0.015,
                                   roughness_c=2.0e-3,
                                   roughness_beta=beta, roughness_k_hi=4.0))
    rp = _rp(cfg)
    dt, V_d, T_x = cfg.sampling.dt_control, cfg.mission.V_d, cfg.exo.T_x
    dx = V_d * dt
    sb = cfg.seabed
    # process noise: random walks in distance; the slope walk is the plane's, the
    # exo-state's last element
    want = [sb.mean_walk ** 2 * dx]
    for i in range(1, N + 1):
        want += [(sb.harmonic_walk / i) ** 2 * dx] * 2
    want.append(sb.slope_walk ** 2 * dx)
    assert np.allclose(rp["q_dt"], want, rtol=1e-13, atol=0.0)
    assert rp["tracker"] and rp["n_kf"] == 2 * N + 2
    # Phi's harmonic blocks: a rotation damped by the Gauss-Markov reversion over V_d dt
    phi = np.asarray(rp["Phi"])
    blk = phi[1:3, 1:3]
    assert math.sqrt(abs(np.linalg.det(blk))) == pytest.approx(
        math.exp(-sb.harmonic_reversion * dx), rel=1e-13)
    assert phi[0, 0] == 1.0
    # the prior: the mean within the design's amplitude, each harmonic coefficient the
    # Gauss-Markov process's stationary variance (a sum of its damped increments over
    # 4e6 periods, not the closed form) where that is inside the box
    rho2 = math.exp(-2.0 * sb.harmonic_reversion * dx)
    stat = 1.0 / (1.0 - rho2)
    assert float(np.sum(rho2 ** np.arange(4_000_000))) == pytest.approx(stat, rel=1e-12)
    assert rp["p0"][0] == cfg.exo.amplitude ** 2
    for i in range(1, N + 1):
        box = (cfg.half_width / i) ** 2
        for j in (2 * i - 1, 2 * i):
            assert rp["p0"][j] == pytest.approx(min(box, want[j] * stat), rel=1e-9)
    assert rp["p0"][1] < 0.01 * (cfg.half_width ** 2)  # the model's, not the box's
    # R: the roughness variance (numerical integral of C k^-beta over the band above the
    # exo-system's and the closed loop's: the slowest pole of A_p + B_p K of Table 2's K),
    # as the long-run variance of its AR(1) samples, plus the sensor's
    model = build_model(cfg)
    w_cl = min(abs(np.linalg.eigvals(np.asarray(model.A_p) + np.asarray(model.B_p).reshape(3, 1)
                                     @ np.asarray(cfg.gains.K).reshape(1, 3))))
    assert w_cl == pytest.approx(math.hypot(0.1989, 0.1827), rel=1e-3)  # design notes, item 2
    k_lo = max((N + 0.5) * 2.0 * math.pi / T_x, w_cl / V_d)
    k = np.geomspace(k_lo, sb.roughness_k_hi, 200001)
    psd = sb.roughness_c * k ** -beta
    var = float(np.sum(0.5 * (psd[1:] + psd[:-1]) * np.diff(k)))
    sensors = from_config(cfg)
    ping_s = ping_steps(sensors, cfg.sampling.dt_altimeter, dt) * dt
    a = math.exp(-V_d * ping_s * k_lo)
    lags = np.arange(1, 200000)
    long_run = var * (1.0 + 2.0 * float(np.sum(a ** lags)))
    sensor_var = sensors.echo.noise_m ** 2 + cfg.disturbance.noise_altitude ** 2 / 3.0
    assert rp["sigma0"] ** 2 == pytest.approx(long_run + sensor_var, rel=1e-6)
    assert long_run > 10.0 * var  # correlated samples count for fewer independent ones


def test_no_roughness_and_no_slope_process() -> None:
    """``roughness_c = 0``: R is the sensor's alone; ``slope_walk = 0``: no tracker and
    the slope states carry the harmonic walk only."""
    base = default_config()
    cfg = dataclasses.replace(base, seabed=dataclasses.replace(
        base.seabed, roughness_c=0.0, slope_walk=0.0))
    rp = _rp(cfg)
    e = from_config(cfg).echo
    assert rp["sigma0"] ** 2 == pytest.approx(
        e.noise_m ** 2 + cfg.disturbance.noise_altitude ** 2 / 3.0, rel=1e-14)
    assert not rp["tracker"]
    assert rp["q_dt"][1] == rp["q_dt"][2]


def test_the_sinusoid_states_only_its_model() -> None:
    """The paper's sinusoid: a known harmonic, no roughness, and nothing else about the
    estimator (no [range_observer] section); its Q is zero and it has no tracker."""
    data = tomllib.loads((ROOT / "examples" / "paper_sinusoid.toml").read_text())
    assert "range_observer" not in data and set(data["seabed"]) == {
        "mean_walk", "harmonic_walk", "harmonic_reversion", "slope_walk", "roughness_c"}
    cfg = load_config("paper_sinusoid")
    rp = _rp(cfg)
    assert rp["q_dt"] == [0.0, 0.0, 0.0] and not rp["tracker"]
    # no reversion, no stationary spread: the prior is the design's box
    assert rp["p0"] == [cfg.exo.amplitude ** 2] + [cfg.half_width ** 2] * 2
    assert rp["Phi"][1][1] == pytest.approx(math.cos(0.2 * cfg.mission.V_d
                                                     * cfg.sampling.dt_control), rel=1e-14)


def test_roughness_fit_recovers_a_power_law() -> None:
    """``tune``'s fit of the survey spectrum: an exact power law gives back its exponent,
    and the band's variance is kept (the figure R follows from)."""
    dk = 0.01
    k = dk * np.arange(1, 3000)
    psd = 3.0e-3 * k ** -2.5
    sp = Spectrum(k=k, wavelength_m=2 * np.pi / k, omega=0.5 * k, psd_depth=psd,
                  psd_slope=k ** 2 * psd, dk=dk, depth_variance=float(np.sum(psd) * dk),
                  slope_variance=float(np.sum(k ** 2 * psd) * dk), V_d=0.5, spacing_m=0.1,
                  segment_m=2 * np.pi / dk, n_cuts=1, detrend="linear")
    fit = roughness_fit(sp, 0.1, 6.0)
    assert fit.beta == pytest.approx(2.5, rel=1e-9)
    assert fit.variance == pytest.approx(sp.band_variance(0.1, 6.0), rel=1e-14)
    # the discrete band and the continuous integral agree to the bin width
    assert fit.c == pytest.approx(3.0e-3, rel=0.1)
    flat = roughness_fit(dataclasses.replace(sp, psd_depth=0.0 * psd), 0.1, 6.0)
    assert flat.c == 0.0


@pytest.mark.parametrize(("line", "field"), [
    ("mean_walk = -0.1", "seabed.mean_walk"),
    ("harmonic_walk = 2.0", "seabed.harmonic_walk"),
    ("harmonic_reversion = -1.0", "seabed.harmonic_reversion"),
    ("slope_walk = 1.5", "seabed.slope_walk"),
    ("depth_walk = 0.0", "seabed.depth_walk"),
    ("roughness_c = -1e-3", "seabed.roughness_c"),
    ("roughness_beta = 7.0", "seabed.roughness_beta"),
    ("roughness_k_hi = 0.05", "seabed.roughness_k_hi"),
    ("roughness_c = \"rough\"", "seabed.roughness_c"),
    ("colour = 1.0", "seabed.colour"),
])
def test_bad_seabed_config_is_exit_2(line: str, field: str, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"[seabed]\n{line}\n")
    code = main(["design", str(cfg), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and field in err
    assert not (tmp_path / "o").exists()


def test_the_tracker_slope_prior_is_the_guarantee_bound() -> None:
    """The tracker's slope (a random walk: no stationary spread) starts uniform within the
    guarantee's slope bound, std ``slope_max / sqrt 3``; the key overrides it."""
    base = load_config("real_seabed")
    theta_max = math.radians(base.limits.theta_max_deg)
    assert base.safety.slope_max is None and base.range_observer.tracker_slope_sigma is None
    assert _rp(base)["p0"][-1] == pytest.approx(math.tan(theta_max / 2) ** 2 / 3.0,
                                                   rel=1e-14)
    given = dataclasses.replace(base, safety=dataclasses.replace(base.safety, slope_max=0.3))
    assert _rp(given)["p0"][-1] == pytest.approx(0.09 / 3.0, rel=1e-14)
    over = dataclasses.replace(base, range_observer=dataclasses.replace(
        base.range_observer, tracker_slope_sigma=0.5))
    assert _rp(over)["p0"][-1] == 0.25


@needs_cc
def test_the_prior_after_an_outage_pull_up_on_a_flat_seabed() -> None:
    """A campaign draw (``python -m benchmarks.safety``, the flat family): a dropout
    burst at 98 s, the outage's pull-up to 45 deg nose up, the re-seed, and then every
    echo lands 5-8 m ahead. With the box as the harmonics' prior one pair of echoes set
    a 32-deg slope and the depth below, its extrapolation, ran 7 m shallow (e_ss_inf
    7.95 m); with the seabed model's stationary variance the estimate stays near the flat
    seabed and the vehicle returns to its altitude. The plane's slope starts within
    ``+/- slope_max`` (its prior), so echoes 5-8 m ahead still move the depth below:
    2.67 m at most (1.04 m with the separate slope tracker, 7 m with the box)."""
    cfg, sb, opts, _ = simulate_inputs(shlex.split(FLAT_OUTAGE), {})
    r = simulate(cfg, sb, "regulator", opts, design=run_design(cfg), backend="c")
    assert not r.metrics["contact"]
    assert r.metrics["e_ss_inf"] < 0.2
    L = r.log
    after = L["t"] >= 100.0
    est_err = np.abs(L["z_s_est"][after] - L["z_s"][after])
    assert float(np.max(est_err)) < 3.0  # 2.67 m; with the box as the harmonics' prior, 7 m


FLAT_OUTAGE = ("real_seabed --seabed family:flat:depth=60,length=200,spacing=0.25 "
               "--sensor imagenex852 --t-final 200 --seed 452658610 --altitude0 2.05 "
               "--pitch0 -5.2 --ping-rate 6.25 --current 0.0267 --no-ahrs --latency 0.5 "
               "--dropout-burst 3.58 --burst-interval 30 --outliers 0.03 --outlier-size 10")


@needs_cc
def test_no_steady_offset_on_a_constant_slope() -> None:
    """A steady 10-deg ramp, nominal, default echo sounder: the regulator's mean altitude
    error over 100-250 s within 2 cm (pid, with its integrator, has none)."""
    cfg, sb, opts, _ = simulate_inputs(shlex.split(RAMP_10), {})
    r = simulate(cfg, sb, "regulator", dataclasses.replace(opts, log_dt=0.1),
                 design=run_design(cfg), backend="c")
    t, e = r.log["t"], r.log["e"]
    steady = (t > 100.0) & (t < 250.0)
    assert abs(float(np.mean(e[steady]))) <= 0.02


RAMP_10 = ("real_seabed --seabed family:ramps:depth=60,length=400,spacing=0.25,slope_deg=10,"
           "height=60,plateau=0,lead=20 --sensor imagenex852 --t-final 300")
