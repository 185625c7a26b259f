"""The safety campaign's machinery (``python -m benchmarks.safety``, issue 19 item 4 b):
the simulator's timing and fault options (Scenario, ``simulate``), the clearance
figures of a run, the guarantee's bound check, the draws and their replay commands,
local and dask runs.

Oracles: the ping period and the delay in the packed run; the lost echoes (the
instrument's no-return value, a fraction and bursts of the drawn length); a run
without the new faults keeps every random number; C equals Python with them; a
hand-made log's clearance and reversals; ramps and steps against the
slope-and-step bound; a campaign run equals ``bottomfollow simulate`` of its command.
No count of the campaign is pinned here.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import needs_cc

from benchmarks import safety
from bottomfollow.designer.cli import main
from bottomfollow.designer.cli.sim import simulate_inputs
from bottomfollow.designer.config import ConfigError, default_config, load_config
from bottomfollow.designer.seabed import resolve_seabed
from bottomfollow.designer.sim import (
    LOG_COLUMNS,
    Scenario,
    SimOptions,
    build_spec,
    clearance_figures,
    simulate,
)
from bottomfollow.designer.sim.layout import P
from bottomfollow.designer.sim.sensors import measure

CFG = default_config()  # the Imagenex 852 (5 Hz, no delay, no return: its 50 m scale)
FLAT = resolve_seabed("family:flat:length=100")


def _spec(scn: Scenario, t_final: float = 60.0, seed: int = 3) -> Any:
    return build_spec(CFG, FLAT, "simple", SimOptions(t_final=t_final, z0=40.0, sensor=None,
                                                      scenario=scn, seed=seed), np.zeros(0))


def test_ping_rate_and_latency_error_reach_the_plant() -> None:
    base = _spec(Scenario())
    s = _spec(Scenario(ping_rate_hz=2.5, latency_error_s=0.3))
    assert base.P[P["n_alt"]] == 20 and s.P[P["n_alt"]] == 40
    assert base.P[P["sn_delay"]] == 0.0 and s.P[P["sn_delay"]] == pytest.approx(0.3)


def test_lost_echoes_fraction_and_bursts() -> None:
    base = _spec(Scenario(), t_final=2000.0)
    lost = _spec(Scenario(echo_loss_prob=0.3), t_final=2000.0)
    frac = float(np.mean(lost.ping[:, 1] == -1.0))
    assert abs(frac - 0.3) < 0.02, frac
    burst = _spec(Scenario(burst_s=5.0, burst_every_s=30.0), t_final=2000.0)
    gone = burst.ping[:, 1] == -1.0
    edges = np.flatnonzero(np.diff(gone.astype(int)))
    runs = np.diff(np.concatenate([[0], edges + 1, [gone.size]]))[int(not gone[0])::2]
    assert 40 < runs.size < 90  # 2000 s / 30 s, merged when they overlap
    assert np.all(runs >= 25)  # 5 s at 5 Hz (the last may be cut by the end)
    for spec in (lost, burst):  # every other random number is the one drawn without them
        for name in ("dist", "noise_depth", "alt_add", "pitch_add"):
            assert np.array_equal(getattr(spec, name), getattr(base, name), equal_nan=True)
        assert np.array_equal(spec.ping[:, [0, 2, 3]], base.ping[:, [0, 2, 3]])
        assert np.array_equal(spec.ping[~(spec.ping[:, 1] == -1.0), 1],
                              base.ping[~(spec.ping[:, 1] == -1.0), 1])


@pytest.mark.parametrize(("preset", "value"), [("imagenex852", 50.0), ("psa916", 0.0)])
def test_a_lost_echo_reports_the_no_return_value(preset: str, value: float) -> None:
    spec = build_spec(CFG, FLAT, "simple", SimOptions(t_final=1.0, z0=40.0, sensor=preset),
                      np.zeros(0))
    rnd = np.array([0.0, -1.0, 1.0, 0.0])
    assert measure(spec.P, spec.seabed, 10.0, 40.0, 0.0, rnd, 0.0)[0] == value
    rnd[1] = 1.0
    assert measure(spec.P, spec.seabed, 10.0, 40.0, 0.0, rnd, 0.0)[0] == pytest.approx(8.0)


@needs_cc
def test_c_equals_python_with_the_timing_and_faults() -> None:
    scn = Scenario(ping_rate_hz=2.0, latency_error_s=0.4, echo_loss_prob=0.3, burst_s=2.0,
                   burst_every_s=10.0, outlier_prob=0.03, outlier_size=10.0, current_mean=0.04)
    opts = SimOptions(t_final=40.0, z0=40.0, theta0=math.radians(-20.0), sensor=None,
                      scenario=scn, seed=11)
    sb = resolve_seabed("family:steps:length=100,lead=5,height=2")
    c = simulate(CFG, sb, "simple", opts, backend="c").metrics
    py = simulate(CFG, sb, "simple", opts, backend="python").metrics
    for key in ("altitude_min", "e_ss_inf", "theta_max_deg", "x_final"):
        assert c[key] == pytest.approx(py[key], rel=1e-9, abs=1e-9), key


@pytest.mark.parametrize(("scn", "field"), [
    (Scenario(echo_loss_prob=1.5), "scenario.echo_loss_prob"),
    (Scenario(burst_every_s=0.0), "scenario.burst_every_s"),
    (Scenario(burst_s=-1.0), "scenario.burst_s"),
    (Scenario(latency_error_s=-10.0), "scenario.latency_error_s"),
    (Scenario(latency_error_s=-0.5), "scenario.latency_error_s"),  # the delay would be < 0
    (Scenario(ping_rate_hz=3.0), "scenario.ping_rate_hz"),  # 333.3 ms: not 10 ms steps
    (Scenario(ping_rate_hz=math.nan), "scenario.ping_rate_hz"),
])
def test_bad_scenario_names_the_field(scn: Scenario, field: str) -> None:
    with pytest.raises(ConfigError) as exc:
        _spec(scn)
    assert exc.value.field == field


@pytest.mark.parametrize(("args", "option"), [
    (["--ping-rate", "3"], "--ping-rate"), (["--ping-rate", "0"], "--ping-rate"),
    (["--ping-rate", "nan"], "--ping-rate"),
    (["--latency-error", "-1"], "--latency-error"), (["--latency-error", "9"], "--latency-error"),
    (["--latency", "-0.1"], "--latency"), (["--latency", "inf"], "--latency"),
    (["--dropouts", "1.5"], "--dropouts"), (["--dropout-burst", "0"], "--dropout-burst"),
    (["--burst-interval", "5"], "--burst-interval"),
    (["--dropout-burst", "2", "--burst-interval", "-1"], "--burst-interval"),
    (["--outliers", "-0.1"], "--outliers"), (["--outlier-size", "-1"], "--outlier-size"),
    (["--current", "2"], "--current"), (["--pitch0", "95"], "--pitch0"),
    (["--altitude0", "0"], "--altitude0"), (["--altitude0", "5", "--z0", "3"], "--altitude0"),
])
def test_bad_simulate_options_are_exit_2(args: list[str], option: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["simulate", "--seabed", "family:flat:length=100", "--controller", "simple",
               "--t-final", "5", *args])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith(f"error: {option}:"), err
    assert len(err.strip().splitlines()) == 1


def test_start_options() -> None:
    cfg, sb, opts, ctl = simulate_inputs(["--seabed", "family:flat:length=100,depth=30",
                                          "--altitude0", "7.5", "--pitch0", "-20",
                                          "--controller", "simple", "--dropouts", "0.3",
                                          "--outliers", "0.03", "--current", "-0.05"])
    assert ctl == "simple" and opts.z0 == pytest.approx(22.5)
    assert opts.theta0 == pytest.approx(math.radians(-20.0))
    scn = opts.scenario
    assert (scn.echo_loss_prob, scn.outlier_prob, scn.outlier_size, scn.current_mean) == \
        (0.3, 0.03, 10.0, -0.05)


# -------------------------------------------------------------- figures


def _log(alt: list[float], q: list[float], dt: float = 0.01) -> np.ndarray:
    n = len(alt)
    log = np.zeros((n, len(LOG_COLUMNS)))
    col = {c: i for i, c in enumerate(LOG_COLUMNS)}
    log[:, col["t"]] = np.arange(n) * dt
    log[:, col["x"]] = np.arange(n) * 0.5 * dt
    log[:, col["z_s"]] = 50.0
    log[:, col["z"]] = 50.0 - np.asarray(alt)
    log[:, col["q_ref"]] = q
    return log


def test_clearance_figures_oracle() -> None:
    q = [0.5, 0.5, 0.1, -0.5, 0.0, -0.5, 0.5, 0.2]
    f = clearance_figures(_log([1.0, 1.5, 2.5, 3.0, 2.2, 4.0, 5.0, 5.0], q), 2.0, 0.5)
    # after it first reached 2 m; the 1 m start is not judged
    assert f["clearance"] == pytest.approx(2.2)
    assert f["t_altitude_min"] == 0.0
    assert f["q_reversals_60s"] == 2  # +q_max -> -q_max -> +q_max
    assert clearance_figures(_log([1.0, 1.5], [0.0, 0.0]), 2.0, 0.5)["clearance"] is None
    high = clearance_figures(_log([3.0, 2.5, 2.9], [0.0] * 3), 2.0, 0.5)
    assert high["clearance"] == pytest.approx(2.5)


@pytest.mark.parametrize(("spec", "inside"), [
    ("family:flat:length=200", True),
    ("family:ramps:slope_deg=25,height=20,lead=20,length=200", True),
    ("family:ramps:slope_deg=40,height=20,lead=20,length=200", False),
    ("family:steps:height=2,lead=20,length=200", True),
    ("family:steps:height=4,lead=20,length=200", False),
])
def test_bound_excess(spec: str, inside: bool) -> None:
    """The slope-and-step bound (30 deg, 3 m): a 40 deg ramp of 20 m leaves it by about
    20 (1 - tan 30 / tan 40) - 3 = 3.2 m; a 4 m step by 4 - 3 - 0.7 tan 30 = 0.6 m."""
    b = safety.Bounds(2.0, 30.0, 3.0, "test")
    e = safety.bound_excess(resolve_seabed(spec), 190.0, b)
    assert (e <= 0.0) == inside, e
    if "slope_deg=40" in spec:
        assert e == pytest.approx(20.0 * (1.0 - math.tan(math.radians(30.0))
                                          / math.tan(math.radians(40.0))) - 3.0, abs=0.2)
    # only the stretch flown over counts: before the feature, within
    assert safety.bound_excess(resolve_seabed(spec), 10.0, b) <= 0.0


def test_guarantee_bounds() -> None:
    b = safety.guarantee_bounds(CFG)
    assert 0.0 < b.clearance_m < CFG.mission.h_d
    assert 0.0 < b.slope_deg < CFG.limits.theta_max_deg
    assert 0.0 < b.step_m < CFG.mission.h_d
    if safety._clearance_layer() is None:
        assert b.clearance_m == pytest.approx(safety.CLEARANCE_FRACTION * CFG.mission.h_d)
        assert b.slope_deg == safety.DEFAULT_SLOPE_DEG and "default" in b.source


# ---------------------------------------------------------------- draws


def test_draws_are_seeded_per_family_and_parse() -> None:
    one = safety.draw_campaign(1, 5)
    two = safety.draw_campaign(2, 5)
    assert one == safety.draw_campaign(1, 5)
    assert len(one) == len(safety.FAMILIES) and len(two) == 2 * len(safety.FAMILIES)
    for a, b in zip(one, two[::2], strict=True):  # a family's draws ignore the others'
        assert dataclasses.replace(a, index=b.index) == b
    for d in two:
        assert safety.ALTITUDE0_M[0] <= d.altitude0 <= safety.ALTITUDE0_M[1]
        assert abs(d.pitch0_deg) <= safety.PITCH0_MAX_DEG
        assert d.ping_rate_hz in safety.PING_RATES_HZ
        assert 0.0 <= d.true_latency_s <= safety.MAX_LATENCY_S + 1e-9
        cfg, sb, opts, ctl = simulate_inputs(d.argv("simple"))
        assert ctl == "simple" and sb.name.split(":")[0] in (d.seabed.split(":")[0],
                                                             d.seabed.split(".npz")[0])
        assert opts.z0 == pytest.approx(float(sb.depth_at(0.0)) - d.altitude0)
        assert cfg.sensor.preset == d.sensor and (cfg.sensor.ahrs is not False) == d.ahrs
        # each family flies the design whose envelope climbs its slopes
        assert cfg.name == safety.FAMILY_CONFIGS.get(d.family, safety.CONFIG) == d.config
        assert d.command().split()[2] == d.config


def test_family_designs_climb_their_slopes() -> None:
    """A family flies a design whose pitch envelope exceeds the family's steepest slope
    (issue 19: slopes up to the design's climb capability); the paper's sinusoid (45 deg)
    is beyond real_seabed's envelope, so it flies the paper's design."""
    for family, config in safety.FAMILY_CONFIGS.items():
        assert family in safety.FAMILIES
        sb = resolve_seabed(f"family:{family}")
        slope = math.degrees(math.atan(float(np.max(np.abs(np.gradient(sb.depth, sb.spacing))))))
        assert slope > load_config(safety.CONFIG).limits.theta_max_deg - 1.0
        assert slope < load_config(config).limits.theta_max_deg - 10.0


def _draw(**kw: Any) -> safety.Draw:
    base = {"index": 0, "family": "steps", "seabed": "family:steps:depth=60,length=100,lead=10",
            "sensor": "imagenex852", "ahrs": True, "latency_s": None, "latency_error_s": 0.35,
            "ping_rate_hz": 2.5, "dropouts": 0.3, "burst_s": 2.5, "outliers": 0.03,
            "current": 0.02, "altitude0": 3.5, "pitch0_deg": -25.0, "t_final": 60.0, "seed": 9}
    base.update(kw)
    return safety.Draw(**base)


@needs_cc
def test_a_campaign_run_replays_from_its_command(capsys: pytest.CaptureFixture[str]) -> None:
    d = _draw()
    prep = safety.prepare([d])
    results, _, _ = safety.run_campaign(prep, 1, None, lambda n: None)
    for i, ctl in ((0, "regulator"), (1, "simple")):
        assert main(["simulate", *d.argv(ctl), "--json"]) == 0
        j = json.loads(capsys.readouterr().out)
        assert j["altitude_min"] == results[i]["altitude_min"], ctl
        assert j["contact"] == results[i]["contact"]
    assert d.command().startswith("bottomfollow simulate real_seabed --seabed family:steps")


@needs_cc
@pytest.mark.slow
def test_campaign_on_dask_equals_local(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    prep = safety.prepare([_draw(), _draw(index=1, sensor="ping2", ahrs=False, seed=4)])
    local, _, _ = safety.run_campaign(prep, 1, None, lambda n: None)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  env={"BOTTOMFOLLOW_CACHE": str(tmp_path)},
                                  scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as c:
        remote, n, _ = safety.run_campaign(prep, 1, c.scheduler_address, lambda n: None)
    assert n == 2 and set(remote) == set(local)
    for i in local:
        a = {k: v for k, v in local[i].items() if k != "cpu_s"}
        b = {k: v for k, v in remote[i].items() if k != "cpu_s"}
        assert a == b


@needs_cc
@pytest.mark.slow
def test_campaign_end_to_end_writes_results_and_readme(tmp_path: Path) -> None:
    out = tmp_path / "results"
    assert safety.main(["--per-family", "1", "--seed", "5", "--out", str(out)]) == 0
    payload = json.loads((out / "safety_quick.json").read_text())
    assert (out / "safety_quick.md").is_file()
    rows = payload["verdict_rows"]
    assert payload["verdict"] == all(ok is not False for *_, ok in rows)
    t = payload["summary"]["totals"]
    assert t["runs"] == len(safety.FAMILIES)
    assert t["contacts"] == sum(r["regulator"]["contact"] for r in payload["summary"]["records"])
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\n{safety.README_BEGIN}\nold\n{safety.README_END}\n\nend\n")
    assert safety.main(["--readme", str(readme), "--out", str(out)]) == 2  # no full results
    payload["quick"] = False
    (out / "safety.json").write_text(json.dumps(payload))
    assert safety.main(["--readme", str(readme), "--out", str(out)]) == 0
    text = readme.read_text()
    assert "old" not in text and text.endswith("end\n") and "| flat | 1 |" in text


#: A campaign draw (``python -m benchmarks.safety``, seed 1001): 1.6 m above a Monterey
#: canyon wall of about 40 deg, nose down 27.6 deg. The regulator commands the full
#: pull-up from t = 0 and still touches.
CANYON_START = ("real_seabed --seabed monterey_canyon_grid.npz:1493.87,1539.76:1300.76,"
                "1591.81 --sensor psa916 --t-final 200 --seed 845454742 --altitude0 1.61 "
                "--pitch0 -27.6 --ping-rate 5 --current 0.0311 --no-ahrs --latency-error 0.988 "
                "--dropouts 0.3 --outliers 0.03 --outlier-size 10")


def test_max_pullup_tells_a_start_no_controller_saves() -> None:
    """The design model's maximum pull-up from the start: over a level seabed it keeps
    the start's altitude; from the canyon draw it touches (no controller could have
    avoided that contact); from 4 m and level over the same wall it keeps off it."""
    from bottomfollow.designer.sim.campaign import max_pullup_altitude

    cfg, sb, opts, _ = simulate_inputs(CANYON_START.split(), {})
    assert max_pullup_altitude(cfg, sb, opts) < 0.0
    level = CANYON_START.replace("--altitude0 1.61 --pitch0 -27.6", "--altitude0 4 --pitch0 0")
    cfg, sb, opts, _ = simulate_inputs(level.split(), {})
    assert 2.0 < max_pullup_altitude(cfg, sb, opts) < 4.0
    cfg, sb, opts, _ = simulate_inputs("real_seabed --seabed family:flat --altitude0 5".split(), {})
    assert max_pullup_altitude(cfg, sb, opts) == pytest.approx(5.0, abs=1e-9)


def test_unviable_contacts_are_counted_apart() -> None:
    """Only a contact whose maximum pull-up touches too counts as unviable; the verdict
    row is information, and the contact verdict still counts every contact."""
    def rec(contact: bool, pull: float | None) -> dict[str, Any]:
        return {"regulator": {"contact": contact}, "pullup_min_m": pull}

    assert safety._unviable(rec(True, -0.4))
    assert not safety._unviable(rec(True, 0.3))
    assert not safety._unviable(rec(False, None))
    assert not safety._unviable(rec(True, None))
    totals = {"runs": 10, "contacts": 2, "contacts_unviable": 1, "below_clearance_within": 0,
              "below_clearance_start": 0, "within_bounds": 10, "item5_failed": [],
              "item5_clean_failed": [], "clean_runs": 3}
    rows = safety.verdict_rows({"totals": totals, "cpu_s_runs": 1.0},
                               safety.Bounds(2.0, 22.5, 2.0, "test"), True, 1.0)
    assert rows[0][3] is False
    assert rows[1][1] == "1 of 2" and rows[1][3] is None


def test_start_limited_clearance_is_counted_apart() -> None:
    """A run within the bounds below clearance_m counts as start-limited only when the
    maximum pull-up from its start goes below clearance_m too; the row beside the
    clearance check is information, and that check still counts every such run."""
    def rec(clearance: float | None, pull: float | None) -> dict[str, Any]:
        return {"regulator": {"contact": False, "clearance": clearance},
                "pullup_min_m": pull, "bounds": {"clearance_m": 2.0}}

    assert safety._start_limited(rec(1.4, 1.6))
    assert not safety._start_limited(rec(1.4, 2.3))  # the start allowed it: the controller's
    assert not safety._start_limited(rec(2.5, 1.6))  # not below clearance_m
    assert not safety._start_limited(rec(1.4, None))  # never flown by the pull-up
    assert safety._start_limited(rec(None, 1.0))  # never reached clearance_m
    totals = {"runs": 10, "contacts": 0, "contacts_unviable": 0, "below_clearance_within": 3,
              "below_clearance_start": 2, "within_bounds": 10, "item5_failed": [],
              "item5_clean_failed": [], "clean_runs": 3}
    rows = safety.verdict_rows({"totals": totals, "cpu_s_runs": 1.0},
                               safety.Bounds(2.0, 22.5, 2.0, "test"), True, 1.0)
    assert rows[2][1] == "3 of 10 below" and rows[2][3] is False
    assert rows[3][1] == "2 of 3" and rows[3][3] is None
