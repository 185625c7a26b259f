"""The clearance layer (issue 19): its pull-up table, its configuration, and oracle runs.

The campaign over seabed families is ``benchmarks/safety.py``; these are the layer's
own checks: the loss table against the closed form of a pull-up without heave and
without autopilot lag, its monotonicity, the bad ``[safety]`` values (exit 2 naming the
field), a pull-up over a ramp at the slope bound that keeps the clearance, the layer
silent on a level seabed at ``h_d``, and C equal to Python bit for bit while it acts.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import needs_cc

from bottomfollow.designer.cli import main
from bottomfollow.designer.config import default_config
from bottomfollow.designer.controller.flags import FLAGS
from bottomfollow.designer.controller.reference import ReferenceController
from bottomfollow.designer.controller.safety import clearance
from bottomfollow.designer.design import Design
from bottomfollow.designer.design.clearance import (
    clearance_params,
    default_clearance,
    default_slope,
    pullup_loss,
)
from bottomfollow.designer.sim import SimOptions, simulate

CLEARANCE = FLAGS["CLEARANCE"]


def test_loss_matches_the_closed_form_without_heave_and_lag() -> None:
    """No heave (``w = 0``), a near-instant autopilot (1 ms), no envelope: from level
    flight at ``q = -q_max`` the command is ``+q_max`` at once, so ``theta(t) = q_max t`` and,
    with ``x' = V_d``, ``z' = -V_d tan(theta)``; the loss is ``max_t (s V_d t - V_d
    (-ln cos(q_max t)) / q_max)``, reached where ``tan(q_max t) = s``."""
    V_d, q_max, s = 0.5, 0.5, 0.3
    kw = {"V_d": V_d, "fp": [V_d, 0.0, 0.0, 0.0], "q_max": q_max, "lam_q": 1.0e3,
          "theta_env": math.radians(80.0), "k_env": 1.0e3, "u_max": 10.0, "tau": 0.0}
    got = float(pullup_loss(0.0, slope=s, dt=2.0e-4, **kw)[0])
    t = math.atan(s) / q_max
    want = s * V_d * t + V_d * math.log(math.cos(q_max * t)) / q_max
    # the autopilot's 1 ms lag turns down 2 q_max / lambda_q = 1 mrad more: ~3e-4 m
    assert got == pytest.approx(want, abs=1.0e-3)
    assert got >= want


def test_loss_table_is_monotone_and_zero_when_climbing_away() -> None:
    cp = clearance_params(default_config(), 0.01)
    loss = np.asarray(cp["loss"])  # (slopes, pitches)
    assert np.all(np.isfinite(loss)) and np.all(loss >= 0.0)
    assert np.all(np.diff(loss, axis=1) <= 1e-9)  # nose up: less to lose
    assert np.all(np.diff(loss, axis=0) >= -1e-9)  # a steeper rise: more to lose
    th = cp["theta0"] + np.arange(loss.shape[1]) / cp["inv_dtheta"]
    # already climbing steeper than the steepest rise of the table: nothing to lose
    steep = th > math.atan(cp["slope0"] + (loss.shape[0] - 1) / cp["inv_dslope"]) + 0.2
    assert np.all(loss[:, steep] == 0.0)
    assert cp["band_m"] == pytest.approx(cp["loss_level_m"])
    assert cp["largest_step_m"] < default_config().mission.h_d - cp["clearance_m"]


def test_defaults_follow_their_rules() -> None:
    cfg = default_config()
    assert default_clearance(cfg) == pytest.approx(0.4 * cfg.mission.h_d)
    assert default_slope(cfg) == pytest.approx(math.tan(math.radians(cfg.limits.theta_max_deg)
                                                        / 2.0))


@pytest.mark.parametrize(("line", "field"), [
    ("clearance_m = 0.0", "safety.clearance_m"),
    ("clearance_m = 5.0", "safety.clearance_m"),     # = h_d
    ("clearance_m = -1.0", "safety.clearance_m"),
    ("slope_max = 0.0", "safety.slope_max"),
    ("slope_max = 1.0", "safety.slope_max"),         # = tan(45 deg)
    ("slope_max = 0.9", "safety.slope_max"),         # beyond what a pull-up outruns
    ("slope_max = \"steep\"", "safety.slope_max"),
    ("clearance_m = true", "safety.clearance_m"),
    ("latency_margin_s = -0.5", "safety.latency_margin_s"),
])
def test_bad_clearance_config_is_exit_2(line: str, field: str, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"[safety]\n{line}\n")
    code = main(["design", str(cfg), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert field in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_stated_clearance_and_slope_reach_the_design(tmp_path: Path) -> None:
    """``[safety] clearance_m`` and ``slope_max`` set in a file are read as numbers
    (their default is None: derived) and reach design.json."""
    cfg = tmp_path / "set.toml"
    cfg.write_text("[safety]\nclearance_m = 1.5\nslope_max = 0.3\n")
    assert main(["design", str(cfg), "--out", str(tmp_path / "o")]) == 0
    cl = json.loads((tmp_path / "o" / "design.json").read_text())["safety"]["clearance"]
    assert cl["clearance_m"] == 1.5 and cl["slope_max"] == 0.3


def test_design_json_states_the_guarantee(default_design: Design) -> None:
    cl = default_design.to_json()["safety"]["clearance"]
    assert cl["clearance_m"] == pytest.approx(2.0)
    assert cl["slope_max"] == pytest.approx(math.tan(math.radians(22.5)))
    assert cl["blind_zone"]["lookahead_m"] == pytest.approx(5.0 * math.tan(math.radians(5.0)))
    assert 0.0 < cl["largest_step_m"] < 3.0
    assert any("blind zone" in a for a in cl["assumptions"])


@needs_cc
@pytest.mark.parametrize("sensor", ["imagenex852", "ideal"])
def test_pull_up_over_a_ramp_at_the_slope_bound_keeps_clearance(
        default_design: Design, sensor: str) -> None:
    """A ramp rising at the slope bound (22.5 deg for the paper's 45-deg envelope) by
    20 m: the regulator alone would come within the clearance; the layer acts and the
    lowest altitude stays at least ``clearance_m``."""
    cfg = default_design.cfg
    o = SimOptions(t_final=300.0, sensor=sensor, log_dt=0.01)
    r = simulate(cfg, "family:ramps:slope_deg=22.5,height=20", "regulator", o,
                 design=default_design)
    flags = r.log["flags"].astype(int)
    assert np.any(flags & CLEARANCE)
    assert r.metrics["altitude_min"] >= 2.0


@needs_cc
@pytest.mark.parametrize("sensor", ["imagenex852", "ideal"])
def test_layer_is_silent_on_a_level_seabed_at_h_d(default_design: Design, sensor: str) -> None:
    cfg = default_design.cfg
    o = SimOptions(t_final=200.0, z0=48.0 - cfg.mission.h_d, sensor=sensor, log_dt=0.01)
    r = simulate(cfg, "family:flat", "regulator", o, design=default_design)
    # after the first period: at t = 0 the echo path's covariance is the prior's (8 m
    # std), so its floor and the barrier both ask for the full pull-up (the law's
    # command part reaches it through the capture governor's filter one period later)
    assert not np.any(r.log["flags"][1:].astype(int) & CLEARANCE)
    assert r.metrics["e_ss_inf"] < 0.01


def test_barrier_raises_q_ref_and_full_pull_up_at_the_clearance(default_design: Design) -> None:
    """Python reference, the barrier alone: level at h_d over a level seabed it leaves a
    diving q_ref alone; 1.5 m above the seabed (below clearance_m) it raises the same
    q_ref beyond q_max (the saturation then gives the full pull-up), with the flag."""
    ref = ReferenceController.from_design(default_design)
    ref.init(43.0, 5.0)
    h_d = default_design.cfg.mission.h_d
    q_max = default_design.cfg.limits.q_max
    zf = ref.eta1[0] - h_d + 5.0  # the seabed 5 m below (relative to z_ref)
    q, fl, _ = clearance(ref, -q_max, 0, zf, 0.5, 0.0, 1.0, False, math.nan)
    assert q == -q_max and not fl & CLEARANCE
    q, fl, _ = clearance(ref, -q_max, 0, zf - 3.5, 0.5, 0.0, 1.0, False, math.nan)
    assert fl & CLEARANCE and q > q_max


def test_barrier_counts_the_unseen_ground_behind_a_nose_down_beam(
        default_design: Design) -> None:
    """bf_step_range: nose down, the nearest ray answers ``alt tan(ang)`` behind the
    vehicle, and the ground from there may rise at ``slope_max`` unseen; the barrier's
    clearance is lower by exactly that (the same pitch with the beam turned forward,
    which the pull-up's loss does not see, is the reference); the same inequality solved
    for the pitch bounds the dive; none without a slope walk in the seabed model, where
    the harmonic predicts that ground."""
    ref = ReferenceController.from_design(default_design)
    assert ref.tracker and not ref.r_vertical
    ref.init_range(43.0, 5.0, 0.0)
    # the plane's slope known to be 0 (no variance), so that the rise ahead is the same
    # with and without the slope walk
    ns, m = ref.n_xi, ref.n_kf
    for i in range(m):
        ref.P[ns * m + i] = ref.P[i * m + ns] = 0.0
    h_d = default_design.cfg.mission.h_d
    alt = 6.0
    zf = ref.eta1[0] - h_d + alt
    pitch = -0.5

    def layer(mount: float, tracker: bool = True) -> tuple[float, int, float]:
        ref.r_mount, ref.tracker = mount, tracker
        return clearance(ref, -1e9, 0, zf, 0.5, math.sin(pitch), math.cos(pitch), True,
                         pitch)

    ang = -pitch - ref.r_half
    want = ref.clr_gain * ref.clr_slope * alt * math.tan(ang)
    assert layer(0.0)[0] - layer(1.0)[0] == pytest.approx(want, rel=1e-12)
    assert want > 0.5 * ref.clr_gain  # more than a metre of clearance at this pitch
    assert layer(0.0, tracker=False)[0] == layer(1.0)[0]
    # the same inequality as a pitch bound: the footprint at most (clr - clearance_m -
    # band) / slope_max behind, clr the barrier's clearance without the unseen ground
    clr = ref.clr_m + (ref.q_max - layer(1.0)[0]) / ref.clr_gain
    room = max(0.0, clr - ref.clr_m - ref.clr_band)
    bound = -ref.r_half - math.atan(room / (ref.clr_slope * alt))
    assert layer(0.0)[2] == pytest.approx(bound, abs=1e-12)
    assert alt * math.tan(-bound - ref.r_half) * ref.clr_slope == pytest.approx(room)
    assert layer(0.0, tracker=False)[2] < -ref.theta_est_max  # none


@needs_cc
def test_timing_pings_at_1_and_20_hz_keep_clearance(default_design: Design) -> None:
    """The correction follows the actual interval between samples: a design for 5 Hz
    flown with pings at 1 Hz and at 20 Hz over the ramp keeps the clearance."""
    from bottomfollow.designer.instruments import preset

    base = preset("imagenex852")
    for rate in (1.0, 20.0):
        s = dataclasses.replace(base, echo=dataclasses.replace(base.echo, rate_hz=rate))
        o = SimOptions(t_final=300.0, sensor=s, log_dt=0.1)
        r = simulate(default_design.cfg, "family:ramps:slope_deg=22.5,height=20", "regulator",
                     o, design=default_design)
        assert r.metrics["altitude_min"] >= 2.0, rate
