"""The regulator table: its data, its interpolant (one per method) and the residual of eq. (10).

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

(design notes, item 1: ``m_u/m_w``.) Three discretisations are offered
(:mod:`.orbit`, :mod:`.tensor`, :mod:`.paper_basis`), see
:class:`bottomfollow.designer.config.CollocationMethod`. Every one yields a
:class:`RegulatorTable` (the lookup table the C controller interpolates) and
is judged by the same residual of eq. (10), measured on the table's own
interpolant, never on a smoothed ``|w|``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import CollocationMethod, Config
from ..model import Model
from . import cheb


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


def box_shape(N: int) -> np.ndarray:
    """Relative half-widths of the box axes: ``1/i`` for both axes of harmonic ``i``."""
    return np.repeat(1.0 / np.arange(1, N + 1), 2)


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


def _osc_S(table: RegulatorTable) -> np.ndarray:
    N = table.N
    S = np.zeros((2 * N, 2 * N))
    for i in range(N):
        S[2 * i, 2 * i + 1] = table.omega[i]
        S[2 * i + 1, 2 * i] = -table.omega[i]
    return S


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
