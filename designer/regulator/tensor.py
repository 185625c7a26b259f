"""The CHEBYSHEV method: tensor-product Chebyshev-Lobatto collocation of eq. (10).

Any ``N``, over the oscillating coordinates ``(xi_1 .. xi_2N)`` (design notes,
items 4-5). Also the even/odd basis of an odd tensor table
(:func:`parity_coefficients`) that the C controller stores.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..config import Config
from ..model import Model
from . import cheb
from .solver import NewtonSolver, RegulatorError, linear_regulator
from .table import RegulatorTable, _flow_of_output, box_shape


def sparse_dm(M: sp.spmatrix) -> ca.DM:
    """A scipy sparse matrix as a CasADi sparse ``DM`` (no densification)."""
    c = sp.csc_matrix(M)
    c.sort_indices()
    spars = ca.Sparsity(c.shape[0], c.shape[1], c.indptr.tolist(), c.indices.tolist())
    return ca.DM(spars, c.data.tolist())


def _flow_operator(model: Model, nodes_1d: np.ndarray, d: int) -> tuple[sp.csr_matrix, np.ndarray]:
    """Sparse ``L = sum_j diag((S xi)_j) D_j`` on the tensor grid and the grid points."""
    n = len(nodes_1d)
    D1 = cheb.diff_matrix(nodes_1d, cheb.lobatto_weights(n))
    grids = np.meshgrid(*([nodes_1d] * d), indexing="ij")
    pts = np.stack([g.ravel() for g in grids], axis=1)  # (n^d, d)
    S_osc = model.S[1:, 1:]
    flow = pts @ S_osc.T
    L = sp.csr_matrix((n**d, n**d))
    eye = sp.identity(n, format="csr")
    for j in range(d):
        mats = [eye] * d
        mats[j] = sp.csr_matrix(D1)
        Dj = mats[0]
        for m in mats[1:]:
            Dj = sp.kron(Dj, m, format="csr")
        L = L + sp.diags(flow[:, j]) @ Dj
    return sp.csr_matrix(L), pts


def _reduced_equations(cfg: Config, L: sp.csr_matrix, fsx: np.ndarray,
                       fs2x: np.ndarray) -> tuple[Any, ...]:
    """Eq. (10) on a grid of odd mappings, ``pi_w`` and ``alpha_q`` eliminated exactly.

    The unknowns are ``pi_theta`` at the first half of the nodes (C order);
    the other half follow from oddness, ``pi(-xi) = -pi(xi)``: the node of
    flat index ``i`` mirrors to ``n^d - 1 - i`` (and a centre node, for odd
    ``n``, is 0). (10a) gives ``pi_w = F S xi cos(th) + V_d sin(th)`` at
    every point, not only at the nodes, so its flow derivative is
    ``F S^2 xi cos(th) + (V_d cos(th) - F S xi sin(th)) alpha``; (10c) gives
    ``alpha = L th`` at the nodes. What remains is (10b) at the first half of
    the nodes (the other half are their mirror images), one unknown per
    equation. This is ``D Pi = F_p(Pi)`` of eq. (17) with the algebraic rows
    solved and the odd symmetry used.
    """
    v = cfg.vehicle
    V_d = cfg.mission.V_d
    n = L.shape[0]
    half = n // 2
    Th = ca.MX.sym("th", half)
    scale = ca.MX.sym("scale")
    mirror = -Th[::-1]
    T = ca.vertcat(Th, ca.DM.zeros(n - 2 * half, 1), mirror)
    Lc = sparse_dm(L)
    fs = scale * ca.DM(fsx)
    fs2 = scale * ca.DM(fs2x)
    W = fs * ca.cos(T) + V_d * ca.sin(T)
    A = ca.mtimes(Lc, T)
    Wt = fs2 * ca.cos(T) + (V_d * ca.cos(T) - fs * ca.sin(T)) * A
    rhs = (v.Z_w / v.m_w * W + v.Z_ww / v.m_w * W * ca.fabs(W)
           + v.m_u / v.m_w * (V_d / ca.cos(T) - W * ca.tan(T)) * A)
    g = (Wt - rhs)[:half]
    return Th, scale, g, T, A


def solve_tensor(cfg: Config, model: Model, progress: Any = None) -> RegulatorTable:
    """Tensor-product Chebyshev-Lobatto collocation over ``[-hw, hw]^(2N)``.

    Only ``pi_theta`` and ``alpha_q`` are tabulated; ``pi_w`` is eq. (10a)
    of the interpolated ``pi_theta`` (see :func:`_reduced_equations`), so
    (10a) holds everywhere. The mappings are odd, so only half of the nodes
    carry unknowns, and the table is stored in the even/odd basis of
    :func:`parity_coefficients` (half the coefficients are zero).

    Continuation in amplitude: the box is grown in steps from a quarter of
    its size, each solve warm-started from the previous one. The grid is
    built on the unit box and scaled by ``hw * scale`` so that the warm start
    is a node-by-node copy.
    """
    t0 = time.perf_counter()
    hw = cfg.half_width
    d = 2 * cfg.exo.N
    n = cfg.n_points
    unit = cheb.lobatto(n, -1.0, 1.0)
    L_unit, pts_unit = _flow_operator(model, unit, d)
    # Box of harmonic i: [-hw/i, hw/i]^2 (its slope bound equals the first's).
    # S couples only the two coordinates of one harmonic, so L is unchanged.
    shape_vec = box_shape(cfg.exo.N)
    pts_unit = pts_unit * shape_vec
    # Rescaling the box by c leaves L unchanged (the flow scales by c, the
    # derivative by 1/c): only F S xi and F S^2 xi scale, by `scale`.
    fsx_unit = _flow_of_output(model, pts_unit)
    fs2x_unit = _flow_of_output(model, pts_unit @ model.S[1:, 1:].T)
    Th, scale, g, T, A = _reduced_equations(cfg, L_unit, fsx_unit, fs2x_unit)
    stats: dict[str, Any] = {}
    # the Jacobian couples every node to whole grid lines (and, by the odd symmetry, to
    # their mirror images): from a few hundred unknowns on, dense LAPACK is faster
    newton = NewtonSolver(Th, scale, g, cfg.collocation.tol, stats, small=400)
    Pi, _ = linear_regulator(model)
    half = n**d // 2
    # Adaptive continuation in amplitude: the box grows from a quarter of its
    # size; a failed step is halved (down to 1/64 of the box) and retried.
    c, step = 0.25, 0.25
    x0 = ((pts_unit * hw * c) @ Pi[2, 1:])[:half]
    sol = None
    steps_done = 0
    while True:
        if progress is not None:
            progress(f"collocation: continuation step {steps_done + 1} (box x{c:.3g})")
        try:
            sol = newton(x0, np.array([c * hw]))
        except RegulatorError:
            if sol is None or step < 1.0 / 64:
                raise
            c_prev = c - step
            step /= 2.0
            c = c_prev + step
            x0 = sol * c / c_prev
            continue
        steps_done += 1
        if c >= 1.0:
            break
        c_next = min(1.0, c + step)
        x0 = sol * c_next / c
        c = c_next
    stats["continuation_steps"] = steps_done
    f = ca.Function("ta", [Th, scale], [T, A])
    Tv, Av = (np.array(m).ravel() for m in f(sol, hw))
    stats["time_s"] = time.perf_counter() - t0
    shape = (n,) * d
    data = {
        "n_points": n**d,
        "n_axis": n,
        "nodes": unit,
        "axis_half_width": hw * shape_vec,
        "weights": cheb.lobatto_weights(n),
        # tabulated: [pi_theta, alpha_q] at the nodes; pi_w is eq. (10a)
        "values": np.stack([Tv.reshape(shape), Av.reshape(shape)], axis=0),
        "V_d": float(cfg.mission.V_d),
    }
    return RegulatorTable(cfg.method, cfg.exo.N, hw, model.omega, data, stats)


def parity_coefficients(values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """An odd tensor table in the even/odd basis, without its zero half.

    On symmetric nodes (``x_{n-1-k} = -x_k``) the Lagrange basis of one axis
    is replaced by ``e_k = l_k + l_{n-1-k}`` (``k < ceil(n/2)``; the centre
    ``l_{n//2}`` alone for odd ``n``), which are even, and
    ``o_k = l_k - l_{n-1-k}`` (``k < n//2``), which are odd; in this basis
    index ``j < ceil(n/2)`` is even and the others odd. An odd function has
    zero coefficients on every product with an even number of odd factors.

    Parameters
    ----------
    values : ndarray, shape (c, n, ..., n)
        Node values of ``c`` odd functions over ``d`` axes.
    n : int
        Nodes per axis.

    Returns
    -------
    coeffs : ndarray, shape (c, n^d / 2 rounded down)
        The non-zero coefficients: for each prefix ``(j_1 .. j_{d-1})`` in C
        order, the last-axis indices of the other parity (odd ones if the
        prefix has an even number of odd indices, else even ones), increasing.
    prefix_odd : ndarray of int, shape (n^(d-1),)
        1 where the prefix has an odd number of odd indices.
    """
    V = np.asarray(values, dtype=float)
    d = V.ndim - 1
    ne = (n + 1) // 2
    # l = P b per axis: l_k = (e_k + o_k) / 2, l_{n-1-k} = (e_k - o_k) / 2, l_mid = e_mid
    P = np.zeros((n, n))
    for k in range(n // 2):
        P[k, k] = P[n - 1 - k, k] = 0.5
        P[k, ne + k] = 0.5
        P[n - 1 - k, ne + k] = -0.5
    if n % 2:
        P[n // 2, n // 2] = 1.0
    C = V
    for ax in range(d):
        C = np.moveaxis(np.tensordot(C, P, axes=([ax + 1], [0])), -1, ax + 1)
    odd = (np.arange(n) >= ne).astype(int)
    grids = np.meshgrid(*([odd] * (d - 1)), indexing="ij")
    prefix_odd = (np.sum(grids, axis=0) % 2).ravel() if d > 1 else np.zeros(1, dtype=int)
    C2 = C.reshape(C.shape[0], -1, n)
    rows = []
    for q, po in enumerate(prefix_odd):
        sel = np.arange(ne) if po else np.arange(ne, n)
        rows.append(C2[:, q, sel])
    coeffs = np.concatenate(rows, axis=1)
    return coeffs, prefix_odd.astype(int)
