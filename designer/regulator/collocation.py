"""Regulator equations (10) and their pseudo-spectral solution (Section 3, Step 3).

Unknowns are the mappings ``pi_w(xi)``, ``pi_theta(xi)``, ``alpha_q(xi)``;
``pi_z = F xi`` is exact (last line of eq. 10). Because ``S`` has a zero first
row and column and ``f_p`` does not depend on ``z``, the mappings do not
depend on ``xi_0`` (design notes, item 4): they are functions of the oscillating
coordinates ``xi_osc = (xi_1 .. xi_2N)`` only. With the eq. (10) right-hand
sides written out::

    F S xi              = -V_d tan(pi_th) + pi_w / cos(pi_th)                 (10a)
    dpi_w/dxi  S xi     = Z_w/m_w pi_w + Z_ww/m_w pi_w|pi_w|
                          + m_u/m_w (V_d / cos(pi_th) - pi_w tan(pi_th)) alpha (10b)
    dpi_th/dxi S xi     = alpha                                               (10c)

(design notes, item 1: ``m_u/m_w``.) Three discretisations are offered, see
:class:`designer.config.CollocationMethod`. Every one yields a
:class:`RegulatorTable` (the lookup table the C controller interpolates) and
is judged by the same residual of eq. (10), measured on the table's own
interpolant, never on a smoothed ``|w|``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.sparse as sp
from scipy.stats import qmc

from ..config import CollocationMethod, Config
from ..model import Model
from . import cheb


class RegulatorError(RuntimeError):
    """The regulator equations could not be solved (exit code 1 in the CLI)."""


# --------------------------------------------------------------- linear oracle


def linear_regulator(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """Solve the linear regulator equations at the origin.

    ``Pi S = A_p Pi + B_p Gamma``, ``C Pi = F`` with ``C = [1, 0, 0]``: the
    first-order terms of eq. (10), solved as one linear system by Kronecker
    products (independent of the collocation code).

    Returns
    -------
    Pi : ndarray, shape (3, 2N+1)
        ``d pi / d xi`` at 0.
    Gamma : ndarray, shape (1, 2N+1)
        ``d alpha_q / d xi`` at 0.
    """
    A, B, S, F = model.A_p, model.B_p, model.S, model.F
    n = S.shape[0]
    I3, In = np.eye(3), np.eye(n)
    C = np.array([[1.0, 0.0, 0.0]])
    # vec(Pi S) = (S^T kron I3) vec(Pi); vec(A Pi) = (In kron A) vec(Pi)
    top = np.hstack([np.kron(S.T, I3) - np.kron(In, A), -np.kron(In, B)])
    bot = np.hstack([np.kron(In, C), np.zeros((n, n))])
    M = np.vstack([top, bot])
    rhs = np.concatenate([np.zeros(3 * n), F])
    sol = scipy.linalg.solve(M, rhs)
    Pi = sol[: 3 * n].reshape(n, 3).T
    Gamma = sol[3 * n :].reshape(1, n)
    return Pi, Gamma


# ----------------------------------------------------------------- the table


@dataclass
class RegulatorTable:
    """A solved, interpolable regulator table over the oscillating exo-states.

    Attributes
    ----------
    method : CollocationMethod
    half_width : float
        Box half-width (m): the box is ``[-hw, hw]^(2N)``.
    data : dict
        Method-specific arrays (nodes, weights, values); plain data that the
        code generator passes to the templates.
    info : dict
        Solver report: which solver, iterations, continuation steps, timings.
    """

    method: CollocationMethod
    N: int
    half_width: float
    omega: np.ndarray
    data: dict[str, Any]
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        """Number of collocation points ``m_a``."""
        return int(self.data["n_points"])

    @property
    def radius(self) -> float:
        """Radius (m) of the orbit table's disc (covers the box corners)."""
        return float(self.data.get("radius", self.half_width))

    def collocation_points(self) -> np.ndarray:
        """The points ``xi_osc`` (m) at which eq. (10) was imposed, shape (m_a, 2N)."""
        d = self.data
        if self.method is CollocationMethod.ORBIT:
            r = np.repeat(d["r_nodes"], len(d["s_nodes"]))
            phi = (d["phi1"][:, None] + d["s_nodes"][None, :]).ravel()
            return np.stack([r * np.sin(phi), r * np.cos(phi)], axis=1)
        if self.method is CollocationMethod.PAPER:
            return np.asarray(d["points"])
        dim = 2 * self.N
        grids = np.meshgrid(*([d["nodes"]] * dim), indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1) * d["axis_half_width"]

    def clamp(self, xi_osc: np.ndarray) -> np.ndarray:
        """Clamp points to the table's domain (box, or disc for ORBIT)."""
        x = np.atleast_2d(np.asarray(xi_osc, dtype=float))
        if self.method is CollocationMethod.ORBIT:
            r = np.hypot(x[:, 0], x[:, 1])
            scale = np.where(r > self.radius, self.radius / np.maximum(r, 1e-300), 1.0)
            return x * scale[:, None]
        hws = self.half_width * box_shape(self.N)
        return np.clip(x, -hws, hws)

    def evaluate(self, xi_osc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interpolate ``(pi_w, pi_theta, alpha_q)`` and their flow derivatives.

        Parameters
        ----------
        xi_osc : ndarray, shape (m, 2N)
            Points inside the table's domain (clamp first).

        Returns
        -------
        values : ndarray, shape (m, 3)
            ``pi_w`` (m/s), ``pi_theta`` (rad), ``alpha_q`` (rad/s).
        flow : ndarray, shape (m, 3)
            ``(d/dxi) [pi_w, pi_theta, alpha_q] S xi``: the exact derivative of
            the interpolant along the exo-system flow (left side of eq. 10).
        """
        x = np.atleast_2d(np.asarray(xi_osc, dtype=float))
        if self.method is CollocationMethod.ORBIT:
            return _orbit_eval(self, x)
        if self.method is CollocationMethod.PAPER:
            return _paper_eval(self, x)
        return _tensor_eval(self, x)


def residual(cfg: Config, model: Model, table: RegulatorTable, xi_osc: np.ndarray) -> np.ndarray:
    """Max-norm residual of eq. (10a-c) at each point.

    Returns
    -------
    ndarray, shape (m,)
        ``max(|10a|, |10b|, |10c|)`` at each point, in the equations' units
        (m/s, m/s^2, rad/s).
    """
    x = np.atleast_2d(np.asarray(xi_osc, dtype=float))
    vals, flow = table.evaluate(x)
    pw, pt, al = vals.T
    v = cfg.vehicle
    V_d = cfg.mission.V_d
    fsx = _flow_of_output(model, x)
    r_a = fsx - (-V_d * np.tan(pt) + pw / np.cos(pt))
    r_b = flow[:, 0] - (
        v.Z_w / v.m_w * pw + v.Z_ww / v.m_w * pw * np.abs(pw)
        + v.m_u / v.m_w * (V_d / np.cos(pt) - pw * np.tan(pt)) * al
    )
    r_c = flow[:, 1] - al
    return np.max(np.abs(np.vstack([r_a, r_b, r_c])), axis=0)


def _flow_of_output(model: Model, x: np.ndarray) -> np.ndarray:
    """``F S xi`` for oscillating coordinates ``x`` (m, 2N) (m/s)."""
    S_osc = model.S[1:, 1:]
    return (x @ S_osc.T) @ model.F[1:]


def test_points(cfg: Config, table: RegulatorTable, n: int, seed: int) -> np.ndarray:
    """``n`` seeded uniform random points of the box ``[-hw, hw]^(2N)``.

    Random points coincide with collocation points with probability zero.
    """
    rng = np.random.default_rng(seed)
    hws = table.half_width * box_shape(cfg.exo.N)
    return rng.uniform(-hws, hws, size=(n, 2 * cfg.exo.N))


# ---------------------------------------------------------------- solvers


def _dense(M: ca.DM) -> np.ndarray:
    """A sparse CasADi ``DM`` as a dense array, through its compressed columns
    (``DM.full()`` walks every element and is slow for large Jacobians)."""
    colind, row = M.sparsity().get_ccs()
    c = sp.csc_matrix((np.asarray(M.nonzeros(), dtype=float), row, colind), shape=M.shape)
    return np.asarray(c.toarray())


class NewtonSolver:
    """Solve ``g(x, p) = 0`` by CasADi's Newton rootfinder, IPOPT as fallback.

    The rootfinder (and, on first need, the IPOPT fallback) is built once and
    reused for every parameter value. The Jacobian is CasADi's exact sparse
    Jacobian. ``stats`` collects the solver used and its iteration counts.
    """

    SMALL = 1500  # unknowns above which the LAPACK Newton is used

    def __init__(self, x: ca.SX, p: ca.SX, g: ca.SX, tol: float, stats: dict[str, Any],
                 max_iter: int = 60, small: int | None = None) -> None:
        self._sym = (x, p, g)
        if small is not None:
            self.SMALL = small
        self.tol = tol
        self.stats = stats
        self.fun = ca.Function("g", [x, p], [g])
        opts = {"abstol": tol, "abstolStep": 1e-15, "max_iter": max_iter, "error_on_fail": True,
                "print_iteration": False}
        self._opts = opts
        self._rf: ca.Function | None = None
        self._ipopt: ca.Function | None = None
        self._jac: ca.Function | None = None

    def residual(self, sol: np.ndarray, p0: np.ndarray) -> float:
        """Max-norm of ``g`` at ``sol``."""
        return float(np.max(np.abs(np.array(self.fun(sol, p0)).ravel())))

    def __call__(self, x0: np.ndarray, p0: np.ndarray) -> np.ndarray:
        if x0.size > self.SMALL:
            try:
                return self._large(x0, p0)
            except (RuntimeError, np.linalg.LinAlgError):
                return self._fallback(x0, p0)
        try:
            if self._rf is None:
                self._rf = ca.rootfinder("rf", "newton", self.fun, self._opts)
            sol = np.array(self._rf(x0, p0)).ravel()
            it = int(self._rf.stats().get("iter_count", 0))
            if np.all(np.isfinite(sol)) and self.residual(sol, p0) <= 10 * self.tol:
                self.stats["newton_iterations"] = self.stats.get("newton_iterations", 0) + it
                self.stats.setdefault("solver", "newton")
                return sol
        except RuntimeError:
            pass
        return self._fallback(x0, p0)

    def _large(self, x0: np.ndarray, p0: np.ndarray) -> np.ndarray:
        """Newton with CasADi's exact sparse Jacobian and LAPACK solves.

        CasADi's built-in sparse LU fills in badly on 4-D and 6-D tensor
        grids, where every node couples to whole grid lines; a dense LAPACK
        factorisation is faster there.
        """
        if self._jac is None:
            xs, ps, gs = self._sym
            self._jac = ca.Function("g_jacobian", [xs, ps], [ca.jacobian(gs, xs)])
        x = np.array(x0, dtype=float)
        for it in range(1, 41):
            gv = np.array(self.fun(x, p0)).ravel()
            if np.max(np.abs(gv)) <= self.tol:
                self.stats["newton_iterations"] = self.stats.get("newton_iterations", 0) + it - 1
                self.stats.setdefault("solver", "newton")
                return x
            J = _dense(ca.DM(self._jac(x, p0)))
            x = np.asarray(x - np.linalg.solve(J, gv), dtype=float)
            if not np.all(np.isfinite(x)):
                break
        raise RuntimeError("newton did not converge")

    def _fallback(self, x0: np.ndarray, p0: np.ndarray) -> np.ndarray:
        self.stats["solver"] = "ipopt"
        self.stats["ipopt_calls"] = self.stats.get("ipopt_calls", 0) + 1
        if self._ipopt is None:
            x, p, g = self._sym
            nlp = {"x": x, "p": p, "f": 0.5 * ca.sumsqr(g), "g": g}
            self._ipopt = ca.nlpsol("fallback", "ipopt", nlp, {
                "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.tol": 1e-14, "ipopt.constr_viol_tol": self.tol, "ipopt.max_iter": 500,
            })
        out = self._ipopt(x0=x0, p=p0, lbg=0.0, ubg=0.0)
        sol = np.array(out["x"]).ravel()
        res = self.residual(sol, p0) if np.all(np.isfinite(sol)) else float("inf")
        if res > 1e3 * self.tol:
            raise RegulatorError(
                f"regulator equations did not converge (Newton and IPOPT; residual {res:.2e})"
            )
        return sol


# --------------------------------------------------------------------- ORBIT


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


def orbit_coordinates(table: RegulatorTable, x: np.ndarray) -> tuple[np.ndarray, ...]:
    """Map ``xi_osc = (a, b)`` to ``(r, s, sign)`` of the ORBIT table.

    ``r = |xi_osc|``, ``phi = atan2(a, b)``, ``s = (phi - phi1(r)) mod 2 pi``;
    on the second half-period ``s -= pi`` and ``sign = -1`` (odd symmetry).
    The table value is then ``sign * r * sum_kj l_k(r) l_j(s) G[k, j]`` with
    ``G = values_over_r``.
    """
    d = table.data
    r = np.hypot(x[:, 0], x[:, 1])
    phi = np.arctan2(x[:, 0], x[:, 1])
    ell_r, _ = cheb.basis(r, d["r_nodes"], d["r_weights"])
    phi1 = ell_r @ d["phi1"]
    s = np.mod(phi - phi1, 2.0 * np.pi)
    second = s >= np.pi
    s = np.where(second, s - np.pi, s)
    sign = np.where(second, -1.0, 1.0)
    return r, s, sign, ell_r


def _orbit_eval(table: RegulatorTable, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = table.data
    r, s, sign, ell_r = orbit_coordinates(table, x)
    ell_s, dell_s = cheb.basis(s, d["s_nodes"], d["s_weights"])
    G = d["values_over_r"]  # (3, n_r, M1)
    rs = (r * sign)[:, None]
    vals = np.einsum("mk,ckj,mj->mc", ell_r, G, ell_s) * rs
    dvals = np.einsum("mk,ckj,mj->mc", ell_r, G, dell_s) * rs
    omega = float(table.omega[0])
    return vals, omega * dvals


# ------------------------------------------------------------------ TENSOR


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


def box_shape(N: int) -> np.ndarray:
    """Relative half-widths of the box axes: ``1/i`` for both axes of harmonic ``i``."""
    return np.repeat(1.0 / np.arange(1, N + 1), 2)


def _tensor_eval(table: RegulatorTable, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tensor interpolation of ``pi_theta``, ``alpha_q``; ``pi_w`` by eq. (10a)."""
    d = table.data
    dim = x.shape[1]
    V = d["values"]  # (2, n, ..., n): pi_theta, alpha_q
    hws = d["axis_half_width"]
    V_d = float(d["V_d"])
    bases = []
    for j in range(dim):
        ell, dell = cheb.basis(x[:, j] / hws[j], d["nodes"], d["weights"])
        bases.append((ell, dell / hws[j]))
    S_osc = _osc_S(table)
    flow = x @ S_osc.T
    letters = "abcdefgh"[:dim]
    spec = "z" + letters + "," + ",".join("y" + c for c in letters) + "->yz"
    ta = np.einsum(spec, V, *[b[0] for b in bases])
    dta = np.zeros_like(ta)
    for j in range(dim):
        ops = [b[1] if i == j else b[0] for i, b in enumerate(bases)]
        dta += np.einsum(spec, V, *ops) * flow[:, j : j + 1]
    th, th_t = ta[:, 0], dta[:, 0]
    fsx = flow @ _osc_F(table.N)
    fs2x = (flow @ S_osc.T) @ _osc_F(table.N)
    pw = fsx * np.cos(th) + V_d * np.sin(th)
    pw_t = fs2x * np.cos(th) + (V_d * np.cos(th) - fsx * np.sin(th)) * th_t
    vals = np.stack([pw, th, ta[:, 1]], axis=1)
    dvals = np.stack([pw_t, th_t, dta[:, 1]], axis=1)
    return vals, dvals


def _osc_F(N: int) -> np.ndarray:
    """``F`` restricted to the oscillating coordinates: ``[1, 0, 1, 0, ...]``."""
    return np.tile([1.0, 0.0], N)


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
    prefix_odd = (sum(g for g in grids) % 2).ravel() if d > 1 else np.zeros(1, dtype=int)
    C2 = C.reshape(C.shape[0], -1, n)
    rows = []
    for q, po in enumerate(prefix_odd):
        sel = np.arange(ne) if po else np.arange(ne, n)
        rows.append(C2[:, q, sel])
    coeffs = np.concatenate(rows, axis=1)
    return coeffs, prefix_odd.astype(int)


def _osc_S(table: RegulatorTable) -> np.ndarray:
    N = table.N
    S = np.zeros((2 * N, 2 * N))
    for i in range(N):
        S[2 * i, 2 * i + 1] = table.omega[i]
        S[2 * i + 1, 2 * i] = -table.omega[i]
    return S


# ------------------------------------------------------------------- PAPER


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
    seq = qmc.Halton(d=d, scramble=False)
    seq.fast_forward(1)
    return np.asarray(seq.random(n))


def _paper_eval(table: RegulatorTable, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate eq. (14) with the basis (15) and its derivative along ``S xi``.

    ``l_k(x) = prod_{i != k} prod_j (x_j - p_ij) / (p_kj - p_ij)`` in
    log-magnitude and sign form (the products under- and overflow), and
    ``dl_k/dt = l_k sum_{i != k} sum_j (S x)_j / (x_j - p_ij)``.
    """
    pts = table.data["points"]
    V = table.data["values"]
    flow = x @ _osc_S(table).T
    num = x[:, None, :] - pts[None, :, :]  # (e, i, j)
    hit = np.all(np.abs(num) < 1e-13, axis=2)  # evaluation at a collocation point
    rows = np.nonzero(hit.any(axis=1))[0]
    num = np.where(np.abs(num) < 1e-300, 1e-300, num)
    den = pts[:, None, :] - pts[None, :, :]  # (k, i, j)
    idx = np.arange(pts.shape[0])
    den[idx, idx, :] = 1.0
    log_den = np.sum(np.log(np.abs(den)), axis=(1, 2))  # (k,)
    neg_den = np.sum(den < 0, axis=(1, 2))
    log_num = np.log(np.abs(num))  # (e, i, j)
    neg_num = num < 0
    row_log = log_num.sum(axis=2)  # (e, i)
    row_neg = neg_num.sum(axis=2)
    tot_log = row_log.sum(axis=1, keepdims=True)  # (e, 1)
    tot_neg = row_neg.sum(axis=1, keepdims=True)
    lg = tot_log - row_log - log_den[None, :]
    negs = tot_neg - row_neg + neg_den[None, :]
    ell = np.where(negs % 2 == 1, -1.0, 1.0) * np.exp(lg)  # (e, k)
    g = np.einsum("eij,ej->ei", 1.0 / num, flow)  # (e, i)
    dell = ell * (g.sum(axis=1, keepdims=True) - g)
    for e in rows:  # cardinal values; D of eq. (17) is diagonal (see solve_paper)
        k = int(np.argmax(hit[e]))
        ell[e] = 0.0
        ell[e, k] = 1.0
        dell[e] = 0.0
        dell[e, k] = table.data["D_diag"][k]
    return ell @ V.T, dell @ V.T


# ------------------------------------------------------------------ driver


def solve(cfg: Config, model: Model, progress: Any = None) -> RegulatorTable:
    """Solve eq. (10) with the configured method and record its residuals."""
    method = cfg.method
    if method is CollocationMethod.ORBIT:
        table = solve_orbit(cfg, model)
    elif method is CollocationMethod.PAPER:
        table = solve_paper(cfg, model)
    else:
        table = solve_tensor(cfg, model, progress)
    return table
