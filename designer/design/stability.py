"""Stability analysis of Section 4: the linearised closed loop (19) and ``lambda*``.

design notes, item 8: the blocks of eq. (20) are not transcribed. The closed loop is
written from first principles (plant (1)-(2) with ``u = u_r + u~``,
``q = q_r + q~``; observers (11a, b) with noisy measurements ``y_m + b_y``;
first-order autopilots (18); exo-system (6)), linearised with CasADi's exact
Jacobians, and transformed to the error coordinates of the proof of
Theorem 1, ``x~1 = [x_p - pi(xi), eta1 - x_p, eta2 - xi]``,
``x~2 = [u~, q~]``. The blocks ``A_11 .. B_2`` are read off the result.
The mappings enter through their linearisation at 0, ``Pi``, ``Gamma`` of
the linear regulator equations (exact to first order).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg

from .. import cache as disk_cache
from ..config import Config
from ..model import Model
from ..regulator import linear_regulator
from .gains import GainSet
from .roots import bisect


@dataclass(frozen=True)
class Stability:
    """Results of the stability analysis (all rates in 1/s).

    Attributes
    ----------
    blocks : dict of ndarray
        ``A11, A12, A21, A22, A1xi, A2xi, B1, B2`` of eq. (19).
    H_u, H_q : ndarray
        Hessians of ``u_r`` w.r.t. ``eta1`` and of ``q_r`` w.r.t. ``eta2`` at 0.
    lambda_star_integral : float
        ``||A12|| ||A21|| int_0^inf ||exp(A11 t)|| dt`` (eq. 26).
    lambda_star_bound : float
        ``||A12|| ||A21|| / min |eig(A11)|`` (eq. 26 with eq. 22).
    lambda_critical : float
        Smallest ``lambda_u = lambda_q`` above which the full linearised loop
        (19a, b) is Hurwitz.
    steady_state : dict
        Eq. (21) bounds for the configured bandwidths and disturbance sizes.
    """

    blocks: dict[str, np.ndarray]
    H_u: np.ndarray
    H_q: np.ndarray
    lambda_star_integral: float
    lambda_star_bound: float
    lambda_critical: float
    steady_state: dict[str, float]

    def summary(self) -> dict[str, Any]:
        """Plain data for ``design.json``."""
        return {
            "lambda_star_bound": self.lambda_star_bound,
            "lambda_star_integral": self.lambda_star_integral,
            "lambda_critical": self.lambda_critical,
            "steady_state": self.steady_state,
            "H_u": self.H_u.tolist(),
            "H_q": self.H_q.tolist(),
            "eig_A11": [[float(e.real), float(e.imag)]
                        for e in np.linalg.eigvals(self.blocks["A11"])],
        }


def closed_loop(cfg: Config, model: Model, gains: GainSet) -> dict[str, Any]:
    """Linearise the closed loop at the origin.

    Returns
    -------
    dict
        ``A`` (state matrix in the error coordinates, order ``[x~1, x~2, xi]``),
        ``B`` (columns ``[b_y (2), b_u, b_q]``), the block sizes, and the
        CasADi expressions of ``u_r`` and ``q_r`` used for the Hessians.
    """
    n = model.n_xi
    Pi, Gam = linear_regulator(model)
    lam = ca.SX.sym("lam", 2)
    xp = ca.SX.sym("xp", 3)
    e1 = ca.SX.sym("eta1", 3)
    e2 = ca.SX.sym("eta2", n)
    ut = ca.SX.sym("u_t")
    qt = ca.SX.sym("q_t")
    xi = ca.SX.sym("xi", n)
    by = ca.SX.sym("b_y", 2)
    bu = ca.SX.sym("b_u")
    bq = ca.SX.sym("b_q")
    K = ca.DM(gains.K.reshape(1, 3))
    u_r = model.u_r(e1)  # eq. (13)
    q_r = ca.mtimes(ca.DM(Gam), e2) + ca.mtimes(K, e1 - ca.mtimes(ca.DM(Pi), e2))  # eq. (11c)
    F = ca.DM(model.F.reshape(1, n))
    nu = ca.vertcat(xp[0] + by[0] - e1[0], ca.mtimes(F, xi) + by[1] - ca.mtimes(F, e2))
    d_xp = model.f_full(xp, u_r + ut, q_r + qt)
    d_e1 = model.f_p(e1, q_r) - ca.mtimes(ca.DM(gains.L1), nu)  # eq. (11a)
    d_e2 = ca.mtimes(ca.DM(model.S), e2) - ca.mtimes(ca.DM(gains.L2), nu)  # eq. (11b)
    eta = ca.vertcat(e1, e2)
    d_eta = ca.vertcat(d_e1, d_e2)
    d_ur = ca.mtimes(ca.jacobian(u_r, eta), d_eta)
    d_qr = ca.mtimes(ca.jacobian(q_r, eta), d_eta)
    d_ut = -lam[0] * ut - d_ur + bu  # eq. (18a)
    d_qt = -lam[1] * qt - d_qr + bq  # eq. (18b)
    d_xi = ca.mtimes(ca.DM(model.S), xi)
    X = ca.vertcat(xp, e1, e2, ut, qt, xi)
    dX = ca.vertcat(d_xp, d_e1, d_e2, d_ut, d_qt, d_xi)
    W = ca.vertcat(by, bu, bq)
    jac = ca.Function("cl_jacobian", [X, W, lam], [ca.jacobian(dX, X), ca.jacobian(dX, W)])
    nX = X.shape[0]
    A_lam = [np.array(m) for m in jac(np.zeros(nX), np.zeros(4), np.zeros(2))]
    Au = [np.array(m) for m in jac(np.zeros(nX), np.zeros(4), np.array([1.0, 0.0]))]
    Aq = [np.array(m) for m in jac(np.zeros(nX), np.zeros(4), np.array([0.0, 1.0]))]
    # Error coordinates: x~1 = [xp - Pi xi, eta1 - xp, eta2 - xi], x~2, xi.
    T = np.zeros((nX, nX))
    i3 = np.eye(3)
    T[0:3, 0:3] = i3
    T[0:3, nX - n :] = -Pi
    T[3:6, 0:3] = -i3
    T[3:6, 3:6] = i3
    T[6 : 6 + n, 6 : 6 + n] = np.eye(n)
    T[6 : 6 + n, nX - n :] = -np.eye(n)
    T[6 + n : 8 + n, 6 + n : 8 + n] = np.eye(2)
    T[nX - n :, nX - n :] = np.eye(n)
    Ti = np.linalg.inv(T)
    base = T @ A_lam[0] @ Ti
    per_u = T @ (Au[0] - A_lam[0]) @ Ti
    per_q = T @ (Aq[0] - A_lam[0]) @ Ti
    B = T @ A_lam[1]
    hess_u = ca.Function("Hu", [e1], [ca.hessian(u_r, e1)[0]])
    return {
        "A0": base, "dA_du": per_u, "dA_dq": per_q, "B": B,
        "n1": 6 + n, "n2": 2, "n_xi": n, "H_u": np.array(hess_u(np.zeros(3))),
    }


def _blocks(cl: dict[str, Any], lam_u: float, lam_q: float) -> dict[str, np.ndarray]:
    A = cl["A0"] + lam_u * cl["dA_du"] + lam_q * cl["dA_dq"]
    n1, n2 = cl["n1"], cl["n2"]
    s1, s2, s3 = slice(0, n1), slice(n1, n1 + n2), slice(n1 + n2, None)
    B = cl["B"]
    return {
        "A11": A[s1, s1], "A12": A[s1, s2], "A1xi": A[s1, s3],
        "A21": A[s2, s1], "A22": A[s2, s2], "A2xi": A[s2, s3],
        "B1": B[s1], "B2": B[s2],
    }


def spectral_norms(E: np.ndarray) -> np.ndarray:
    """``||E_k||_2`` of a stack of real matrices ``E`` (shape ``(m, n, n)``), batched.

    The square root of the largest eigenvalue of ``E_k^T E_k`` (one batched
    symmetric eigenvalue call; three times faster than a batched SVD for the
    small matrices of the stability stage, equal to it to rounding).
    """
    G = np.swapaxes(E, 1, 2) @ E
    return np.sqrt(np.maximum(np.linalg.eigvalsh(G)[:, -1], 0.0))


def expm_norm_integral(A: np.ndarray) -> float:
    """``int_0^inf ||exp(A t)||_2 dt`` for Hurwitz ``A`` (trapezoid on a log grid).

    ``exp(A t)`` is evaluated for the whole grid at once: from the
    eigendecomposition when ``A`` is well diagonalisable (``cond(V) < 1e8``),
    else by one batched ``scipy.linalg.expm`` call on the stack ``A t_k``. The
    horizon is ``40 / min(-Re eig)`` (decay ``e^-40``); the grid (and ``t = 0``,
    where the norm is 1) is refined by halving its log steps until two estimates
    agree to 1e-6.
    """
    lam, V = np.linalg.eig(A)
    rate = float(np.min(-lam.real))
    fast = float(np.max(np.abs(lam)))
    t_end = 40.0 / rate
    diag = np.linalg.cond(V) < 1e8
    Vi = np.linalg.inv(V) if diag else None

    def norms(t: np.ndarray) -> np.ndarray:
        if Vi is not None:  # V diag(exp(lam t)) V^-1, real up to rounding
            E = ((V[None, :, :] * np.exp(np.outer(t, lam))[:, None, :]) @ Vi).real
        else:
            E = scipy.linalg.expm(A[None, :, :] * t[:, None, None])
        return spectral_norms(E)

    # log grid of 2000 steps, each refinement halving them: the new points are the
    # geometric midpoints, so earlier norms are kept (at most 16,001 evaluations)
    t = np.geomspace(1e-3 / fast, t_end, 2001)
    n = norms(t)
    est = float(np.trapezoid(np.concatenate([[1.0], n]), np.concatenate([[0.0], t])))
    for _ in range(3):
        mid = np.sqrt(t[:-1] * t[1:])
        t2, n2 = np.empty(2 * t.size - 1), np.empty(2 * t.size - 1)
        t2[0::2], t2[1::2] = t, mid
        n2[0::2], n2[1::2] = n, norms(mid)
        t, n, prev = t2, n2, est
        est = float(np.trapezoid(np.concatenate([[1.0], n]), np.concatenate([[0.0], t])))
        if abs(est - prev) <= 1e-6 * abs(est):
            break
    return est


def critical_bandwidth(cl: dict[str, Any], lo: float = 1e-4, hi: float = 1e4) -> float:
    """Smallest ``lambda = lambda_u = lambda_q`` above which (19a, b) is Hurwitz.

    Scans a log grid from ``hi`` down to ``lo`` for the first unstable value,
    then finds the crossing of the largest real part of the eigenvalues
    through zero by bisection in ``log(lambda)``. Returns ``lo`` if the
    loop is Hurwitz on the whole range, ``inf`` if it is not at ``hi``.
    """
    n = cl["n1"] + cl["n2"]

    def worst(lam: float) -> float:
        A = (cl["A0"] + lam * (cl["dA_du"] + cl["dA_dq"]))[:n, :n]
        return float(np.max(np.linalg.eigvals(A).real))

    if worst(hi) >= 0.0:
        return float("inf")
    grid = np.geomspace(hi, lo, 161)
    prev = hi
    for lam in grid[1:]:
        if worst(lam) >= 0.0:
            # Brent's tolerance in log(lambda), by bisection (roots.bisect)
            s0 = bisect(lambda s: worst(float(np.exp(s))) >= 0.0, float(np.log(lam)),
                        float(np.log(prev)), atol=1e-14, rtol=1e-13)
            return float(np.exp(s0))
        prev = lam
    return float(lo)


def _integral_and_critical(A11: np.ndarray, cl: dict[str, Any]) -> tuple[float, float]:
    """:func:`expm_norm_integral` of ``A11`` and :func:`critical_bandwidth` of ``cl``, the
    stage's two costly pure computations, through the design cache
    (:mod:`..cache`: keyed by their inputs, this module's source and the
    versions of numpy and scipy; the cached figures are the computed ones)."""
    key = disk_cache.digest(disk_cache.source_text(__file__), scipy.__version__, A11,
                            cl["A0"], cl["dA_du"], cl["dA_dq"], int(cl["n1"]), int(cl["n2"]))
    r = disk_cache.arrays("stability", key, ("integral", "critical"),
                          lambda: {"integral": expm_norm_integral(A11),
                                   "critical": critical_bandwidth(cl)})
    return float(r["integral"]), float(r["critical"])


def analyse(cfg: Config, model: Model, gains: GainSet, hq: np.ndarray) -> Stability:
    """Full Section-4 analysis for the configured autopilot bandwidths.

    Parameters
    ----------
    hq : ndarray
        Hessian of ``q_r`` w.r.t. ``eta2`` at 0, from the regulator table.
    """
    cl = closed_loop(cfg, model, gains)
    ap = cfg.autopilot
    blk = _blocks(cl, ap.lambda_u, ap.lambda_q)
    n12 = np.linalg.norm(blk["A12"], 2) * np.linalg.norm(blk["A21"], 2)
    A11 = blk["A11"]
    integral, lam_crit = _integral_and_critical(A11, cl)
    lam_int = float(n12 * integral)
    lam_bound = float(n12 / np.min(np.abs(np.linalg.eigvals(A11))))
    A_full = np.block([[A11, blk["A12"]], [blk["A21"], blk["A22"]]])
    eig_full = np.linalg.eigvals(A_full)
    d = cfg.disturbance
    B_xi = np.vstack([blk["A1xi"], blk["A2xi"]])[:, 1:]  # xi_0 (mean depth) column is 0
    B_b = np.vstack([blk["B1"], blk["B2"]])
    w_b = float(np.linalg.norm([d.noise_depth, d.noise_altitude, d.b_u, d.b_q]))
    xi_inf = float(np.sqrt(cfg.exo.N) * cfg.exo.amplitude)
    hurwitz = bool(np.max(eig_full.real) < 0.0)
    lam_A = float(np.min(np.abs(eig_full)))
    ss = {
        "hurwitz": hurwitz,
        "lambda_u": ap.lambda_u,
        "lambda_q": ap.lambda_q,
        "max_real_eig": float(np.max(eig_full.real)),
        "xi_inf": xi_inf,
        "w_b_inf": w_b,
        "norm_B_xi": float(np.linalg.norm(B_xi, 2)),
        "norm_B_b": float(np.linalg.norm(B_b, 2)),
        "x_tilde_bound": (float(np.linalg.norm(B_xi, 2) * xi_inf + np.linalg.norm(B_b, 2) * w_b)
                          / lam_A) if hurwitz else float("inf"),
        "norm_A1xi": float(np.linalg.norm(blk["A1xi"], 2)),
    }
    return Stability(blk, cl["H_u"], hq, lam_int, lam_bound, lam_crit, ss)


class UnstableDesignError(RuntimeError):
    """The design's own analysis shows it unstable (``docs/interfaces.md``: refused with
    exit 1 and one line unless the user asks for it). The message is that line."""


def verdict(cfg: Config, st: Stability, eig_A_K: np.ndarray, eig_A_L: np.ndarray
            ) -> dict[str, Any]:
    """Is the design stable by its own analysis? (``design.json`` ``stability.verdict``).

    Rules: the configured autopilot bandwidth ``min(lambda_u, lambda_q)`` is above
    ``lambda_critical`` (Section 4; the margin is their ratio), the linearised loop
    (19a, b) at the configured bandwidths is Hurwitz (``steady_state.max_real_eig < 0``),
    and ``A_K = A_p + B_p K`` and the observer matrix of eq. (12) have no eigenvalue with
    a non-negative real part.

    Returns
    -------
    dict
        ``stable`` (bool), ``lambda_configured`` and ``lambda_critical`` (1/s), ``margin``
        (their ratio, ``None`` when the critical bandwidth is not finite and positive),
        ``reasons`` (the rules broken, empty when stable).
    """
    lam = float(min(cfg.autopilot.lambda_u, cfg.autopilot.lambda_q))
    crit = float(st.lambda_critical)
    margin = lam / crit if np.isfinite(crit) and crit > 0.0 else None
    reasons = []
    if not lam > crit:
        reasons.append(f"autopilot bandwidth min(lambda_u, lambda_q) = {lam:.4g} 1/s is not "
                       f"above the critical {crit:.4g} 1/s")
    worst = float(st.steady_state["max_real_eig"])
    if not worst < 0.0:
        reasons.append(f"the linearised loop (19) has an eigenvalue with real part "
                       f"{worst:.3g} 1/s >= 0")
    for name, eig in (("A_K", eig_A_K), ("A_L", eig_A_L)):
        re = float(np.max(np.real(eig)))
        if not re < 0.0:
            reasons.append(f"eig({name}) has real part {re:.3g} 1/s >= 0")
    return {"stable": not reasons, "lambda_configured": lam, "lambda_critical": crit,
            "margin": margin, "reasons": reasons}
