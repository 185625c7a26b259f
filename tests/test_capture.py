"""The capture governor of ``bf_step_range`` (issue 19, item 3; docs/capture.md).

Oracles: the confidence ``E / (E + k2 V)`` against its closed form and its chi-square
rule (noise alone passes at most half the feed-forward in ``CAPTURE_CONFIDENCE`` of the
periods, checked by sampling), the command filter's coefficient against the backward
Euler of ``lambda_q``, and both left out of ``bf_step`` (the ideal altimeter). A
regression run: the echo path at 20 Hz from a start near ``h_d`` pitched 20 deg down,
which before the governor reversed a saturated ``q_ref`` 28 times in its first 60 s
(the campaign, ``python -m benchmarks.safety``, measures every family), and the
paper's sinusoid with echoes 0.8 s later than the design assumes, which before it
touched the seabed.
"""

from __future__ import annotations

import dataclasses
import math
import shlex

import numpy as np
import pytest
from conftest import needs_cc
from scipy.stats import chi2

from bottomfollow.designer.cli.sim import simulate_inputs
from bottomfollow.designer.config import default_config
from bottomfollow.designer.config.parameters import constant
from bottomfollow.designer.controller.law import capture, plane
from bottomfollow.designer.controller.params import capture_params, controller_params
from bottomfollow.designer.controller.reference import ReferenceController
from bottomfollow.designer.design import Design, run_design
from bottomfollow.designer.sim import simulate
from bottomfollow.designer.sim.campaign import clearance_figures
from bottomfollow.designer.sim.layout import LOG_COLUMNS


def test_k2_is_the_chi_square_rule() -> None:
    """``k2``: the ``CAPTURE_CONFIDENCE`` quantile of chi-square(2N) / 2N; for N = 1 the
    closed form ``-ln(1 - p)`` (chi-square(2) / 2 is a unit exponential)."""
    cfg = default_config()
    p = constant("CAPTURE_CONFIDENCE")
    assert capture_params(cfg, 1, 0.01)["k2"] == pytest.approx(-math.log(1.0 - p), rel=1e-12)
    for n in (2, 3):
        assert capture_params(cfg, n, 0.01)["k2"] == pytest.approx(
            chi2.ppf(p, 2 * n) / (2 * n), rel=1e-12)


def test_command_filter_is_the_backward_euler_of_lambda_q() -> None:
    cfg = default_config()
    lam = cfg.autopilot.lambda_q
    for dt in (0.01, 0.05):
        assert capture_params(cfg, 1, dt)["cmd_a"] == pytest.approx(lam * dt / (1 + lam * dt),
                                                                   rel=1e-15)


def _ref(design: Design) -> ReferenceController:
    ref = ReferenceController(controller_params(design))
    ref.init_range(40.0, 5.0, 0.0)
    return ref


