"""``bottomfollow bound``: the physical limit by trajectory optimisation (issue 21, item 1).

Oracles: a flat seabed is followed exactly (zero error); the full-preview optimum is
never above the sensor-preview reference (chasing or flying the mean) nor above any
controller's nominal figure on the same seabed and window; the windowed solve is close
to one solve over the whole window and never below it; the beam's reach is
``h_d tan(mount + beam / 2)``. Failures: a solve that does not converge is exit 1 with
one line, bad input exit 2 with one line naming the option.
"""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from bottomfollow.designer.bound import BoundError, BoundOptions, beam_preview, bound, ocp
from bottomfollow.designer.cli import main
from bottomfollow.designer.cli.sim import with_sensor
from bottomfollow.designer.config import ConfigError, default_config, load_config
from bottomfollow.designer.seabed import resolve_seabed
from bottomfollow.designer.sim import SimOptions, sensors, simulate

SAND = "family:sandwaves:wavelength=8,amplitude=1.5,length=100"
STEP = "family:steps:height=2,lead=12,plateau=20,length=100"


def _short(**kw: object) -> BoundOptions:
    base = {"t_final": 40.0, "t_ss": 20.0, "workers": 1, "warmup_s": 10.0, "horizon_s": 4.0}
    base.update(kw)
    return BoundOptions(**base)  # type: ignore[arg-type]


def test_beam_preview_is_the_beams_reach_at_h_d() -> None:
    cfg = load_config("real_seabed")
    echo = sensors.from_config(cfg).echo
    want = cfg.mission.h_d * math.tan(math.radians(echo.mount_deg + echo.beam_deg / 2))
    assert beam_preview(cfg) == pytest.approx(want, rel=1e-12)
    assert beam_preview(with_sensor(cfg, "ideal")) == 0.0
    tilted = dataclasses.replace(cfg, sensor=dataclasses.replace(cfg.sensor, mount_deg=20.0))
    assert beam_preview(tilted) == pytest.approx(
        cfg.mission.h_d * math.tan(math.radians(20.0 + echo.beam_deg / 2)))


def test_flat_seabed_is_followed_exactly() -> None:
    res = bound(default_config(), resolve_seabed("family:flat:length=100"), _short())
    for tr in (res.full, res.chase, res.mean):
        assert tr is not None
        assert tr.metrics["e_ss_rms"] < 1e-6 and tr.metrics["e_ss_inf"] < 1e-5
        assert tr.metrics["solver_status"] in ocp.CONVERGED


@pytest.mark.slow
@pytest.mark.parametrize("spec", [SAND, STEP])
def test_full_preview_below_sensor_preview_and_every_controller(spec: str) -> None:
    cfg = load_config("real_seabed")
    sb = resolve_seabed(spec)
    o = _short()
    res = bound(cfg, sb, o)
    assert res.full is not None and res.chase is not None and res.mean is not None
    full = res.full.metrics
    assert full["solver_status"] in ocp.CONVERGED
    assert full["theta_max_deg"] <= cfg.limits.theta_max_deg + 0.5
    slack = 1e-4  # the receding horizon's IPOPT tolerance
    assert full["e_ss_rms"] <= res.chase.metrics["e_ss_rms"] + slack
    assert full["e_ss_rms"] <= res.mean.metrics["e_ss_rms"] + slack
    assert res.sensor is not None
    assert res.sensor.metrics["e_ss_rms"] == min(res.chase.metrics["e_ss_rms"],
                                                 res.mean.metrics["e_ss_rms"])
    opts = SimOptions(t_final=o.t_final, t_ss=o.t_ss, z0=float(sb.depth_at(0.0)) - 5.0,
                      sensor=sensors.from_config(cfg))
    for ctrl in ("regulator", "simple", "pid"):
        m = simulate(cfg, sb, ctrl, opts).metrics
        assert full["e_ss_rms"] <= m["e_ss_rms"], ctrl


@pytest.mark.slow
def test_windows_match_one_solve() -> None:
    cfg = load_config("real_seabed")
    sb = resolve_seabed(STEP)
    one = bound(cfg, sb, _short(t_final=80.0, t_ss=20.0, sensor=False, window_s=1000.0))
    split = bound(cfg, sb, _short(t_final=80.0, t_ss=20.0, sensor=False, window_s=20.0,
                                  overlap_s=10.0))
    assert one.full is not None and split.full is not None
    assert one.full.metrics["solves"] == 1 and split.full.metrics["solves"] == 3
    a, b = one.full.metrics["e_ss_rms"], split.full.metrics["e_ss_rms"]
    assert a - 1e-6 <= b <= 1.05 * a + 1e-4


def test_bad_options_name_the_option() -> None:
    sb = resolve_seabed("family:flat:length=100")
    cases = [(BoundOptions(t_final=1000.0), "--t-final"),  # 500 m on a 100 m seabed
             (BoundOptions(t_final=-1.0), "--t-final"),
             (BoundOptions(t_final=40.0, t_ss=50.0), "--t-ss"),
             (BoundOptions(t_final=40.0, preview_m=math.nan), "--preview"),
             (BoundOptions(t_final=40.0, full=False, sensor=False), "--preview")]
    for o, field in cases:
        with pytest.raises(ConfigError) as exc:
            bound(default_config(), sb, o)
        assert exc.value.field == field


@pytest.mark.parametrize("argv, field", [
    (["--seabed", "no_such_seabed"], "no_such_seabed"),
    (["--seabed", "family:flat:length=100"], "--t-final"),
    (["--seabed", "sinusoid", "--preview", "ahead"], "--preview"),
    (["--seabed", "sinusoid", "--preview", "inf"], "--preview"),
    (["--seabed", "sinusoid", "--t-final", "100", "--t-ss", "200"], "--t-ss"),
])
def test_cli_bad_input_exit_2_one_line(argv: list[str], field: str,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bound", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0], err


def test_cli_json_keys(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["bound", "--seabed", "family:flat:length=100", "--preview", "full",
               "--t-final", "30", "--t-ss", "10", "--workers", "1", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("e_ss_rms", "e_ss_inf", "altitude_min", "theta_max_deg", "solver_status",
                "t_ss", "t_f", "e_ss_2"):
        assert key in out
    assert out["solver_status"] in ocp.CONVERGED
    assert out["t_ss"] == 10.0 and out["t_f"] == 30.0
    assert out["e_ss_rms"] < 1e-6


def test_non_converged_solve_is_exit_1_one_line(monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(ocp.IPOPT_OPTIONS, "ipopt.max_iter", 1)
    ocp.plan_solver.cache_clear()
    try:
        with pytest.raises(BoundError, match="did not converge"):
            bound(load_config("real_seabed"), resolve_seabed(SAND),
                  _short(sensor=False, t_final=30.0, t_ss=10.0))
        rc = main(["bound", "real_seabed", "--seabed", SAND, "--preview", "full",
                   "--t-final", "30", "--t-ss", "10", "--workers", "1", "--json"])
        captured = capsys.readouterr()
        assert rc == 1 and captured.out == ""
        err = captured.err.strip().splitlines()
        assert len(err) == 1 and "did not converge" in err[0], err
    finally:
        ocp.plan_solver.cache_clear()
