"""Design core: oracles for the model, gains, regulator equations and stability."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from bottomfollow.designer import regulator
from bottomfollow.designer.config import (
    CollocationMethod,
    Config,
    Exo,
    GainMode,
    default_config,
    load_config,
)
from bottomfollow.designer.design import run_design
from bottomfollow.designer.design.gains import design_gains
from bottomfollow.designer.design.stability import closed_loop, critical_bandwidth
from bottomfollow.designer.model import build_model

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _coll(cfg: Config, **kw: object) -> Config:
    return dataclasses.replace(cfg, collocation=dataclasses.replace(cfg.collocation, **kw))


# ------------------------------------------------------------------ oracles


def test_eigenvalue_oracles(default_design) -> None:  # type: ignore[no-untyped-def]
    """design notes, item 2: Table 2 gains with Table 1 give these spectra."""
    eK = np.sort_complex(np.linalg.eigvals(default_design.gains.A_K))
    oK = np.sort_complex(np.array([-13.551, -0.1989 + 0.1827j, -0.1989 - 0.1827j]))
    np.testing.assert_allclose(eK, oK, atol=1e-3)
    eL = np.sort_complex(np.linalg.eigvals(default_design.gains.A_L))
    oL = np.sort_complex(np.array([-2.0282 + 0.5568j, -2.0282 - 0.5568j, -1.7819, -0.03192,
                                   -0.00903 + 0.01183j, -0.00903 - 0.01183j]))
    np.testing.assert_allclose(eL, oL, atol=1e-3)


def test_model_linearisation_closed_form() -> None:
    """A_p, B_p of eq. (7) at the origin, by hand: CasADi's Jacobians agree."""
    cfg = default_config()
    m = build_model(cfg)
    v = cfg.vehicle
    A = np.array([[0, 1, -cfg.mission.V_d], [0, v.Z_w / v.m_w, 0], [0, 0, 0]])
    B = np.array([[0], [v.m_u / v.m_w * cfg.mission.V_d], [1]])
    np.testing.assert_allclose(m.A_p, A, atol=1e-15)
    np.testing.assert_allclose(m.B_p, B, atol=1e-15)


@pytest.mark.parametrize("which", ["default_design", "sinusoid_design"])
def test_example_residuals(which: str, request: pytest.FixtureRequest) -> None:
    """Acceptance: collocation residual <= 1e-10, off-grid (1000 seeded) <= 1e-6, for
    ``paper_real`` (= the default configuration, next test) and ``paper_sinusoid``."""
    d = request.getfixturevalue(which)
    assert d.residuals["n_test"] >= 1000
    assert d.residuals["collocation"] <= 1e-10
    assert d.residuals["test"] <= 1e-6


def test_default_config_equals_paper_real_example() -> None:
    a = default_config().to_dict()
    b = load_config(EXAMPLES / "paper_real.toml").to_dict()
    a.pop("name")
    b.pop("name")
    assert a == b


def test_residual_falls_with_grid() -> None:
    """Off-grid residual decreases as the grid grows (orbit: spectral; tensor: algebraic)."""
    base = load_config(EXAMPLES / "paper_real.toml")
    orbit = [run_design(_coll(base, n_points=m)).residuals["test"] for m in (12, 16, 20, 24)]
    assert all(b < a for a, b in zip(orbit, orbit[1:], strict=False)), orbit
    assert orbit[-1] < orbit[0] / 100
    cheb = [
        run_design(_coll(base, method=CollocationMethod.CHEBYSHEV, n_points=n)).residuals["test"]
        for n in (9, 13, 17)
    ]
    assert all(b < a for a, b in zip(cheb, cheb[1:], strict=False)), cheb


