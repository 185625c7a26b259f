"""The harmonic bound of ``bf_step_range`` (``bf_spread``; docs/seabed-model.md).

A harmonic of at most the collocation box's half-width (``amp_max``) stays in the box
at every phase; an estimate beyond it is projected back onto it, keeping the seabed
depth below the vehicle and, where the bound allows, its slope. Oracles: the
projection's closed form on seeded random states (the amplitude, the depth and the
slope it keeps), and the C and the Python twin bit for bit on a sand-wave run where
the projection acts.
"""

from __future__ import annotations

import dataclasses
import math
import shlex

import numpy as np
import pytest
from conftest import needs_cc

from bottomfollow.designer.cli.sim import simulate_inputs
from bottomfollow.designer.config import default_config
from bottomfollow.designer.controller.params import controller_params
from bottomfollow.designer.controller.reference import ReferenceController
from bottomfollow.designer.design import run_design
from bottomfollow.designer.sim import simulate

#: 6.5 m sand waves of 1.46 m (slopes of 55 deg) under ``paper_sinusoid``'s one
#: harmonic over 100 m, whose prior is the box itself (a known harmonic: no reversion,
#: so no stationary variance below it), two pings a second with 1 s of latency, 30 %
#: dropouts and 3 % outliers (a campaign draw, ``python -m benchmarks.safety``, on the
#: paper's design): the harmonic estimate reaches the box's half-width and the bound
#: projects it back (a few hundred periods in 60 s). (``real_seabed`` flew this draw
#: before its prior became the seabed model's stationary variance, 0.8 m of std,
#: docs/seabed-model.md; it no longer reaches the box.)
SANDWAVES = ("paper_sinusoid --seabed family:sandwaves:depth=60,length=200,spacing=0.25,"
             "wavelength=6.49807,amplitude=1.45575,seed=255094 --sensor imagenex852 "
             "--t-final 60 --seed 603369328 --altitude0 7.11 --pitch0 -8.6 --ping-rate 2 "
             "--current -0.0434 --latency 1 --dropouts 0.3 --outliers 0.03 --outlier-size 10")


def _depth_slope(c: ReferenceController) -> tuple[float, float]:
    """Seabed depth (m) and slope (-) below the vehicle from ``eta2``."""
    e = c.eta2
    depth = e[0] + sum(e[1 + 2 * i] for i in range(len(c.Omega)))
    slope = sum(om * e[2 + 2 * i] for i, om in enumerate(c.Omega))
    return depth, slope


def test_projection_closed_form() -> None:
    """Seeded random exo-states: within the bound untouched; beyond it the amplitude is
    ``amp_max``, the depth below kept, the slope kept when ``|b| <= amp_max`` (else
    ``b = +/-amp_max`` and ``a = 0``)."""
    c = ReferenceController(controller_params(run_design(default_config())))
    am = c.amp_max
    assert am == pytest.approx(float(default_config().collocation.half_width))
    rng = np.random.default_rng(20261222)
    kinds = {"inside": 0, "slope kept": 0, "slope clipped": 0}
    for _ in range(300):
        c.corr_left = 0
        c.eta2 = [float(v) for v in rng.normal(0.0, 1.2 * am, c.n_xi)]
        before = list(c.eta2)
        depth0, slope0 = _depth_slope(c)
        c._spread()
        depth1, slope1 = _depth_slope(c)
        assert depth1 == pytest.approx(depth0, abs=1e-9)
        for i in range(len(c.Omega)):
            a0, b0 = before[1 + 2 * i], before[2 + 2 * i]
            a1, b1 = c.eta2[1 + 2 * i], c.eta2[2 + 2 * i]
            if math.hypot(a0, b0) <= am:
                assert (a1, b1) == (a0, b0)
                kinds["inside"] += 1
            elif abs(b0) <= am:
                assert math.hypot(a1, b1) == pytest.approx(am, rel=1e-12)
                assert b1 == b0 and a1 * a0 >= 0.0
                kinds["slope kept"] += 1
            else:
                assert (a1, b1) == (0.0, math.copysign(am, b0))
                kinds["slope clipped"] += 1
        if all(abs(before[2 + 2 * i]) <= am for i in range(len(c.Omega))):
            assert slope1 == pytest.approx(slope0, abs=1e-12)
    assert min(kinds.values()) > 10, kinds


@needs_cc
def test_projection_acts_and_c_equals_python(monkeypatch: pytest.MonkeyPatch) -> None:
    """The sand-wave run: the projection acts (counted in the Python twin) and the two
    back ends' logs agree bit for bit (double)."""
    cfg, sb, opts, _ = simulate_inputs(shlex.split(SANDWAVES), {})
    d = run_design(cfg)
    am = float(controller_params(d)["range"]["amp_max"])
    acted = []
    orig = ReferenceController._spread

    def counting(c: ReferenceController) -> None:
        orig(c)
        big = any(math.hypot(c.eta2[1 + 2 * i], c.eta2[2 + 2 * i]) >= am * (1 - 1e-12)
                  for i in range(len(c.Omega)))
        acted.append(big)

    monkeypatch.setattr(ReferenceController, "_spread", counting)
    o = dataclasses.replace(opts, log_dt=cfg.sampling.dt_control)
    py = simulate(cfg, sb, "regulator", o, design=d, backend="python")
    c = simulate(cfg, sb, "regulator", o, design=d, backend="c")
    assert sum(acted) > 0
    for col in ("theta", "q_ref", "z_s_est", "flags"):
        assert np.array_equal(c.log[col], py.log[col]), col
