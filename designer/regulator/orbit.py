"""The ORBIT method (``N = 1``): eq. (10) as one periodic problem per circle.

The exo-system flow of eq. (6) is a rotation, so eq. (10) decouples into one
periodic problem per circle ``|xi_osc| = r``, collocated with Chebyshev-Lobatto
points on each half-period (split at the zeros of ``pi_w``, design notes, item
14); the circles are Chebyshev points in ``r``. Its interpolant is
:func:`.table.orbit_coordinates` and the table's ``evaluate``.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from ..config import CollocationMethod, Config
from ..model import Model
from . import cheb
from .solver import NewtonSolver, RegulatorError, linear_regulator
from .table import RegulatorTable


def _orbit_circle_equations(cfg: Config, omega: float, s: np.ndarray) -> tuple[Any, ...]:
    """Collocation equations of one half-circle, as CasADi expressions.

    On the circle ``xi_osc = r (sin(phi), cos(phi))`` the flow is
    ``phi_dot = omega``, so ``(d/dxi) pi S xi = omega d pi / d phi``: eq. (10)
    becomes a periodic problem in ``phi``. The mappings are odd
    (``pi(-xi) = -pi(xi)``), so one half-period ``phi in [phi1, phi1 + pi]``
    with anti-periodic ends suffices. ``phi1`` is an unknown fixed by
    ``pi_w(phi1) = 0``: the half-period starts at a zero of ``pi_w``, so the
    kink of ``w|w|`` lies on the element ends and the solution is smooth
    inside (design notes, item 14). Eq. (10a) and (10c) hold at every node; (10b) at
    the interior nodes; the ends carry the anti-periodic conditions on
    ``pi_theta`` and ``alpha_q`` (continuity of the second-order zero dynamics).
    """
    v = cfg.vehicle
    V_d = cfg.mission.V_d
    M1 = len(s)
    D = cheb.diff_matrix(s, cheb.lobatto_weights(M1))
    W = ca.SX.sym("w", M1)
    T = ca.SX.sym("th", M1)
    A = ca.SX.sym("al", M1)
    phi1 = ca.SX.sym("phi1")
    r = ca.SX.sym("r")
    phi = phi1 + ca.DM(s)
    DW = ca.mtimes(ca.DM(D), W)
    DT = ca.mtimes(ca.DM(D), T)
    e_a = omega * r * ca.cos(phi) - (-V_d * ca.tan(T) + W / ca.cos(T))
    rhs_b = (v.Z_w / v.m_w * W + v.Z_ww / v.m_w * W * ca.fabs(W)
             + v.m_u / v.m_w * (V_d / ca.cos(T) - W * ca.tan(T)) * A)
    e_b = omega * DW - rhs_b
    e_c = omega * DT - A
    g = ca.vertcat(e_a, e_c, e_b[1:-1], T[-1] + T[0], A[-1] + A[0], W[0])
    x = ca.vertcat(W, T, A, phi1)
    return x, r, g


def solve_orbit(cfg: Config, model: Model) -> RegulatorTable:
    """ORBIT collocation for ``N = 1`` (see :class:`CollocationMethod`).

    Circles are first-kind Chebyshev points in ``r`` on ``[0, R]`` with
    ``R = sqrt(2) hw`` (the disc covers the box); they are solved from the
    smallest outwards, each warm-started from the previous one (continuation
    in amplitude), the first from the linear regulator solution.
    """
    t0 = time.perf_counter()
    hw = cfg.half_width
    R = float(np.sqrt(2.0) * hw)
    M1 = cfg.n_points
    n_r = cfg.collocation.n_radial
    omega = float(model.omega[0])
    s = cheb.lobatto(M1, 0.0, np.pi)
    r_nodes = cheb.gauss(n_r, 0.0, R)
    x, r, g = _orbit_circle_equations(cfg, omega, s)
    stats: dict[str, Any] = {"continuation_steps": n_r}
    newton = NewtonSolver(x, r, g, cfg.collocation.tol, stats)
    Pi, Gam = linear_regulator(model)
    # Linear solution on the circle: pi = r (P1 sin(phi) + P2 cos(phi)).
    pw1, pw2 = Pi[1, 1], Pi[1, 2]
    phi1_lin = float(-np.arctan2(pw2, pw1))  # pi_w = r rho sin(phi + beta), rising zero
    W = np.zeros((n_r, M1))
    T = np.zeros((n_r, M1))
    A = np.zeros((n_r, M1))
    phis = np.zeros(n_r)
    x0 = None
    prev_r = None
    for k, rk in enumerate(r_nodes):
        if x0 is None:
            ph = phi1_lin + s
            lin = [rk * (Pi[i, 1] * np.sin(ph) + Pi[i, 2] * np.cos(ph)) for i in (1, 2)]
            al = rk * (Gam[0, 1] * np.sin(ph) + Gam[0, 2] * np.cos(ph))
            x0 = np.concatenate([lin[0], lin[1], al, [phi1_lin]])
        else:
            scale = rk / prev_r
            x0 = np.concatenate([x0[:-1] * scale, x0[-1:]])
        sol = newton(x0, np.array([rk]))
        W[k], T[k], A[k], phis[k] = sol[:M1], sol[M1:2 * M1], sol[2 * M1:3 * M1], sol[-1]
        inner = W[k][1:-1]
        if np.any(inner <= 0.0):
            raise RegulatorError(
                f"orbit collocation: pi_w changes sign inside a half-period at r = {rk:.3g} m "
                "(more than two kinks per circle); use collocation.method = 'chebyshev'"
            )
        if np.max(np.abs(T[k])) >= 0.5 * np.pi - 1e-3:
            raise RegulatorError(
                f"orbit collocation: pitch reaches 90 deg at r = {rk:.3g} m; reduce the box"
            )
        x0, prev_r = sol, rk
    stats["time_s"] = time.perf_counter() - t0
    data = {
        "n_points": n_r * M1,
        "radius": R,
        "r_nodes": r_nodes,
        "r_weights": cheb.gauss_weights(n_r),
        "s_nodes": s,
        "s_weights": cheb.lobatto_weights(M1),
        "phi1": phis,
        "values": np.stack([W, T, A], axis=0),  # (3, n_r, M1)
        # Interpolated quantity: pi / r, so that pi(0) = 0 exactly and the
        # mappings are linear at the origin (pi = r g(r, s), g smooth).
        "values_over_r": np.stack([W, T, A], axis=0) / r_nodes[None, :, None],
    }
    return RegulatorTable(CollocationMethod.ORBIT, 1, hw, model.omega, data, stats)
