"""Closed-loop simulation: the multi-rate loop, metrics, C vs Python, Monte Carlo, CLI."""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import math
import subprocess
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import needs_cc

from bottomfollow.designer import sim as S
from bottomfollow.designer import strictjson
from bottomfollow.designer.cli import sim as cli_sim
from bottomfollow.designer.config import ConfigError, default_config
from bottomfollow.designer.controller.baselines import (
    PIDController,
    SimpleController,
    pid_params,
    simple_params,
)
from bottomfollow.designer.seabed import SeabedError
from bottomfollow.designer.sim import core, plants, runspec

CFG = default_config()
HAVE_REGULATOR = all(importlib.util.find_spec(m) is not None for m in (
    "bottomfollow.codegen.render", "bottomfollow.designer.controller.reference"))


class Constant:
    """A controller that holds (V_d, q) and records every call."""

    def __init__(self, q: float = 0.0) -> None:
        self.q = q
        self.calls: list[tuple[float, float, int]] = []
        self.inits: list[tuple[float, float]] = []

    def init(self, depth: float, altitude: float) -> None:
        self.inits.append((depth, altitude))

    def step(self, depth: float, altitude: float, fresh: int) -> tuple[float, float, int]:
        self.calls.append((depth, altitude, fresh))
        return CFG.mission.V_d, self.q, 0


def _spec(seabed: Any, controller: str = "simple", **kw: Any) -> S.RunSpec:
    opts = S.SimOptions(**kw)
    params = S.make_controller(controller, CFG).params
    return S.build_spec(CFG, seabed, controller, opts, params)


# ------------------------------------------------------------------ loop


def test_multirate_loop_and_zoh(ramp: Any) -> None:
    """Controller every 10 ms, altimeter every 100 ms, ZOH, first-order pitch autopilot."""
    spec = _spec(ramp, t_final=2.0, z0=15.0, log_dt=0.01)
    ctrl = Constant(q=0.01)
    Mv, log = S.run_python(spec, ctrl)
    assert len(ctrl.calls) == 200 and len(ctrl.inits) == 1
    fresh = [c[2] for c in ctrl.calls]
    assert fresh == [1 if k % 10 == 0 else 0 for k in range(200)]
    # first measurements: depth z0, altitude z_s(0) - z0 = 20 - 15
    assert ctrl.inits[0] == pytest.approx((15.0, 5.0))
    assert ctrl.calls[0][:2] == pytest.approx((15.0, 5.0))
    # between samples the last sample is passed, flagged stale
    assert ctrl.calls[5][1] == ctrl.calls[0][1]
    t = log[:, 0]
    q = log[:, S.LOG_COLUMNS.index("q")]
    th = log[:, S.LOG_COLUMNS.index("theta")]
    lam = CFG.autopilot.lambda_q
    assert np.allclose(q, 0.01 * (1 - np.exp(-lam * t)), atol=1e-12)
    assert np.allclose(th, 0.01 * (t - (1 - np.exp(-lam * t)) / lam), atol=1e-12)
    alt = log[:, S.LOG_COLUMNS.index("altitude_meas")]
    assert np.isfinite(alt[::10]).all() and np.isnan(alt[1:10]).all()
    assert Mv[S.M["n_steps"]] == 2000


def test_metrics_analytic_ramp(ramp: Any) -> None:
    """q_ref = 0 at constant depth over z_s = 20 + 0.1 x: e(t) = 0.05 t exactly."""
    spec = _spec(ramp, t_final=100.0, t_ss=60.0, z0=15.0, log_dt=None)
    Mv, _ = S.run_python(spec, Constant())
    m = S.finish_metrics(Mv, spec, 2.5)
    e2 = math.sqrt(0.0025 * (100.0**3 - 60.0**3) / 3.0)
    assert m["e_ss_2"] == pytest.approx(e2, rel=1e-9)
    assert m["e_ss_inf"] == pytest.approx(5.0, rel=1e-9)
    assert m["e_ss_rms"] == pytest.approx(e2 / math.sqrt(40.0), rel=1e-9)
    assert m["e_ss_mean"] == pytest.approx(4.0, rel=1e-9)
    assert m["altitude_min"] == pytest.approx(5.0, abs=1e-12)
    assert m["theta_max_deg"] == 0.0
    assert m["window"] == [60.0, 100.0] and m["t_f"] == 100.0
    assert m["x_final"] == pytest.approx(50.0, rel=1e-10)
    # |e| = 5 m at the end is beyond 0.5 h_d: not converged; with a 6 m tolerance it is
    assert m["converged"] is False and m["e_end_inf"] == pytest.approx(5.0)
    assert S.finish_metrics(Mv, spec, 6.0)["converged"] is True