def _sylvester_regulator(cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    """Linear regulator equations on the oscillating coordinates, by scipy's
    Sylvester solver.

    ``Pi S - A Pi = B Gamma`` is a Sylvester equation for a given ``Gamma``
    (``A_p`` and ``S_osc`` share no eigenvalue); ``Pi`` is linear in
    ``Gamma``, so ``C Pi(Gamma) = F`` is a square linear system for ``Gamma``.
    Independent of ``regulator.linear_regulator`` (one Kronecker solve).
    """
    m = build_model(cfg)
    S = m.S[1:, 1:]
    n = S.shape[0]

    def pi_of(gamma: np.ndarray) -> np.ndarray:
        # solve_sylvester solves A X + X B = Q; here (-A) Pi + Pi S = B Gamma
        return scipy.linalg.solve_sylvester(-m.A_p, S, m.B_p @ gamma.reshape(1, n))

    M = np.array([pi_of(e)[0] for e in np.eye(n)]).T
    G = np.linalg.solve(M, m.F[1:])
    return pi_of(G), G.reshape(1, n)


@pytest.mark.parametrize("method", [CollocationMethod.ORBIT, CollocationMethod.CHEBYSHEV])
def test_linear_limit_matches_sylvester(method: CollocationMethod) -> None:
    """Z_ww = 0 and a small box: the Jacobian of the collocated mappings at 0
    equals the linear regulator solution to 1e-8."""
    cfg = default_config()
    cfg = dataclasses.replace(cfg, vehicle=dataclasses.replace(cfg.vehicle, Z_ww=0.0),
                              exo=dataclasses.replace(cfg.exo, amplitude=0.2))
    cfg = _coll(cfg, method=method, half_width=0.2, n_points=13 if method.value == "chebyshev"
                else 20, n_radial=12)
    m = build_model(cfg)
    table = regulator.solve(cfg, m)
    Pi, Gam = _sylvester_regulator(cfg)
    h = 1e-6  # centred difference: truncation ~h^2, far below 1e-8
    jac = np.zeros((3, 2))
    for j in range(2):
        e = np.zeros((1, 2))
        e[0, j] = h
        jac[:, j] = ((table.evaluate(e)[0] - table.evaluate(-e)[0]) / (2 * h)).ravel()
    lin = np.vstack([Pi[1:], Gam])
    assert np.max(np.abs(jac - lin)) <= 1e-8 * np.max(np.abs(lin))
    # and the project's own linear solver agrees with the Sylvester route
    Pi2, Gam2 = regulator.linear_regulator(m)
    np.testing.assert_allclose(Pi2[:, 1:], Pi, atol=1e-12)
    np.testing.assert_allclose(Gam2[:, 1:], Gam, atol=1e-12)


def test_mappings_are_odd(default_design) -> None:  # type: ignore[no-untyped-def]
    """pi(-xi) = -pi(xi): the symmetry the orbit method relies on holds for the table."""
    rng = np.random.default_rng(5)
    x = rng.uniform(-10, 10, size=(200, 2))
    a, _ = default_design.table.evaluate(x)
    b, _ = default_design.table.evaluate(-x)
    np.testing.assert_allclose(a, -b, atol=1e-12)


def test_flow_derivative_matches_finite_difference(default_design) -> None:  # type: ignore[no-untyped-def]
    """The left side of eq. (10) from the interpolant equals a centred difference
    along the exact exo-system flow exp(S t)."""
    t = default_design.table
    S = default_design.model.S[1:, 1:]
    rng = np.random.default_rng(2)
    x = rng.uniform(-7, 7, size=(50, 2))
    h = 1e-4
    ep, em = scipy.linalg.expm(S * h), scipy.linalg.expm(-S * h)
    fd = (t.evaluate(x @ ep.T)[0] - t.evaluate(x @ em.T)[0]) / (2 * h)
    np.testing.assert_allclose(t.evaluate(x)[1], fd, atol=1e-6)


# -------------------------------------------------------- N and the solvers


@pytest.mark.parametrize("N", [1, pytest.param(2, marks=pytest.mark.slow),
                               pytest.param(3, marks=pytest.mark.slow)])
def test_harmonics_design(N: int, request: pytest.FixtureRequest) -> None:
    """N = 1, 2, 3 design successfully (LQR gains; tensor Chebyshev for N >= 2).
    N = 2 is the session's ``n2`` design (about 15 s); N = 3 takes about 16 s (README, N = 3)."""
    cfg = default_config()
    cfg = dataclasses.replace(cfg, exo=Exo(N=N, T_x=100.0, amplitude=8.0),
                              gains=dataclasses.replace(cfg.gains, mode=GainMode.LQR))
    if N == 2:
        d = request.getfixturevalue("n2")
        assert d.cfg == dataclasses.replace(cfg, name=d.cfg.name)  # the same design
    else:
        d = run_design(cfg)
    assert d.table.method is (CollocationMethod.ORBIT if N == 1 else CollocationMethod.CHEBYSHEV)
    assert d.residuals["collocation"] <= 1e-10
    assert np.isfinite(d.residuals["test"])
    assert np.max(np.linalg.eigvals(d.gains.A_K).real) < 0
    assert np.max(np.linalg.eigvals(d.gains.A_L).real) < 0
    j = d.to_json()
    assert len(j["gains"]["L2"]) == 2 * N + 1


def test_paper_basis_is_available_and_worse(default_design) -> None:  # type: ignore[no-untyped-def]
    """Eq. (15) basis: solvable, interpolates at its points, but far less accurate."""
    cfg = _coll(default_config(), method=CollocationMethod.PAPER, n_points=25)
    d = run_design(cfg)
    assert d.residuals["collocation"] <= 1e-10
    good = default_design.residuals["test"]
    assert d.residuals["test"] > 100 * good


# ------------------------------------------------------- gains, stability


def test_lqr_gains_hurwitz_and_stability_positive() -> None:
    cfg = dataclasses.replace(default_config(),
                              gains=dataclasses.replace(default_config().gains, mode=GainMode.LQR))
    d = run_design(cfg)
    assert np.max(np.linalg.eigvals(d.gains.A_K).real) < 0
    assert np.max(np.linalg.eigvals(d.gains.A_L).real) < 0
    s = d.stability
    for v in (s.lambda_star_integral, s.lambda_star_bound, s.lambda_critical):
        assert np.isfinite(v) and v > 0
    # eq. (22) for this A11: the integral form is at most the bound only when
    # A11 is normal; both are reported, the integral is the exact eq. (26).
    assert s.lambda_star_integral > 0


def _numeric_closed_loop(cfg: Config, K: np.ndarray, L1: np.ndarray, L2: np.ndarray,
                         lam: float) -> np.ndarray:
    """Jacobian at 0 of the closed loop written in numpy (no CasADi), xi = 0,
    state (x_p, eta1, eta2, u~, q~), by centred differences."""
    m = build_model(cfg)
    v = cfg.vehicle
    V_d = cfg.mission.V_d
    Pi, Gam = regulator.linear_regulator(m)
    n = m.n_xi

    def fp(x: np.ndarray, u: float, q: float) -> np.ndarray:
        z, w, th = x
        return np.array([-u * np.sin(th) + w * np.cos(th),
                         (v.m_u * u * q + v.Z_w * w + v.Z_ww * w * abs(w)) / v.m_w, q])

    def ur(e1: np.ndarray) -> float:
        return float((V_d - e1[1] * np.sin(e1[2])) / np.cos(e1[2]))

    def qr(e1: np.ndarray, e2: np.ndarray) -> float:
        return float(Gam[0] @ e2 + K @ (e1 - Pi @ e2))

    def observers(xp: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
        nu = np.array([xp[0] - e1[0], -(m.F @ e2)])
        q = qr(e1, e2)
        d1 = fp(e1, ur(e1), q) - L1 @ nu
        d2 = m.S @ e2 - L2 @ nu
        return np.concatenate([d1, d2])

    def rhs(X: np.ndarray) -> np.ndarray:
        xp, e1, e2 = X[:3], X[3:6], X[6:6 + n]
        ut, qt = X[6 + n], X[7 + n]
        de = observers(xp, e1, e2)
        # d/dt u_r and q_r along the observer flow, by directional differences
        hh = 1e-7
        eta = X[3:6 + n]
        def ur_eta(y: np.ndarray) -> float:
            return ur(y[:3])
        def qr_eta(y: np.ndarray) -> float:
            return qr(y[:3], y[3:])
        dur = (ur_eta(eta + hh * de) - ur_eta(eta - hh * de)) / (2 * hh)
        dqr = (qr_eta(eta + hh * de) - qr_eta(eta - hh * de)) / (2 * hh)
        dxp = fp(xp, ur(e1) + ut, qr(e1, e2) + qt)
        return np.concatenate([dxp, de, [-lam * ut - dur, -lam * qt - dqr]])

    N = 8 + n
    J = np.zeros((N, N))
    h = 1e-6
    for i in range(N):
        e = np.zeros(N)
        e[i] = h
        J[:, i] = (rhs(e) - rhs(-e)) / (2 * h)
    return J


def test_lambda_critical_against_direct_eigenvalues(default_design) -> None:  # type: ignore[no-untyped-def]
    """lambda_critical: the full loop, linearised independently in numpy, is
    Hurwitz just above it and not just below."""
    d = default_design
    lc = d.stability.lambda_critical
    g = d.gains
    above = _numeric_closed_loop(d.cfg, g.K, g.L1, g.L2, lc * 1.02)
    below = _numeric_closed_loop(d.cfg, g.K, g.L1, g.L2, lc * 0.98)
    assert np.max(np.linalg.eigvals(above).real) < 0
    assert np.max(np.linalg.eigvals(below).real) > 0
    # the CasADi linearisation has the same spectrum (to the accuracy of the
    # nested finite differences: a nearly double pair moves like sqrt(error))
    cl = closed_loop(d.cfg, d.model, g)
    n = cl["n1"] + cl["n2"]
    A = (cl["A0"] + lc * 1.02 * (cl["dA_du"] + cl["dA_dq"]))[:n, :n]
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)),
                               np.sort_complex(np.linalg.eigvals(above)), atol=1e-4)
    assert critical_bandwidth(cl) == pytest.approx(lc, rel=1e-9)


