"""Safety and robustness: capture, pitch envelope, steep terrain, altimeter faults,
hostile inputs (fuzz under ASan/UBSan).

The safety layer (``designer.reference`` module docstring, ``[safety]`` in
the configuration) keeps the regulator intact near the target: the depth
error fed to ``K`` is bounded (a glide at a bounded pitch far from the
target), the pitch envelope acts on the estimate with a margin, the measured
altitude sets a floor, off the table the simpler law on the measured seabed
takes over, and the altimeter has an innovation gate and an outage mode.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bottomfollow.designer.config import default_config
from bottomfollow.designer.controller.flags import FLAGS
from bottomfollow.designer.controller.params import controller_params
from bottomfollow.designer.controller.reference import ReferenceController
from bottomfollow.designer.seabed import bering_transect, monterey_canyon_transect
from bottomfollow.designer.sim import Scenario, SimOptions, monte_carlo, simulate

ROOT = Path(__file__).resolve().parents[1]
FUZZ = ROOT / "tests" / "fuzz"
ENVELOPE_DEG = default_config().limits.theta_max_deg


@pytest.fixture(scope="module")
def paper(default_design):  # type: ignore[no-untyped-def]
    """The session's default design (tests/conftest.py)."""
    return default_design


@pytest.mark.parametrize("altitude", [1.0, 1.5, 15.0, 35.0, 50.0])
def test_capture_generated_c(paper, altitude: float) -> None:  # type: ignore[no-untyped-def]
    """Generated C in the loop, Bering transect (51-53 m deep): from any start
    altitude the vehicle converges to h_d, pitch within 45 deg, altitude >= 0.5 m."""
    sb = bering_transect()
    z0 = float(sb.depth_at(0.0)) - altitude
    r = simulate(paper.cfg, sb, "regulator", SimOptions(t_final=800.0, z0=z0), design=paper,
                 backend="c")
    m = r.metrics
    assert m["converged"], m
    assert m["theta_max_deg"] <= ENVELOPE_DEG, m
    assert m["altitude_min"] >= 0.5, m
    assert m["e_ss_inf"] <= 0.2, m


@pytest.mark.slow
@pytest.mark.parametrize("altitude", [1.0, 15.0, 50.0])
def test_capture_python_reference(paper, altitude: float) -> None:  # type: ignore[no-untyped-def]
    """The Python reference controller in the (Python) loop: the capture phase
    (first 150 s) keeps the envelope and the altitude, and gets within 1 m."""
    sb = bering_transect()
    z0 = float(sb.depth_at(0.0)) - altitude
    r = simulate(paper.cfg, sb, "regulator", SimOptions(t_final=150.0, t_ss=140.0, z0=z0),
                 design=paper, backend="python")
    m = r.metrics
    assert m["theta_max_deg"] <= ENVELOPE_DEG, m
    assert m["altitude_min"] >= 0.5, m
    assert m["e_ss_inf"] <= 1.0, m


@pytest.mark.slow  # 60,000 steps of the Python reference (600 s of a wrong seabed)
def test_capture_from_a_bad_observer_state(paper) -> None:  # type: ignore[no-untyped-def]
    """Any initial observer state the API allows: bf_init from a wrong altitude
    (seabed 40 m off) still captures without breaking the envelope."""
    params = controller_params(paper)
    ctl = ReferenceController(params)
    ctl.init(20.0, 45.0)  # believes the seabed is at 65 m; it is at 25 m
    flags = 0
    # the controller alone, fed a vehicle that stays at 20 m over a 25 m seabed,
    # for 600 s (the seabed observer's slowest time constant is about 110 s):
    for _ in range(60_000):
        u, q, f = ctl.step(20.0, 5.0, True)
        flags |= f
        assert abs(q) <= params["q_max"] and abs(u) <= params["u_max"]
    # the gate accepts the persistent 40 m step after gate_max_reject samples
    assert flags & FLAGS["ALT_OUTLIER"]
    seabed_estimate = float(np.dot(paper.model.F, ctl.eta2_abs))
    assert abs(seabed_estimate - 25.0) < 0.1


