"""Regulator-table interpolation of the Python reference, operation for operation as
``bf_basis``/``bf_table`` of the generated C (:mod:`.reference`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def basis(x: float, nodes: list[float], wts: list[float], tol: float) -> list[float]:
    """Barycentric Lagrange basis at ``x`` (cardinal at a node), as ``bf_basis`` in C."""
    n = len(nodes)
    for j in range(n):
        if abs(x - nodes[j]) < tol:
            out = [0.0] * n
            out[j] = 1.0
            return out
    g = [0.0] * n
    G = 0.0
    for j in range(n):
        g[j] = wts[j] / (x - nodes[j])
        G = G + g[j]
    return [gj / G for gj in g]


class ReferenceTable:
    """Regulator-table interpolation exactly as the generated C does it.

    Parameters
    ----------
    table : dict
        ``controller_params(design)["table"]``.
    """

    def __init__(self, table: dict[str, Any]) -> None:
        self.kind: str = table["kind"]
        self.dim: int = int(table["dim"])
        if self.kind == "orbit":
            self.R = float(table["radius"])
            self.r_nodes = [float(v) for v in table["r_nodes"]]
            self.r_weights = [float(v) for v in table["r_weights"]]
            self.r_tol = float(table["r_tol"])
            self.s_nodes = [float(v) for v in table["s_nodes"]]
            self.s_weights = [float(v) for v in table["s_weights"]]
            self.s_tol = float(table["s_tol"])
            self.phi1 = [float(v) for v in table["phi1"]]
            self.scale_by_r = bool(table["scale_by_r"])
            self.V = np.asarray(table["values"], dtype=float)  # (3, n_r, n_s)
            self.pi = float(table["pi"])
            self.two_pi = float(table["two_pi"])
        elif self.kind == "chebyshev":
            self.n = int(table["n_axis"])
            self.ne = int(table["n_even"])
            self.hw = [float(v) for v in table["axis_half_width"]]
            self.nodes = [float(v) for v in table["nodes"]]
            self.weights = [float(v) for v in table["weights"]]
            self.tol = float(table["tol"])
            self.omega = [float(v) for v in table["omega"]]
            self.V_d = float(table["V_d"])
            self.prefix_odd = [int(v) for v in table["prefix_odd"]]
            self.V = np.asarray(table["values"], dtype=float)  # (2, n_coef), even/odd basis
            # the coefficient runs of the odd and of the even prefixes, gathered once
            po = np.asarray(self.prefix_odd, dtype=bool)
            runs = np.where(po, self.ne, self.n - self.ne)
            pos = np.concatenate([[0], np.cumsum(runs)[:-1]])
            self.q_odd = np.nonzero(po)[0]
            self.q_even = np.nonzero(~po)[0]
            self.V_odd = self.V[:, pos[po][:, None] + np.arange(self.ne)]
            self.V_even = self.V[:, pos[~po][:, None] + np.arange(self.n - self.ne)]
        else:  # pragma: no cover - controller_params never emits another kind
            raise ValueError(f"unknown table kind {self.kind!r}")

    def __call__(self, x: Any) -> tuple[float, float, float, bool]:
        """Interpolate at one exo-state point.

        Parameters
        ----------
        x : sequence of floats, length ``2N``
            Oscillating exo-state ``eta2[1:]`` (m); finite.

        Returns
        -------
        pi_w : float
            Heave-velocity mapping (m/s).
        pi_theta : float
            Pitch mapping (rad).
        alpha_q : float
            Feed-forward pitch rate (rad/s).
        clamped : bool
            Whether ``x`` was outside the table and was clamped to it.
        """
        if self.kind == "orbit":
            return self._orbit(float(x[0]), float(x[1]))
        return self._tensor([float(v) for v in x])

    def _orbit(self, a: float, b: float) -> tuple[float, float, float, bool]:
        R = self.R
        clamped = False
        m = max(abs(a), abs(b))
        if m > R:
            # certainly outside; scale first so that a*a + b*b cannot overflow
            a1 = a / m
            b1 = b / m
            f = R / math.sqrt(a1 * a1 + b1 * b1)
            a = a1 * f
            b = b1 * f
            clamped = True
        else:
            r0 = math.sqrt(a * a + b * b)
            if r0 > R:
                f = R / r0
                a = a * f
                b = b * f
                clamped = True
        r = math.sqrt(a * a + b * b)
        phi = math.atan2(a, b)
        lr = basis(r, self.r_nodes, self.r_weights, self.r_tol)
        phi1 = 0.0
        for k in range(len(lr)):
            phi1 = phi1 + lr[k] * self.phi1[k]
        s = math.fmod(phi - phi1, self.two_pi)
        if s < 0.0:
            s = s + self.two_pi
        sign = 1.0
        if s >= self.pi:
            s = s - self.pi
            sign = -1.0
        ls = basis(s, self.s_nodes, self.s_weights, self.s_tol)
        # contract s, then r; add.accumulate sums left to right like the C loops,
        # so the double results are bitwise identical
        inner = np.add.accumulate(self.V * np.asarray(ls), axis=2)[:, :, -1]
        acc = np.add.accumulate(inner * np.asarray(lr), axis=1)[:, -1]
        scale = r * sign if self.scale_by_r else sign
        return float(acc[0] * scale), float(acc[1] * scale), float(acc[2] * scale), clamped

    def _tensor(self, x: list[float]) -> tuple[float, float, float, bool]:
        clamped = False
        n, ne = self.n, self.ne
        bases = []
        xs = []
        for j in range(self.dim):
            hw = self.hw[j]
            xj = x[j]
            if xj > hw:
                xj = hw
                clamped = True
            elif xj < -hw:
                xj = -hw
                clamped = True
            xs.append(xj)
            lb = basis(xj / hw, self.nodes, self.weights, self.tol)
            # even/odd basis: e_k = l_k + l_{n-1-k} (centre alone), o_k = l_k - l_{n-1-k}
            b = [0.0] * n
            for k in range(n // 2):
                b[k] = lb[k] + lb[n - 1 - k]
                b[ne + k] = lb[k] - lb[n - 1 - k]
            if n % 2:
                b[n // 2] = lb[n // 2]
            bases.append(b)
        # last axis: for each prefix only the coefficients of the other parity are stored
        last = bases[self.dim - 1]
        even_b = np.asarray(last[:ne])
        odd_b = np.asarray(last[ne:])
        buf = np.empty((2, len(self.prefix_odd)))
        buf[:, self.q_odd] = np.add.accumulate(self.V_odd * even_b, axis=2)[:, :, -1]
        buf[:, self.q_even] = np.add.accumulate(self.V_even * odd_b, axis=2)[:, :, -1]
        for j in range(self.dim - 2, -1, -1):  # then the other axes, last first, as in C
            blk = buf.reshape(2, -1, n) * np.asarray(bases[j])
            buf = np.add.accumulate(blk, axis=2)[:, :, -1]
        th = float(buf.reshape(2)[0])
        alpha = float(buf.reshape(2)[1])
        # eq. (10a): pi_w = (F S x) cos(th) + V_d sin(th), F S x = sum_i omega_i x_{2i+1}
        fsx = 0.0
        for i in range(len(self.omega)):
            fsx = fsx + self.omega[i] * xs[2 * i + 1]
        pw = fsx * math.cos(th) + self.V_d * math.sin(th)
        return pw, th, alpha, clamped

    def evaluate(self, xs: Any) -> np.ndarray:
        """Values at many points: ``(m, 2N) -> (m, 3)`` (clamping as in C)."""
        pts = np.atleast_2d(np.asarray(xs, dtype=float))
        return np.array([self(p)[:3] for p in pts])