@needs_cc
@pytest.mark.parametrize("controller", ["simple", "pid"])
def test_equilibrium_on_flat_seabed_c(flat: Any, controller: str) -> None:
    """Started on target over a flat seabed, every baseline stays exactly there."""
    opts = S.SimOptions(t_final=50.0, t_ss=10.0, z0=40.0 - CFG.mission.h_d)
    res = S.simulate(CFG, flat, controller, opts, backend="c")
    m = res.metrics
    assert res.backend == "c"
    assert m["e_ss_inf"] == 0.0 and m["e_ss_2"] == 0.0
    assert m["altitude_min"] == pytest.approx(CFG.mission.h_d) and m["converged"]


@needs_cc
def test_contact_detected(flat: Any) -> None:
    res = S.simulate(CFG, flat, "simple", S.SimOptions(t_final=5.0, z0=41.0), backend="c")
    assert res.metrics["contact"] and not res.metrics["converged"]
    assert res.metrics["t_contact"] == 0.0


def test_diverged_metrics_are_not_finite(ramp: Any) -> None:
    spec = _spec(ramp, t_final=1.0)
    Mv = np.zeros(len(S.M_FIELDS))
    Mv[S.M["diverged"]] = 1.0
    m = S.finish_metrics(Mv, spec, 2.5)
    assert math.isnan(m["e_ss_inf"]) and m["converged"] is False
    assert strictjson.clean(m)["e_ss_inf"] is None  # strict JSON


# --------------------------------------------------------- C vs Python


@needs_cc
@pytest.mark.parametrize("controller", ["simple", "pid"])
def test_c_and_python_loops_agree(controller: str) -> None:
    opts = S.SimOptions(t_final=20.0, t_ss=5.0, scenario=S.Scenario.from_config(CFG), seed=5,
                        log_dt=0.05)
    a = S.simulate(CFG, "sinusoid", controller, opts, backend="c")
    b = S.simulate(CFG, "sinusoid", controller, opts, backend="python")
    assert (a.backend, b.backend) == ("c", "python")
    for col in S.LOG_COLUMNS:
        assert np.allclose(a.log[col], b.log[col], rtol=0, atol=1e-9, equal_nan=True), col
    for key in ("e_ss_2", "e_ss_inf", "altitude_min", "theta_max_deg", "q_ref_activity"):
        assert a.metrics[key] == pytest.approx(b.metrics[key], rel=1e-9, abs=1e-12), key


@needs_cc
@pytest.mark.skipif(not HAVE_REGULATOR, reason="codegen.render / designer.reference missing")
def test_c_and_python_loops_agree_regulator(default_design: Any) -> None:
    design = default_design
    opts = S.SimOptions(t_final=8.0, t_ss=2.0, scenario=S.Scenario.from_config(CFG), seed=2,
                        log_dt=0.05)
    a = S.simulate(CFG, "bering", "regulator", opts, design=design, backend="c")
    b = S.simulate(CFG, "bering", "regulator", opts, design=design, backend="python")
    for col in S.LOG_COLUMNS[:-1]:  # flags are compared below
        assert np.allclose(a.log[col], b.log[col], rtol=0, atol=1e-9, equal_nan=True), col
    assert np.array_equal(a.log["flags"], b.log["flags"])
    assert a.metrics["e_ss_inf"] == pytest.approx(b.metrics["e_ss_inf"], rel=1e-9)


def test_python_baselines_match_their_parameter_vectors() -> None:
    sp = simple_params(CFG, np.array(CFG.gains.K), np.array(CFG.gains.L1))
    assert sp["l0"] == CFG.gains.L1[0][0] and sp["K2"] == CFG.gains.K[2]
    c = SimpleController(sp)
    c.init(40.0, 5.0)
    u, q, _ = c.step(40.0, 5.0, 1)
    assert (u, q) == (pytest.approx(CFG.mission.V_d), 0.0)
    p = PIDController(pid_params(CFG))
    p.init(40.0, 6.0)  # 1 m too high: pitch down (q < 0)
    p.set_pitch(0.0)
    assert p.step(40.0, 6.0, 1)[1] < 0.0


