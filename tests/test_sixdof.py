"""The 6-DOF plant (designer/sixdof.py) and its C twin in the simulation core."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from typing import Any

import numpy as np
import pytest
from conftest import HAVE_CC, needs_cc

from bottomfollow.designer import sim as S
from bottomfollow.designer.cli import sim as cli_sim
from bottomfollow.designer.config import ConfigError, default_config, load_config
from bottomfollow.designer.seabed import bering_transect
from bottomfollow.designer.sim import sixdof as X

CFG = default_config()
SIN_CFG = load_config("paper_sinusoid")
PAPER = X.SixDofParams.paper_assumptions()


def _rk4(p: np.ndarray, s: np.ndarray, ur: float, qr: float, h: float, n: int) -> np.ndarray:
    out = [s.copy()]
    for _ in range(n):
        k1 = X.rhs(p, s, ur, qr)
        k2 = X.rhs(p, s + 0.5 * h * k1, ur, qr)
        k3 = X.rhs(p, s + 0.5 * h * k2, ur, qr)
        k4 = X.rhs(p, s + h * k3, ur, qr)
        s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(s.copy())
    return np.array(out)


def test_defaults_are_fossens_remus100_numbers() -> None:
    """The numbers written in SixDofParams are Fossen's formulas evaluated."""
    ref = X.fossen_remus100_numbers()
    d = X.SixDofParams()
    for name in ("I_x", "I_y", "I_z", "Y_vdot", "K_pdot", "M_qdot", "N_rdot", "C_d_2d",
                 "thrust_max", "k_Q"):
        assert getattr(d, name) == pytest.approx(ref[name], rel=2e-5), name
    assert d.M_qdot == pytest.approx(-3.43, abs=0.005)  # design notes, item 13
    # Table 1 terms come from the vehicle: M33 = m - Z_wdot = m_w, M11 = m_u
    M = X.mass_matrix(d, CFG.vehicle)
    assert M[0, 0] == pytest.approx(CFG.vehicle.m_u) and M[2, 2] == pytest.approx(CFG.vehicle.m_w)
    assert M[0, 4] == pytest.approx(CFG.vehicle.mass * d.z_g)  # m z_g (CG below CO)


@needs_cc
def test_c_rhs_equals_python_rhs() -> None:
    lib = S.build_core(None)
    rng = np.random.default_rng(11)
    scale = np.array([50, 10, 40, 0.6, 1.0, 3.0, 1.0, 0.3, 0.4, 0.5, 0.5, 0.5, 0.25, 0.25, 30])
    for prm in (X.SixDofParams(), PAPER):
        p = X.pack(prm, CFG.vehicle, CFG.autopilot)
        for _ in range(100):
            s = rng.uniform(-1, 1, 15) * scale
            s[6] += 0.6
            d = rng.uniform(-0.05, 0.05, 3)
            ur, qr = rng.uniform(0, 1), rng.uniform(-0.5, 0.5)
            a = X.rhs(p, s, ur, qr, d)
            b = S.sixdof_rhs_c(lib, p, s, ur, qr, d)
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)


def test_pitch_pendulum_period() -> None:
    """At rest, neutrally buoyant, BG > 0: a pitched vehicle swings back with the
    period 2 pi sqrt((I_y + m z_g^2 - M_qdot) / (W BG)) (pitch damping made small)."""
    prm = dataclasses.replace(X.SixDofParams(), zeta_pitch=0.002)
    p = X.pack(prm, CFG.vehicle, CFG.autopilot)
    s0 = np.zeros(15)
    s0[4] = 0.05
    h = 0.01
    traj = _rk4(p, s0, 0.0, 0.0, h, 3000)
    th = traj[:, 4]
    cross = [i for i in range(1, len(th)) if th[i - 1] > 0 >= th[i]]
    t_cross = [(i - 1 + th[i - 1] / (th[i - 1] - th[i])) * h for i in cross]
    period = float(np.mean(np.diff(t_cross)))
    W = CFG.vehicle.mass * X.G_ACC
    m55 = prm.I_y + CFG.vehicle.mass * prm.z_g ** 2 - prm.M_qdot
    expect = 2 * math.pi * math.sqrt(m55 / (W * prm.z_g))
    assert period == pytest.approx(expect, rel=3e-3)
    assert abs(th[-1]) < 0.06 and np.max(np.abs(traj[:, 6])) < 1e-2


def test_level_flight_thrust_equals_drag() -> None:
    """Straight level flight at V_d: the surge loop's thrust balances the drag."""
    prm = X.SixDofParams()
    p = X.pack(prm, CFG.vehicle, CFG.autopilot)
    V = CFG.mission.V_d
    traj = _rk4(p, X.trim_state(p, 0.0, 30.0, 0.0, V, 0.0, 0.0), V, 0.0, 0.01, 500)
    s = traj[-1]
    b = prm.diam / 2
    S_ref = 0.7 * prm.length * prm.diam
    drag = (0.5 * prm.rho * S_ref * (prm.C_d * math.pi * b * b / S_ref) * V * V
            + X.mass_matrix(prm, CFG.vehicle)[0, 0] / prm.T_surge * math.exp(-3 * V) * V)
    # (the propeller's roll torque leaves a roll of 1e-4 deg: the trim is not exact)
    assert (1 - prm.t_prop) * s[14] == pytest.approx(drag, rel=1e-6)
    assert s[6] == pytest.approx(V, abs=1e-9) and abs(s[4]) < 1e-8 and abs(s[2] - 30) < 1e-6
    assert drag == pytest.approx(1.707, abs=0.001)  # N at 0.5 m/s