def test_regulator_blocks_structure(default_design) -> None:  # type: ignore[no-untyped-def]
    """With exact Pi the x~1 dynamics do not see xi (regulator equations), and
    A22 = -diag(lambda_u, lambda_q) (eq. 20)."""
    b = default_design.stability.blocks
    assert np.max(np.abs(b["A1xi"])) < 1e-12
    ap = default_design.cfg.autopilot
    np.testing.assert_allclose(b["A22"], -np.diag([ap.lambda_u, ap.lambda_q]), atol=1e-12)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(b["A11"])),
                               np.sort_complex(np.concatenate([
                                   np.linalg.eigvals(default_design.gains.A_K),
                                   np.linalg.eigvals(default_design.gains.A_L)])), atol=1e-9)


def test_given_gain_not_hurwitz_is_config_error() -> None:
    from bottomfollow.designer.config import ConfigError

    cfg = dataclasses.replace(default_config(),
                              gains=dataclasses.replace(default_config().gains, K=(1.0, 1.0, 1.0)))
    with pytest.raises(ConfigError, match="gains.K"):
        design_gains(cfg, build_model(cfg))


def test_ipopt_fallback_when_newton_fails() -> None:
    """Newton held to 2 iterations cannot reach 1e-10 on atan(x) = 0.5 from 10
    (plain Newton diverges there); the IPOPT fallback solves it and says so."""
    import casadi as ca

    x = ca.SX.sym("x")
    p = ca.SX.sym("p")
    stats: dict[str, object] = {}
    solver = regulator.NewtonSolver(x, p, ca.atan(x) - p, 1e-10, stats, max_iter=2)
    sol = solver(np.array([10.0]), np.array([0.5]))
    assert abs(sol[0] - np.tan(0.5)) < 1e-8
    assert stats["solver"] == "ipopt"


@pytest.mark.slow
def test_continuation_converges_on_fine_sinusoid_grid() -> None:
    """design notes, item 6: Newton from zero fails for the sinusoid at 21 points per
    axis; the amplitude continuation converges there."""
    cfg = load_config(EXAMPLES / "paper_sinusoid.toml")
    cfg = _coll(cfg, method=CollocationMethod.CHEBYSHEV, n_points=21)
    d = run_design(cfg)
    assert d.residuals["collocation"] <= 1e-10
    assert d.table.info["continuation_steps"] >= 2