# ---------------------------------------------------------- disturbances


def test_measurement_faults_are_seeded_and_bounded() -> None:
    scn = S.Scenario(noise_depth=0.05, noise_altitude=0.1, dropout_prob=0.2, outlier_prob=0.0)
    nd, na = runspec._measurement_arrays(scn, np.random.default_rng(1), 10000, 10)
    nd2, na2 = runspec._measurement_arrays(scn, np.random.default_rng(1), 10000, 10)
    assert np.array_equal(nd, nd2) and np.array_equal(na, na2, equal_nan=True)
    assert np.max(np.abs(nd)) <= 0.05 and np.nanmax(np.abs(na)) <= 0.1
    assert 0.15 < np.mean(np.isnan(na)) < 0.25
    d = runspec._dist_signals(S.Scenario(b_u=0.01, b_q=0.02), np.random.default_rng(0))
    t = np.linspace(0, 500, 5001)
    for i, bound in ((0, 0.01), (1, 0.02)):
        vals = [plants._dist_eval(d[i], float(tt)) for tt in t]
        assert max(abs(v) for v in vals) <= bound + 1e-15


def test_scenario_validation() -> None:
    with pytest.raises(ConfigError, match="scenario.dropout_prob"):
        S.Scenario(dropout_prob=1.5).validate()
    with pytest.raises(ConfigError, match="scenario.noise_depth"):
        S.Scenario(noise_depth=-1.0).validate()


# ---------------------------------------------------------- bad inputs


def test_bad_inputs(ramp: Any, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="controller"):
        S.make_controller("lqg", CFG)
    with pytest.raises(ConfigError, match="backend"):
        S.simulate(CFG, ramp, "simple", backend="fortran")
    with pytest.raises(ConfigError, match="t_ss"):
        S.simulate(CFG, ramp, "simple", S.SimOptions(t_final=10.0, t_ss=10.0))
    with pytest.raises(ConfigError, match="t_final"):
        S.simulate(CFG, ramp, "simple", S.SimOptions(t_final=-1.0))
    bad = tmp_path / "bad.csv"
    bad.write_text("x_m,depth_m\n0,10\n1,abc\n")
    with pytest.raises(SeabedError):
        S.simulate(CFG, str(bad), "simple")
    with pytest.raises(SeabedError):
        S.simulate(CFG, str(tmp_path / "missing.csv"), "simple")
    with pytest.raises(ConfigError, match="runs"):
        S.monte_carlo(CFG, ramp, runs=0, controller="simple")
    sampling = dataclasses.replace(CFG.sampling, dt_plant=0.003)
    with pytest.raises(ConfigError, match="sampling.dt_control"):
        S.simulate(dataclasses.replace(CFG, sampling=sampling), ramp, "simple")


# ----------------------------------------------------------- Monte Carlo


def test_perturbed_vehicles() -> None:
    vs = S.perturbed_vehicles(CFG.vehicle, 50, seed=3)
    assert vs == S.perturbed_vehicles(CFG.vehicle, 50, seed=3)
    for name in S.MC_PARAMETERS:
        nominal = getattr(CFG.vehicle, name)
        ratios = np.array([getattr(v, name) / nominal for v in vs])
        assert np.all(np.abs(ratios - 1.0) <= 0.2) and np.std(ratios) > 0.05


@needs_cc
def test_monte_carlo_statistics_and_worker_independence() -> None:
    opts = S.SimOptions(t_final=40.0)
    a = S.monte_carlo(CFG, "portsmouth", runs=4, seed=3, controller="simple", options=opts,
                      workers=1, progress=False).to_json()
    b = S.monte_carlo(CFG, "portsmouth", runs=4, seed=3, controller="simple", options=opts,
                      workers=2, progress=False).to_json()
    for key in ("runs", "converged_fraction", "seed", "e_ss_2", "e_ss_inf"):
        assert key in a
    assert a["runs"] == 4 and a["seed"] == 3 and a["converged_fraction"] == 1.0
    assert a["e_ss_2"] == b["e_ss_2"] and a["e_ss_inf"] == b["e_ss_inf"]
    s = a["e_ss_inf"]
    assert s["min"] <= s["mean"] <= s["max"] and s["var"] >= 0.0
    json.dumps(a, allow_nan=False)