def test_heading_autopilot_and_roll() -> None:
    """Heading 0.2 rad and roll 0.1 rad off: the rudder brings psi back, BG rights the
    roll; the propeller torque leaves a roll below 0.05 deg."""
    p = X.pack(PAPER, CFG.vehicle, CFG.autopilot)
    s0 = X.trim_state(p, 0.0, 30.0, 0.0, 0.5, 0.0, 0.0)
    s0[5], s0[3] = 0.2, 0.1
    traj = _rk4(p, s0, 0.5, 0.0, 0.01, 2500)
    assert abs(traj[-1, 5]) < 2e-3 and np.max(np.abs(traj[:, 5])) <= 0.2 + 1e-9
    assert abs(math.degrees(traj[-1, 3])) < 0.05
    assert abs(traj[-1, 1]) < 1.0  # sway drift (m)


def test_python_backend_refuses_and_auto_picks_c() -> None:
    opts = S.SimOptions(t_final=5.0, plant="6dof")
    with pytest.raises(ConfigError, match="C back end only"):  # a usage error (exit 2)
        S.simulate(CFG, bering_transect(), "simple", opts, backend="python")
    if HAVE_CC:
        r = S.simulate(CFG, bering_transect(), "simple", opts, backend="auto")
        assert r.backend == "c" and r.plant == "sixdof" and r.to_json()["plant"] == "sixdof"
    assert S.Plant.parse("6dof") is S.Plant.SIXDOF
    with pytest.raises(ConfigError, match="plant"):
        S.Plant.parse("4dof")


# ------------------------------------------------------------ closed loop


@pytest.fixture(scope="module")
def setups(default_design: Any, sinusoid_design: Any) -> dict[str, Any]:
    return {"real": S.make_controller("regulator", CFG, default_design),
            "sin": S.make_controller("regulator", SIN_CFG, sinusoid_design)}


def _pair(cfg: Any, seabed: Any, setup: Any, prm: X.SixDofParams
          ) -> tuple[S.SimResult, S.SimResult]:
    vert = S.simulate(cfg, seabed, "regulator", S.SimOptions(log_dt=0.1), setup=setup)
    six = S.simulate(cfg, seabed, "regulator",
                     S.SimOptions(log_dt=0.1, plant="6dof", sixdof=prm), setup=setup)
    return vert, six


@pytest.mark.slow
@needs_cc
def test_bering_6dof_vs_vertical(setups: dict[str, Any]) -> None:
    """Bering transect, capture from 30 m: with the paper's inner-loop assumptions the
    6-DOF plant gives the vertical plant's e_ss_inf to 1 mm and max |dz| < 0.6 m
    (measured 0.0779 vs 0.0776 m; 0.35 m during the capture)."""
    vert, six = _pair(CFG, bering_transect(), setups["real"], PAPER)
    m6, mv = six.metrics, vert.metrics
    assert m6["converged"] and not m6["contact"] and mv["converged"]
    assert abs(m6["e_ss_inf"] - mv["e_ss_inf"]) < 1e-3
    dz = np.abs(six.log["z"] - vert.log["z"])
    assert float(dz.max()) < 0.6
    assert float(dz[six.log["t"] >= 600].max()) < 0.05
    assert m6["altitude_min"] > 4.5


@pytest.mark.slow
@needs_cc
def test_sinusoid_6dof_vs_vertical(setups: dict[str, Any]) -> None:
    """The paper's sinusoid (45 deg slopes): converges; e_ss_inf 0.105 against 0.029 m,
    max |dz| 0.51 m (pitch up to 64 deg, q_ref saturated)."""
    vert, six = _pair(SIN_CFG, "sinusoid", setups["sin"], PAPER)
    m6, mv = six.metrics, vert.metrics
    assert m6["converged"] and not m6["contact"]
    assert m6["e_ss_inf"] < 0.15 and mv["e_ss_inf"] < 0.05
    assert float(np.abs(six.log["z"] - vert.log["z"]).max()) < 0.7


@pytest.mark.slow
@needs_cc
def test_remus100_fins_cannot_hold_the_pitch(setups: dict[str, Any]) -> None:
    """With Fossen's REMUS 100 fins at 0.5 m/s the stern planes give at most
    x_s 0.5 rho U^2 A_s CL_s delta_max = 0.25 N m, which holds asin(0.25 / (W BG))
    ~ 2.4 deg of pitch (plus what w adds to the flow): the capture on the Bering
    transect never gets the pitch it needs and does not converge."""
    prm = X.SixDofParams()
    vert, six = _pair(CFG, bering_transect(), setups["real"], prm)
    fin_max = -prm.x_s * 0.5 * prm.rho * 0.25 * prm.A_s * prm.CL_s * math.radians(15)
    assert fin_max == pytest.approx(0.25, abs=0.01)
    theta_hold = math.degrees(math.asin(fin_max / (CFG.vehicle.mass * X.G_ACC * prm.z_g)))
    assert theta_hold == pytest.approx(2.4, abs=0.1)
    assert six.metrics["theta_max_deg"] < theta_hold + 0.5
    assert not six.metrics["converged"] and vert.metrics["converged"]


@needs_cc
def test_cli_plant_option(capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    cli_sim.register(sub)
    args = parser.parse_args(["simulate", "--seabed", "bering", "--controller", "simple",
                              "--plant", "6dof-paper", "--t-final", "20", "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["plant"] == "6dof-paper" and out["backend"] == "c"
    args = parser.parse_args(["montecarlo", "--seabed", "bering", "--controller", "simple",
                              "--plant", "6dof", "--t-final", "20", "--runs", "2",
                              "--workers", "1", "--json"])
    assert args.func(args) == 0
    assert json.loads(capsys.readouterr().out)["plant"] == "6dof"