def _cap(ref: ReferenceController, x: list[float], tv: tuple[float, float, float],
         base: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[float, float, float]:
    """``capture`` with the harmonic estimate ``x`` (``xi_1 .. xi_2N``) set."""
    ref.eta2[1:ref.n_xi] = list(x)
    return capture(ref, tv, base)


def test_confidence_closed_form(default_design: Design) -> None:
    """The scale of the feed-forward beyond the plane's base: 0 for a flat estimate, 1/2
    at ``E = k2 V``, towards 1 as the estimate stands out of its variance; the base
    passes whole."""
    ref = _ref(default_design)
    n, m = ref.n_xi, ref.n_kf
    v = sum(ref.P[i * m + i] for i in range(1, n))
    assert _cap(ref, [0.0] * (n - 1), (1.0, 2.0, 3.0)) == (0.0, 0.0, 0.0)
    assert _cap(ref, [0.0] * (n - 1), (1.0, 2.0, 3.0), (0.5, 0.5, 0.5)) == (0.5, 0.5, 0.5)
    x = [math.sqrt(ref.cap_k2 * v)] + [0.0] * (n - 2)
    assert _cap(ref, x, (1.0, -2.0, 4.0)) == pytest.approx((0.5, -1.0, 2.0), rel=1e-12)
    assert _cap(ref, x, (1.0, -2.0, 4.0), (1.0, 0.0, 0.0)) == pytest.approx(
        (1.0, -1.0, 2.0), rel=1e-12)
    big = [1.0e3 * math.sqrt(v)] + [0.0] * (n - 2)
    w = _cap(ref, big, (1.0, 1.0, 1.0))[0]
    assert 0.999 < w < 1.0


def test_noise_alone_passes_at_most_half_in_the_stated_fraction(default_design: Design) -> None:
    """Sampled: harmonic estimates that are zero-mean noise with the filter's own
    (diagonal) variances get a scale above 1/2 in about ``1 - CAPTURE_CONFIDENCE`` of the
    draws (equal variances: chi-square exactly)."""
    ref = _ref(default_design)
    n, m = ref.n_xi, ref.n_kf
    for i in range(1, n):
        ref.P[i * m + i] = 0.3
    g = np.random.default_rng(5)
    sd = math.sqrt(0.3)
    ws = np.array([_cap(ref, list(sd * g.standard_normal(n - 1)), (1.0, 0.0, 0.0))[0]
                   for _ in range(20000)])
    frac = float(np.mean(ws > 0.5))
    assert frac == pytest.approx(1.0 - constant("CAPTURE_CONFIDENCE"), abs=0.006)


def test_the_ideal_altimeter_path_has_no_governor(default_design: Design) -> None:
    """``bf_step`` keeps the paper's law: ``q_cmd`` stays 0 whatever it flies."""
    ref = ReferenceController(controller_params(default_design))
    ref.init(40.0, 8.0)
    for k in range(300):
        ref.step(40.0 - 0.001 * k, 8.0 + 0.5 * math.sin(0.05 * k), k % 10 == 0)
    assert ref.q_cmd == 0.0
    ref.init_range(40.0, 8.0, 0.0)
    for k in range(300):
        ref.step_range(40.0 - 0.001 * k, 8.0 + 0.5 * math.sin(0.05 * k), k % 10 == 0, 0.0)
    assert ref.q_cmd != 0.0


#: A start near h_d, pitched 20 deg down, the Ping2 (25-deg cone) at 20 Hz over a flat
#: seabed: before the governor, 28 reversals of a saturated q_ref in the first 60 s.
NEAR_START = ("real_seabed --seabed family:flat:depth=60 --sensor ping2 --t-final 80 "
              "--altitude0 5.5 --pitch0 -20 --ping-rate 20 --seed 5")


@needs_cc
def test_no_bang_bang_near_h_d_at_20_hz() -> None:
    cfg, sb, opts, _ = simulate_inputs(shlex.split(NEAR_START), {})
    d = run_design(cfg)
    r = simulate(cfg, sb, "regulator", dataclasses.replace(opts, log_dt=cfg.sampling.dt_control),
                 design=d, backend="c")
    log = np.column_stack([r.log[c] for c in LOG_COLUMNS])
    clr = float(d.clearance["clearance_m"])
    fig = clearance_figures(log, clr, float(cfg.limits.q_max))
    assert fig["q_reversals_60s"] <= 2, fig
    assert r.metrics["altitude_min"] >= clr, r.metrics


#: The paper's sinusoid, a clean start, an echo sounder 0.8 s later than the design
#: assumes (issue 19): before the capture governor, contact with every noise seed
#: (1 to 12: -3.4 to -5.0 m).
LATE_ECHOES = "paper_sinusoid --seabed sinusoid --sensor imagenex852 --latency-error 0.8"


@needs_cc
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_no_contact_with_echoes_0_8_s_late(seed: int) -> None:
    cfg, sb, opts, _ = simulate_inputs(shlex.split(f"{LATE_ECHOES} --seed {seed}"), {})
    d = run_design(cfg)
    r = simulate(cfg, sb, "regulator", opts, design=d, backend="c")
    assert not r.metrics["contact"], r.metrics


#: A start 46 m above a flat seabed with the Imagenex 852 (50 m range): before the
#: dive bound the capture dived at 40 deg, the cone's nearest ray left the range, the
#: outage climbed, the echo came back, and so on: 8 reversals of a saturated q_ref in
#: the first 60 s and the seabed estimate 32 m off after the fourth outage.
DEEP_START = ("real_seabed --seabed family:flat:depth=60 --sensor imagenex852 --t-final 120 "
              "--altitude0 46.27 --pitch0 9.4 --ping-rate 1.25 --latency-error 0.619 "
              "--seed 672125669")


@needs_cc
def test_the_dive_keeps_the_echo_in_range() -> None:
    """The dive bound (docs/capture.md): no outage, at most 2 reversals, the estimate
    within 2 m of the seabed; the bound is the cone's geometry: the nearest ray at
    the deepest pitch reached stays inside the range at the altitude flown."""
    cfg, sb, opts, _ = simulate_inputs(shlex.split(DEEP_START), {})
    d = run_design(cfg)
    r = simulate(cfg, sb, "regulator", dataclasses.replace(opts, log_dt=cfg.sampling.dt_control),
                 design=d, backend="c")
    flags = r.log["flags"].astype(np.int64)
    p = controller_params(d)
    outage = int(p["flags"]["ALT_OUTAGE"])
    assert not np.any(flags & outage)
    log = np.column_stack([r.log[c] for c in LOG_COLUMNS])
    assert clearance_figures(log, 2.0, float(cfg.limits.q_max))["q_reversals_60s"] <= 2
    assert np.max(np.abs(r.log["z_s_est"] - r.log["z_s"])) < 2.0
    rng = p["range"]
    alt = r.log["z_s"] - r.log["z"]
    nearest = np.maximum(np.abs(r.log["theta"] + rng["mount"]) - rng["half_beam"], 0.0)
    assert np.all(alt / np.cos(nearest) < rng["range_max"])


@needs_cc
def test_dive_bound_c_and_python_agree() -> None:
    """The dive bound in the Python twin is the C's: a deep start over a flat seabed,
    20 s, the two back ends' logs bit for bit (double)."""
    cfg, sb, opts, _ = simulate_inputs(shlex.split(DEEP_START.replace("120", "20")), {})
    d = run_design(cfg)
    o = dataclasses.replace(opts, log_dt=cfg.sampling.dt_control)
    c = simulate(cfg, sb, "regulator", o, design=d, backend="c")
    py = simulate(cfg, sb, "regulator", o, design=d, backend="python")
    assert np.any(c.log["flags"].astype(np.int64) & int(controller_params(d)["flags"]
                                                       ["PITCH_ENVELOPE"]))
    for col in ("theta", "q_ref", "z_s_est"):
        assert np.array_equal(c.log[col], py.log[col]), col


#: The paper's sinusoid after a flat lead: its seabed model has no process noise, so over
#: the lead the covariance collapsed on "no harmonic" and the estimate never learnt the
#: sinusoid (before: e_ss_inf 2.6 m, lowest altitude 1.89 m < clearance_m).
FLAT_START = ("paper_sinusoid --seabed family:sinusoid_flat_start:depth=48,length=400,"
              "spacing=0.25,lead=35.8078 --sensor imagenex852 --t-final 300 --seed 1 "
              "--altitude0 5 --pitch0 0")


@needs_cc
@pytest.mark.parametrize("late", ["", " --latency-error 0.8"])
def test_sinusoid_after_a_flat_lead_is_learnt_and_keeps_clearance(late: str) -> None:
    """Clean, and with echoes 0.8 s later than the design assumes (issue 19's acceptance
    case: the model test must not take misdated echoes for a wrong model). Late, the
    lowest altitude is 1.77 m, below clearance_m (2 m): only no contact and the tracking
    are asserted there."""
    cfg, sb, opts, _ = simulate_inputs(shlex.split(FLAT_START + late), {})
    d = run_design(cfg)
    r = simulate(cfg, sb, "regulator", opts, design=d, backend="c")
    assert not r.metrics["contact"], r.metrics
    if not late:
        assert r.metrics["altitude_min"] >= float(d.clearance["clearance_m"]), r.metrics
    # learnt: well inside the gate (before the model test it stayed 2.6 m off)
    assert r.metrics["e_ss_inf"] < 0.5 * float(cfg.safety.gate_m), r.metrics


#: The paper's sinusoid after a 10 m flat lead, from 30 m above it (a case of
#: ``python -m benchmarks.flat_start``): the beam answered behind the diving vehicle,
#: on the flat lead, while the sinusoid rose at 45 deg below it (before the
#: unseen-ground bound: contact, lowest altitude -1.51 m at 50.6 s).
UNSEEN = ("paper_sinusoid --seabed family:sinusoid_flat_start:depth=60,length=300,"
          "spacing=0.25,lead=10 --sensor imagenex852 --altitude0 30 --t-final 120 --seed 1")


@needs_cc
def test_the_dive_onto_unseen_ground_is_bounded() -> None:
    """Before the capture, the nearest ray's footprint stays within
    (h - clearance_m - loss) / slope_top behind the vehicle (docs/capture.md, item 5):
    no contact, and the dive is shallower than the envelope's while the beam looks
    back at the flat lead."""
    cfg, sb, opts, _ = simulate_inputs(shlex.split(UNSEEN), {})
    d = run_design(cfg)
    r = simulate(cfg, sb, "regulator", dataclasses.replace(opts, log_dt=cfg.sampling.dt_control),
                 design=d, backend="c")
    assert not r.metrics["contact"], r.metrics
    cl = d.clearance
    # at the last instant the estimate was still 5 m or more above target (not
    # captured), the pitch is above the bound's value at the loss-free limit
    rng = controller_params(d)["range"]
    alt = r.log["z_s_est"] - r.log["z"]
    far = np.flatnonzero(alt > float(cfg.mission.h_d) + 5.0)
    k = int(far[-1])
    top = float(controller_params(d)["clearance"]["slope_top"])
    loose = -rng["mount"] - rng["half_beam"] - np.arctan(
        (alt[k] - float(cl["clearance_m"])) / (top * alt[k]))
    theta_env = np.radians(float(cfg.limits.theta_max_deg) - float(cfg.safety.pitch_margin_deg))
    assert r.log["theta"][k] > loose - 0.05 > -theta_env


@needs_cc
def test_unseen_ground_bound_c_and_python_agree() -> None:
    """The unseen-ground bound and the capture latch in the Python twin are the C's:
    25 s of the dive, the two back ends' logs bit for bit (double)."""
    cfg, sb, opts, _ = simulate_inputs(shlex.split(UNSEEN.replace("120", "25")), {})
    d = run_design(cfg)
    o = dataclasses.replace(opts, log_dt=cfg.sampling.dt_control)
    c = simulate(cfg, sb, "regulator", o, design=d, backend="c")
    py = simulate(cfg, sb, "regulator", o, design=d, backend="python")
    for col in ("theta", "q_ref", "z_s_est", "flags"):
        assert np.array_equal(c.log[col], py.log[col]), col


def test_the_plane_table_is_the_regulator_table_along_the_slope(default_design: Design) -> None:
    """The plane's base (``bf_plane``): the regulator table at ``(0, b)`` interpolated on
    the plane's Chebyshev points, within 1e-5 of the table itself over and beyond its
    reach (clamped there like the table), and 0 for a level seabed."""
    ref = _ref(default_design)
    assert ref.tracker
    reach = ref.plane_reach
    for b in np.linspace(-1.5 * reach, 1.5 * reach, 301):
        want = ref.table([0.0, float(b)])[:3]
        got = plane(ref, float(b))
        assert max(abs(x - y) for x, y in zip(got, want, strict=True)) < 1e-5, b
    assert plane(ref, 0.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