# ------------------------------------------------------------------ CLI


def _ns(**kw: Any) -> argparse.Namespace:
    base = dict(config=None, seabed="portsmouth", controller="simple", json=True, t_final=30.0,
                t_ss=None, z0=None, disturbances=False, seed=0, backend="auto")
    base.update(kw)
    return argparse.Namespace(**base)


def test_cmd_simulate_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_sim.cmd_simulate(_ns()) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("e_ss_2", "e_ss_inf", "e_ss_rms", "t_ss", "t_f", "altitude_min",
                "theta_max_deg", "converged"):
        assert key in out
    assert out["t_f"] == 30.0 and out["t_ss"] == 18.0


def test_cmd_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="controller"):
        cli_sim.cmd_simulate(_ns(controller="bang-bang"))
    with pytest.raises(SeabedError):
        cli_sim.cmd_simulate(_ns(seabed=str(tmp_path / "nope.csv")))
    with pytest.raises(ConfigError, match="--runs"):
        cli_sim.cmd_montecarlo(_ns(runs=0, workers=None, spread=0.2))
    with pytest.raises(ConfigError, match="t-final"):
        cli_sim.cmd_simulate(_ns(t_final=float("nan")))


def test_cli_exit_codes(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from bottomfollow.designer.cli import main

    assert main(["simulate", "--seabed", "sinusoid", "--controller", "nope"]) == 2
    bad = tmp_path / "bad.csv"
    bad.write_text("not,a,seabed\n")
    assert main(["simulate", "--seabed", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "Traceback" not in err
    assert main(["montecarlo", "--seabed", "portsmouth", "--runs", "2", "--controller", "pid",
                 "--t-final", "20", "--json", "--workers", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs"] == 2 and out["converged_fraction"] == 1.0


@needs_cc
def test_core_cache_is_reused(default_design: Any, tmp_path: Path,
                              monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled core is cached per source hash: a second build with the same
    sources runs no compiler and leaves the library alone; other sources (the
    regulator's files, or one changed byte in them) give another library."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("BOTTOMFOLLOW_CACHE", str(cache))
    compiles: list[list[str]] = []

    def counting_run(cmd: list[str], **kw: Any) -> subprocess.CompletedProcess[str]:
        compiles.append(cmd)
        return subprocess.run(cmd, **kw)

    def no_run(cmd: list[str], **kw: Any) -> subprocess.CompletedProcess[str]:
        raise AssertionError(f"the cached core was compiled again: {cmd}")

    def use(run: Any) -> None:  # only the core's subprocess calls, not everyone's
        monkeypatch.setattr(core, "subprocess", types.SimpleNamespace(
            run=run, TimeoutExpired=subprocess.TimeoutExpired))

    use(counting_run)
    lib = S.build_core(None)
    assert len(compiles) == 1 and lib.parent == cache and lib.is_file()
    before = lib.stat()
    use(no_run)
    assert S.build_core(None) == lib
    after = lib.stat()
    assert (after.st_ino, after.st_mtime_ns, after.st_size) == (
        before.st_ino, before.st_mtime_ns, before.st_size)
    assert sorted(p.name for p in cache.iterdir()) == [lib.name]  # no build left behind
    # other sources: a new library each, the first one untouched
    files = S.make_controller("regulator", CFG, default_design, need_c=True).regulator_files
    assert files is not None
    edited = {**files, "bf_controller.c": files["bf_controller.c"] + "/* edited */\n"}
    use(counting_run)
    with_reg, with_edit = S.build_core(files), S.build_core(edited)
    assert len(compiles) == 3
    assert len({lib, with_reg, with_edit}) == 3
    assert with_reg.parent == cache and with_edit.parent == cache
    assert lib.stat().st_mtime_ns == before.st_mtime_ns
    use(no_run)
    assert S.build_core(files) == with_reg and S.build_core(edited) == with_edit
