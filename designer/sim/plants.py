"""The vertical-plane plant in Python, the twin of ``csrc/plants.c`` (equations: package doc)."""

from __future__ import annotations

import math

import numpy as np

from .layout import NCOMP, P
from .runspec import RunSpec
from .sensors import seabed_depth

# ----------------------------------------------------------- Python loop


def _dist_eval(d: np.ndarray, t: float) -> float:
    v = float(d[0])
    for k in range(NCOMP):
        v += float(d[1 + 3 * k]) * math.sin(float(d[2 + 3 * k]) * t + float(d[3 + 3 * k]))
    return v


class _PyPlant:
    def __init__(self, spec: RunSpec) -> None:
        Pv = spec.P
        self.mu, self.mw = float(Pv[P["m_u"]]), float(Pv[P["m_w"]])
        self.Zw, self.Zww = float(Pv[P["Z_w"]]), float(Pv[P["Z_ww"]])
        self.lu, self.lq = float(Pv[P["lambda_u"]]), float(Pv[P["lambda_q"]])
        self.dist_arr = spec.dist
        self.has_dist = Pv[P["has_dist"]] != 0.0
        self.Pv = Pv
        self.sb_arr = spec.seabed

    def dist(self, t: float) -> list[float]:
        if not self.has_dist:
            return [0.0, 0.0, 0.0]
        return [_dist_eval(self.dist_arr[0], t), _dist_eval(self.dist_arr[1], t),
                _dist_eval(self.dist_arr[2], t)]

    def rhs(self, d: list[float], s: list[float], ur: float, qr: float) -> list[float]:
        _, _, w, th, u, q = s
        c = math.cos(th)
        sn = math.sin(th)
        return [
            u * c + w * sn,
            -u * sn + w * c + d[2],
            (self.mu * u * q + self.Zw * w + self.Zww * w * abs(w)) / self.mw,
            q,
            self.lu * (ur - u) + d[0],
            self.lq * (qr - q) + d[1],
        ]

    def rk4(self, h: float, s: list[float], ur: float, qr: float, lo: list[float],
            hi: list[float], f0: float, fh: float) -> list[float]:
        """One RK4 step; the disturbances are interpolated in the control period
        between ``lo`` and ``hi`` at the fractions ``f0``, ``f0 + fh/2``, ``f0 + fh``."""
        d = [lo[i] + f0 * (hi[i] - lo[i]) for i in range(3)]
        k1 = self.rhs(d, s, ur, qr)
        fm = f0 + 0.5 * fh
        d = [lo[i] + fm * (hi[i] - lo[i]) for i in range(3)]
        k2 = self.rhs(d, [s[i] + 0.5 * h * k1[i] for i in range(6)], ur, qr)
        k3 = self.rhs(d, [s[i] + 0.5 * h * k2[i] for i in range(6)], ur, qr)
        f1 = f0 + fh
        d = [lo[i] + f1 * (hi[i] - lo[i]) for i in range(3)]
        k4 = self.rhs(d, [s[i] + h * k3[i] for i in range(6)], ur, qr)
        return [s[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(6)]

    def seabed(self, x: float) -> float:
        """Seabed depth (m) at along-track ``x`` (m), as the C core's ``seabed_depth``."""
        return seabed_depth(self.Pv, self.sb_arr, x)
