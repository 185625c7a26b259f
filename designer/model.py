"""Symbolic vertical-plane model and exo-system (paper, Section 2 and eq. 6-9).

Conventions (NOTES.md): NED vertical plane, ``z`` depth positive down,
``theta`` pitch positive nose up, ``w`` heave velocity positive down.
Plant state ``x_p = [z, w, theta]``; after eq. (7) the controller's depth
channel is ``z + h_d``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from designer.config import Config


@dataclass(frozen=True)
class Model:
    """CasADi functions and linearisations of the design model.

    Attributes
    ----------
    f_full : casadi.Function
        ``(x_p, u, q) -> x_p_dot`` of eqs. (1b, 1c, 2b): any surge speed ``u``.
    f_p : casadi.Function
        ``(x_p, q) -> x_p_dot``: the reduced plant of eq. (7), ``u = u_r`` of (4).
    u_r : casadi.Function
        ``x_p -> u_r`` of eq. (4)/(13) (m/s).
    A_p, B_p : ndarray
        Exact Jacobians of ``f_p`` at the origin (3x3, 3x1).
    S : ndarray
        Exo-system matrix of eq. (6), ``(2N+1) x (2N+1)``.
    F : ndarray
        Exo output row ``[1 1 0 1 0 ...]`` (eq. 6), so ``y_s = F xi``.
    C_m, F_m : ndarray
        Measurement matrices of eq. (9).
    """

    f_full: ca.Function
    f_p: ca.Function
    u_r: ca.Function
    A_p: np.ndarray
    B_p: np.ndarray
    S: np.ndarray
    F: np.ndarray
    C_m: np.ndarray
    F_m: np.ndarray
    V_d: float
    omega: np.ndarray

    @property
    def n_xi(self) -> int:
        """Exo-system dimension ``2N + 1``."""
        return int(self.S.shape[0])


def heave_rhs(cfg: Config, w: ca.SX, u: ca.SX, q: ca.SX) -> ca.SX:
    """Heave acceleration of eq. (2b) with ``tau_e = 0`` (m/s^2).

    ``m_w w_dot = m_u u q + Z_w w + Z_{w|w|} w |w|`` (since
    ``d_w(w) = -Z_w - Z_{w|w|} |w|``). NOTES erratum 1: the ``q`` coefficient
    of eq. (10) is ``m_u / m_w``.
    """
    v = cfg.vehicle
    return (v.m_u * u * q + v.Z_w * w + v.Z_ww * w * ca.fabs(w)) / v.m_w


def exo_matrices(N: int, T_x: float, V_d: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exo-system of eq. (6).

    Returns
    -------
    S : ndarray, shape (2N+1, 2N+1)
        ``V_d diag(0, [[0, W_1], [-W_1, 0]], ...)`` with ``W_i = 2 pi i / T_x`` (rad/m).
    F : ndarray, shape (2N+1,)
        Output row ``[1, 1, 0, 1, 0, ...]``.
    omega : ndarray, shape (N,)
        Temporal frequencies ``V_d W_i`` (rad/s).
    """
    n = 2 * N + 1
    S = np.zeros((n, n))
    F = np.zeros(n)
    F[0] = 1.0
    omega = np.array([V_d * 2.0 * np.pi * i / T_x for i in range(1, N + 1)])
    for i in range(N):
        a, b = 1 + 2 * i, 2 + 2 * i
        S[a, b] = omega[i]
        S[b, a] = -omega[i]
        F[a] = 1.0
    return S, F, omega


def build_model(cfg: Config) -> Model:
    """Build the symbolic model of eqs. (1), (2), (4), (7) and its linearisation."""
    V_d = cfg.mission.V_d
    x = ca.SX.sym("x_p", 3)
    u = ca.SX.sym("u")
    q = ca.SX.sym("q")
    w, th = x[1], x[2]
    # eq. (1b), (2b), (1c)
    zdot_full = -u * ca.sin(th) + w * ca.cos(th)
    f_full = ca.Function(
        "f_full", [x, u, q], [ca.vertcat(zdot_full, heave_rhs(cfg, w, u, q), q)],
        ["x_p", "u", "q"], ["x_p_dot"],
    )
    # eq. (4): surge reference giving x_dot = V_d
    u_r_expr = (V_d - w * ca.sin(th)) / ca.cos(th)
    u_r = ca.Function("u_r", [x], [u_r_expr], ["x_p"], ["u_r"])
    # eq. (7): f_p = f_full with u = u_r
    fp_expr = f_full(x, u_r_expr, q)
    f_p = ca.Function("f_p", [x, q], [fp_expr], ["x_p", "q"], ["x_p_dot"])
    jac = ca.Function("jac_fp", [x, q], [ca.jacobian(fp_expr, x), ca.jacobian(fp_expr, q)])
    A_p, B_p = (np.array(m) for m in jac(np.zeros(3), 0.0))
    S, F, omega = exo_matrices(cfg.exo.N, cfg.exo.T_x, V_d)
    C_m = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    F_m = np.vstack([np.zeros(S.shape[0]), F])
    return Model(f_full, f_p, u_r, A_p, B_p.reshape(3, 1), S, F, C_m, F_m, V_d, omega)
