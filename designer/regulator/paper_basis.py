"""The PAPER method: the paper's product Lagrange basis, eq. (15), kept for comparison.

Badly conditioned and with a diagonal derivative matrix (design notes, item 5);
reproduced, not repaired.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from ..config import CollocationMethod, Config
from ..model import Model
from .solver import NewtonSolver, linear_regulator
from .table import RegulatorTable, _flow_of_output


def solve_paper(cfg: Config, model: Model) -> RegulatorTable:
    """The paper's product basis, eq. (15), for comparison.

    Eq. (15) is cardinal only if all points differ in every coordinate
    (design notes, item 5), so the points are a scrambled-free Halton set in the box
    rather than a tensor grid. Each ``l_k`` contains the factor
    ``prod_j (xi_j - xi_j^[i])`` for every other point ``i``, a zero of order
    ``2N >= 2``, so its gradient vanishes at every other point: the derivative
    matrix ``D`` of eq. (17) is diagonal and the collocation equations
    decouple point by point. That is the basis's defect; it is reproduced
    here, not repaired, and ``residual_test`` shows it.
    """
    t0 = time.perf_counter()
    hw = cfg.half_width
    d = 2 * cfg.exo.N
    m = cfg.n_points
    pts = (2.0 * _halton(m, d) - 1.0) * hw
    flow = pts @ np.asarray(model.S[1:, 1:]).T
    # Diagonal of D: d/dxi l_i at xi^[i], along S xi^[i] (log-derivative of eq. 15).
    diff = pts[:, None, :] - pts[None, :, :]  # (i, k, j)
    np.einsum("iij->ij", diff)[:] = np.inf
    Dii = np.sum(flow * np.sum(1.0 / diff, axis=1), axis=1)
    v = cfg.vehicle
    V_d = cfg.mission.V_d
    T = ca.SX.sym("th", m)
    fsx = _flow_of_output(model, pts)
    W = ca.cos(T) * (ca.DM(fsx) + V_d * ca.tan(T))
    A = ca.DM(Dii) * T
    rhs = (v.Z_w / v.m_w * W + v.Z_ww / v.m_w * W * ca.fabs(W)
           + v.m_u / v.m_w * (V_d / ca.cos(T) - W * ca.tan(T)) * A)
    g = ca.DM(Dii) * W - rhs
    stats: dict[str, Any] = {}
    Pi, _ = linear_regulator(model)
    newton = NewtonSolver(T, ca.SX.sym("p"), g, cfg.collocation.tol, stats)
    sol = newton(pts @ Pi[2, 1:], np.array([0.0]))
    f = ca.Function("wa", [T], [W, A])
    Wv, Av = (np.array(mm).ravel() for mm in f(sol))
    stats["time_s"] = time.perf_counter() - t0
    data = {"n_points": m, "points": pts, "values": np.stack([Wv, sol, Av], axis=0),
            "D_diag": Dii}
    return RegulatorTable(CollocationMethod.PAPER, cfg.exo.N, hw, model.omega, data, stats)


def _halton(n: int, d: int) -> np.ndarray:
    """The first ``n`` points of the unscrambled Halton sequence in ``[0, 1)^d``, skipping
    the origin (``scipy.stats.qmc.Halton``), so that every coordinate differs."""
    from scipy.stats import qmc  # scipy.stats takes 1-2 s to import: only here

    seq = qmc.Halton(d=d, scramble=False)
    seq.fast_forward(1)
    return np.asarray(seq.random(n))