def test_steep_canyon_no_contact(paper, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    """Monterey canyon transect (walls of 46 deg, steeper than the 45 deg
    envelope): no contact, pitch within the envelope; minimum altitude reported."""
    sb = monterey_canyon_transect()
    T = 0.98 * sb.length / paper.cfg.mission.V_d
    r = simulate(paper.cfg, sb, "regulator", SimOptions(t_final=T), design=paper, backend="c")
    m = r.metrics
    with capsys.disabled():
        print(f"\nMonterey canyon: altitude_min = {m['altitude_min']:.2f} m, "
              f"theta_max = {m['theta_max_deg']:.1f} deg, e_ss_inf = {m['e_ss_inf']:.2f} m")
    assert m["altitude_min"] > 0.5, m
    assert m["theta_max_deg"] <= ENVELOPE_DEG, m


@pytest.mark.slow
def test_monte_carlo_with_faults(paper) -> None:  # type: ignore[no-untyped-def]
    """+/-20 % vehicle parameters, 5 % dropouts, 1 % outliers of up to 10 m,
    noise: every run converges and none touches the seabed (20 runs here; the
    closing note gives 100)."""
    scn = Scenario(noise_depth=0.05, noise_altitude=0.1, dropout_prob=0.05, outlier_prob=0.01,
                   outlier_size=10.0, b_u=0.01, b_q=0.01, current_amp=0.02)
    mc = monte_carlo(paper.cfg, bering_transect(), runs=20, seed=7,
                     options=SimOptions(t_final=800.0, scenario=scn), design=paper,
                     progress=False)
    j = mc.to_json()
    assert j["converged_fraction"] == 1.0, j
    assert j["altitude_min"] > 0.5, j


def test_near_seabed_accuracy_kept(sinusoid_design) -> None:  # type: ignore[no-untyped-def]
    """The safety additions cost nothing near the seabed: the sinusoid still
    meets the paper's e_ss_inf = 0.08 m."""
    cfg = sinusoid_design.cfg
    r = simulate(cfg, "sinusoid", "regulator", SimOptions(t_final=1000.0),
                 design=sinusoid_design, backend="c")
    assert r.metrics["e_ss_inf"] <= 0.08, r.metrics


def test_outage_climbs_then_holds_depth(paper) -> None:  # type: ignore[no-untyped-def]
    """A long altimeter outage: after safety.outage_s the controller flags
    ALT_OUTAGE and targets a depth outage_climb_m shallower, then holds it."""
    ctl = ReferenceController(controller_params(paper))
    ctl.init(40.0, 5.0)
    for _ in range(100):
        ctl.step(40.0, 5.0, True)
    flags = []
    for _ in range(2000):
        _, _, f = ctl.step(40.0, float("nan"), True)
        flags.append(f)
    assert not flags[100] & FLAGS["ALT_OUTAGE"]
    assert flags[-1] & FLAGS["ALT_OUTAGE"]
    assert ctl.outage_active == 1
    climb = paper.cfg.safety.outage_climb_m
    assert ctl.z_hold + ctl.z_ref - paper.cfg.mission.h_d == pytest.approx(40.0 - climb, abs=0.5)
    # the altimeter returns: normal mode again, observers re-seeded
    _, _, f = ctl.step(40.0, 5.0, True)
    assert ctl.outage_active == 0 and not f & FLAGS["ALT_OUTAGE"]
    assert ctl.eta2_abs[0] == pytest.approx(45.0)


def test_outliers_are_gated(paper) -> None:  # type: ignore[no-untyped-def]
    """A single +10 m outlier is rejected (flagged) and does not move the held seabed."""
    ctl = ReferenceController(controller_params(paper))
    ctl.init(40.0, 5.0)
    for _ in range(50):
        ctl.step(40.0, 5.0, True)
    hold = ctl.z_s_hold
    _, _, f = ctl.step(40.0, 15.0, True)
    assert f & FLAGS["ALT_OUTLIER"]
    assert ctl.z_s_hold == hold


# ------------------------------------------------------------------- fuzz


def _cc() -> str | None:
    return shutil.which("clang") or shutil.which("gcc")


@pytest.mark.slow  # 10^6 steps per precision under ASan + UBSan
@pytest.mark.skipif(_cc() is None, reason="no C compiler")
def test_fuzz_generated_under_sanitizers() -> None:
    """10^6 seeded hostile steps per precision under ASan + UBSan (CI mode;
    the long mode is ``python tests/fuzz/run_fuzz.py --steps 100000000``)."""
    r = subprocess.run([sys.executable, str(FUZZ / "run_fuzz.py"), "--steps", "1000000"],
                       capture_output=True, text=True, check=False, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.count("all outputs finite and within limits") == 2, r.stdout


@pytest.mark.skipif(_cc() is None, reason="no C compiler")
def test_fuzz_driver_catches_a_bad_controller(tmp_path: Path) -> None:
    """Negative control: a controller that returns NaN makes the driver fail."""
    shutil.copy(ROOT / "generated" / "bf_controller.h", tmp_path / "bf_controller.h")
    shutil.copy(ROOT / "tests" / "csrc" / "nan_controller.c", tmp_path / "bf_controller.c")
    r = subprocess.run([sys.executable, str(FUZZ / "run_fuzz.py"), "--steps", "1000",
                        "--src", str(tmp_path)], capture_output=True, text=True, check=False)
    assert r.returncode != 0
    assert "bad output" in r.stdout


def test_state_stays_finite_on_hostile_sequence(paper) -> None:  # type: ignore[no-untyped-def]
    """Python reference: NaN/Inf/huge inputs never make the state non-finite."""
    rng = np.random.default_rng(3)
    ctl = ReferenceController(controller_params(paper))
    ctl.init(float("nan"), float("inf"))
    bad = [float("nan"), float("inf"), -float("inf"), 1e30, -1e30, 5e-324, 0.0, -1.0]
    for _ in range(3000):
        d = bad[rng.integers(len(bad))] if rng.random() < 0.3 else 30 + rng.normal()
        a = bad[rng.integers(len(bad))] if rng.random() < 0.3 else 5 + rng.normal()
        u, q, _ = ctl.step(d, a, bool(rng.random() < 0.5))
        assert np.isfinite(u) and np.isfinite(q)
        assert np.all(np.isfinite(ctl.state))
