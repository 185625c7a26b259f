"""Real seabeds: the placed seabed observer, the observer output, and the
acceptance comparison of the regulator with the baselines on measured transects.

The oracle for ``gains.L2_poles`` is the eigenvalue placement itself; the
comparison runs are nominal (no noise), window [600, 1000] s, as Table 3.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from bottomfollow.designer.config import ConfigError, load_config
from bottomfollow.designer.design.gains import placed_L2
from bottomfollow.designer.model import build_model
from bottomfollow.designer.seabed import (
    bathymetry_dir,
    bering_transect,
    load_grid,
    monterey_flank_transect,
    random_transects,
)
from bottomfollow.designer.sim import SimOptions, make_controller, simulate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def placed(real_seabed_design):  # type: ignore[no-untyped-def]
    """``(cfg, design)`` of ``examples/real_seabed.toml`` (the session's design)."""
    return real_seabed_design.cfg, real_seabed_design


def test_l2_poles_are_placed(placed, default_design) -> None:  # type: ignore[no-untyped-def]
    cfg, d = placed
    m = build_model(cfg)
    eig = np.linalg.eigvals(m.S + np.outer(d.gains.L2[:, 1], m.F))
    np.testing.assert_allclose(np.sort(eig.real), np.sort(cfg.gains.L2_poles), atol=1e-8)
    np.testing.assert_allclose(eig.imag, 0.0, atol=1e-8)
    assert np.all(d.gains.L2[:, 0] == 0.0)  # block structure of eq. (11b)
    # the rest of the design is the paper's: same K, same table; L1 at half Table 2's
    # (the depth noise, the comment in real_seabed.toml)
    paper = default_design  # = examples/paper_real.toml (test_design_core)
    np.testing.assert_array_equal(d.gains.K, paper.gains.K)
    np.testing.assert_array_equal(d.gains.L1, 0.5 * np.asarray(paper.gains.L1))
    assert d.residuals["test"] <= 1e-6
    assert "pole placement" in d.to_json()["gains"]["source"]


def test_l2_poles_for_two_harmonics() -> None:
    cfg = load_config(EXAMPLES / "paper_real.toml")
    cfg2 = dataclasses.replace(cfg, exo=dataclasses.replace(cfg.exo, N=2))
    m = build_model(cfg2)
    poles = (-0.5, -0.6, -0.7, -0.8, -0.9)
    L2 = placed_L2(m, poles)
    eig = np.linalg.eigvals(m.S + np.outer(L2[:, 1], m.F))
    # the gain grows like (pole / Omega_1)^(2N): placement is good to 4e-4 to 1.2e-3
    # here, depending on the scipy/LAPACK build (1.2e-3 with scipy 1.17.1, numpy 2.4.6);
    # the design accepts up to PLACEMENT_RTOL (1e-2)
    np.testing.assert_allclose(np.sort(eig.real), np.sort(poles), rtol=2e-3)
    with pytest.raises(ConfigError, match="ill-conditioned"):
        placed_L2(m, (-5.0, -6.0, -7.0, -8.0, -9.0))


def test_l2_poles_bad_values_are_config_errors(tmp_path: Path) -> None:
    base = (EXAMPLES / "real_seabed.toml").read_text()
    for bad in ("[-1.0, -1.1]", "[-1.0, -1.1, 0.0]", "[-1.0, -1.0, -1.2]",
                '["a", -1.1, -1.2]'):
        path = tmp_path / "c.toml"
        path.write_text(base.replace("L2_poles = [-1.0, -1.1, -1.2]", f"L2_poles = {bad}"))
        with pytest.raises(ConfigError) as exc:
            load_config(path)
        assert "gains.L2_poles" in str(exc.value)


def test_seabed_estimate_c_equals_python(placed) -> None:  # type: ignore[no-untyped-def]
    """The observer output of Fig. 3 (``bf_seabed_estimate``) is logged, C == Python."""
    cfg, d = placed
    sb = monterey_flank_transect()
    opts = SimOptions(t_final=30.0, log_dt=0.1)
    rc = simulate(cfg, sb, "regulator", opts, design=d, backend="c")
    rp = simulate(cfg, sb, "regulator", opts, design=d, backend="python")
    np.testing.assert_array_equal(rc.log["z_s_est"], rp.log["z_s_est"])
    # the observer follows the seabed below the vehicle within a few cm
    err = rc.log["z_s_est"][100:] - rc.log["z_s"][100:]
    assert np.max(np.abs(err)) < 0.1


def _metrics(cfg, d, sb, ctrl, **kw):  # type: ignore[no-untyped-def]
    setup = make_controller(ctrl, cfg, d, need_c=True)
    r = simulate(cfg, sb, ctrl, SimOptions(t_final=1000.0, log_dt=None, **kw), design=d,
                 backend="c", setup=setup)
    assert r.metrics["converged"], (sb.name, ctrl)
    return r.metrics


def _e_inf(cfg, d, sb, ctrl, **kw):  # type: ignore[no-untyped-def]
    return _metrics(cfg, d, sb, ctrl, **kw)["e_ss_inf"]


@pytest.mark.parametrize("name", ["bering", "monterey_flank"])
def test_regulator_beats_simple_and_pid_on_real_transects(placed, name: str) -> None:  # type: ignore[no-untyped-def]
    """Issue acceptance: real transect, T_x = 100, regulator best on e_ss_inf."""
    cfg, d = placed
    assert cfg.exo.T_x == 100.0
    sb = bering_transect() if name == "bering" else monterey_flank_transect()
    e = {c: _e_inf(cfg, d, sb, c) for c in ("regulator", "simple", "pid")}
    print(name, e)
    assert e["regulator"] < e["simple"]
    assert e["regulator"] < e["pid"]


@pytest.mark.slow
def test_regulator_on_random_monterey_cuts(placed) -> None:  # type: ignore[no-untyped-def]
    """Not one chosen transect: 6 seeded random cuts, started 5 m above the target.

    Seed 5 is a tuning seed (``benchmarks.seeds``). What holds by construction is checked
    (every run converges, no contact, the pitch within the envelope); the win counts are
    measured, printed, and reported by ``benchmarks.sensor_table`` on the report seeds,
    not pinned here (issue 20, item 4).
    """
    cfg, d = placed
    grid = load_grid(bathymetry_dir() / "monterey_canyon_grid.npz")
    cuts = random_transects(grid, 6, 600.0, seed=5)
    assert len(cuts) == 6
    wins = {"simple": 0, "pid": 0}
    for sb in cuts:
        z0 = float(sb.depth_at(0.0)) - cfg.mission.h_d - 5.0
        m = {c: _metrics(cfg, d, sb, c, z0=z0) for c in ("regulator", "simple", "pid")}
        reg = m["regulator"]
        assert reg["altitude_min"] >= cfg.safety.floor_m, (sb.name, reg["altitude_min"])
        assert reg["theta_max_deg"] <= cfg.limits.theta_max_deg, (sb.name, reg["theta_max_deg"])
        for c in wins:
            wins[c] += reg["e_ss_inf"] < m[c]["e_ss_inf"]
    print("regulator below simple / pid on", wins, "of", len(cuts))


def test_random_transects_are_seeded_and_filtered() -> None:
    grid = load_grid(bathymetry_dir() / "monterey_canyon_grid.npz")
    a = random_transects(grid, 3, 400.0, seed=1, max_slope_deg=10.0)
    b = random_transects(grid, 3, 400.0, seed=1, max_slope_deg=10.0)
    assert [s.source for s in a] == [s.source for s in b]
    for sb in a:
        z = sb.depth[::10]
        assert np.degrees(np.arctan(np.max(np.abs(np.diff(z))) / 10.0)) <= 10.0 + 1e-9
        assert abs(sb.length - 399.0) <= 1.0
