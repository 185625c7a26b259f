"""Symbolic vertical-plane model and exo-system (paper, Section 2 and eq. 6-9).

Conventions (design notes, Conventions): NED vertical plane, ``z`` depth positive down,
``theta`` pitch positive nose up, ``w`` heave velocity positive down.
Plant state ``x_p = [z, w, theta]``; after eq. (7) the controller's depth
channel is ``z + h_d``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..config import Config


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


#: Parameters of the reduced plant :func:`fp_expression`, in this order:
#: ``V_d`` (m/s), ``c_w = Z_w / m_w`` (1/s), ``c_ww = Z_{w|w|} / m_w`` (1/m),
#: ``c_q = m_u / m_w`` (-).
FP_PARAMETERS = ("V_d", "c_w", "c_ww", "c_q")


def fp_parameters(cfg: Config) -> list[float]:
    """The values of :data:`FP_PARAMETERS` for ``cfg`` (Table 1, Table 2)."""
    v = cfg.vehicle
    return [float(cfg.mission.V_d), float(v.Z_w / v.m_w), float(v.Z_ww / v.m_w),
            float(v.m_u / v.m_w)]


def heave_rhs(w: ca.SX, u: ca.SX, q: ca.SX, p: ca.SX | ca.DM) -> ca.SX:
    """Heave acceleration of eq. (2b) with ``tau_e = 0`` (m/s^2).

    ``m_w w_dot = m_u u q + Z_w w + Z_{w|w|} w |w|`` (since
    ``d_w(w) = -Z_w - Z_{w|w|} |w|``), divided by ``m_w``: ``c_q u q + c_w w +
    c_ww w |w|`` with ``p`` as :data:`FP_PARAMETERS` (design notes, item 1: the
    ``q`` coefficient of eq. (10) is ``m_u / m_w``).
    """
    return p[3] * u * q + p[1] * w + p[2] * w * ca.fabs(w)


def full_expression(x: ca.SX, u: ca.SX, q: ca.SX, p: ca.SX | ca.DM) -> ca.SX:
    """``x_p' = [z', w', theta']`` of eqs. (1b), (2b), (1c) for any surge speed ``u`` (m/s)."""
    w, th = x[1], x[2]
    return ca.vertcat(-u * ca.sin(th) + w * ca.cos(th), heave_rhs(w, u, q, p), q)


def surge_reference(x: ca.SX, V_d: ca.SX | ca.DM | float) -> ca.SX:
    """``u_r = (V_d - w sin theta) / cos theta`` of eq. (4) (and (13) on the estimates), m/s."""
    w, th = x[1], x[2]
    return (V_d - w * ca.sin(th)) / ca.cos(th)


def fp_expression(x: ca.SX, q: ca.SX, p: ca.SX | ca.DM) -> ca.SX:
    """The reduced plant ``f_p(x_p, q)`` of eq. (7): eqs. (1b, 2b, 1c) with ``u = u_r`` of (4).

    This is the only definition of the design model: :func:`build_model` (the
    linearisation, the stability analysis) and the controller's vehicle
    observer (the generated C and its Python reference, both printed from
    :func:`fp_function`) use it.
    """
    return full_expression(x, surge_reference(x, p[0]), q, p)


def held_speed_plant(s: ca.SX, q_ref: ca.SX, p: ca.SX | ca.DM, lambda_u: float,
                     lambda_q: float) -> tuple[ca.SX, ca.SX]:
    """The simulator's plant (eqs. 1, 2b, 18) with the survey speed held exactly.

    The state is ``s = [z, w, theta, q]`` (m, m/s, rad, rad/s) and the input the
    pitch-rate reference ``q_ref`` of the first-order pitch autopilot (18b),
    ``q' = lambda_q (q_ref - q)``. The surge speed is ``u = u_r`` of eq. (4) at all
    times, so the horizontal speed ``u cos theta + w sin theta`` (1a) is ``V_d``
    exactly and ``x = x_0 + V_d t``; :func:`fp_expression` gives ``[z', w', theta']``.
    The surge autopilot (18a) ``u' = lambda_u (u_ref - u)`` then needs the reference
    ``u_ref = u_r + u_r' / lambda_u``, returned for its limit ``|u_ref| <= u_max``.
    Used by the trajectory optimisation of :mod:`bottomfollow.designer.bound`.

    Returns
    -------
    s_dot : casadi.SX
        ``[z', w', theta', q']``.
    u_ref : casadi.SX
        The surge-speed reference that holds ``u = u_r`` (m/s).
    """
    xp, q = s[:3], s[3]
    s_dot = ca.vertcat(fp_expression(xp, q, p), lambda_q * (q_ref - q))
    u_r = surge_reference(xp, p[0])
    return s_dot, u_r + ca.jtimes(u_r, s, s_dot) / lambda_u


def fp_function() -> ca.Function:
    """``(x_p, q, p) -> (f_p, d f_p / d x_p)``, symbolic in the parameters ``p``.

    ``p`` is :data:`FP_PARAMETERS`; the Jacobian is CasADi's exact one (3 x 3).
    The code generator prints it as C (``bf_fp_jac``) and as Python, after CasADi's
    common-subexpression elimination.
    """
    x = ca.SX.sym("x", 3)
    q = ca.SX.sym("q")
    p = ca.SX.sym("p", len(FP_PARAMETERS))
    f = fp_expression(x, q, p)
    # common subexpressions (sin, cos, 1/cos) computed once in the printed code
    outs = ca.cse([f, ca.jacobian(f, x)])
    return ca.Function("bf_fp_jac", [x, q, p], outs, ["x", "q", "p"], ["f", "jac"])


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
    pv = ca.DM(fp_parameters(cfg))
    x = ca.SX.sym("x_p", 3)
    u = ca.SX.sym("u")
    q = ca.SX.sym("q")
    f_full = ca.Function("f_full", [x, u, q], [full_expression(x, u, q, pv)],
                         ["x_p", "u", "q"], ["x_p_dot"])
    u_r = ca.Function("u_r", [x], [surge_reference(x, V_d)], ["x_p"], ["u_r"])
    fp = fp_expression(x, q, pv)
    f_p = ca.Function("f_p", [x, q], [fp], ["x_p", "q"], ["x_p_dot"])
    jac = ca.Function("jac_fp", [x, q], [ca.jacobian(fp, x), ca.jacobian(fp, q)])
    A_p, B_p = (np.array(m) for m in jac(np.zeros(3), 0.0))
    S, F, omega = exo_matrices(cfg.exo.N, cfg.exo.T_x, V_d)
    C_m = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    F_m = np.vstack([np.zeros(S.shape[0]), F])
    return Model(f_full, f_p, u_r, A_p, B_p.reshape(3, 1), S, F, C_m, F_m, V_d, omega)
