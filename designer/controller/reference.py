"""Controller parameters and the Python reference of the generated C controller.

:func:`controller_params` turns a :class:`designer.design.Design` into plain
data (numbers, nested lists, strings): everything the discrete-time
controller needs. It is the single source of truth shared by
:class:`ReferenceController` (this module) and the C templates
(:mod:`codegen.render`); the SHA-256 of its canonical JSON
(:func:`params_digest`) names the design in every generated file.

:class:`ReferenceController` runs, step for step and in the same order of
floating-point operations, what ``bf_step`` of ``bf_controller.c`` runs, so
that the double build agrees with it to rounding (about 1e-15 relative; the
tests allow 1e-12). It uses only :mod:`math` and :mod:`numpy`, never CasADi.

The discrete-time controller (one call per control period ``dt``)
------------------------------------------------------------------
Signals: ``depth`` (m, positive down), ``altitude`` (m above the seabed),
``altitude_fresh``. The controller's depth channel is ``z_c = depth + h_d``
(design notes, Conventions: after eq. 7 ``z`` means ``z + h_d``) and its seabed channel is
``z_s = depth + altitude``.

1. Depth is valid iff finite and ``|depth| <= depth_max``. If not, the vehicle
   observer runs open loop for this period (its depth innovation is zero),
   which is the same as measuring the predicted ``eta_z+ - h_d``; flag
   ``DEPTH_INVALID``.
2. Vehicle observer, eq. (11a) by backward Euler (Section 5):
   ``G(e) = e - eta1 - dt (f_p(e, q_prev) - l1 (z_c - e_z)) = 0`` solved by
   ``newton_steps`` Newton steps from ``e = eta1`` with the exact Jacobian
   ``I - dt (df_p/de + l1 [1 0 0])`` (3x3 Gaussian elimination with partial
   pivoting). ``q_prev`` is the previous output. The pitch estimate is
   clamped to ``+/- theta_est_max`` (80 deg) after every Newton step, so that
   ``1/cos`` stays bounded.
3. Altitude is valid iff fresh, finite and ``0 < altitude <= altitude_max``.
   A valid sample sets the held seabed depth ``z_s = depth + altitude``
   (``depth`` being the predicted one if the depth was invalid). Without one
   the last valid ``z_s`` is kept: the seabed does not move with the vehicle,
   the altitude does, so holding the altitude would drag the seabed estimate
   along with every depth change between altimeter pings; holding ``z_s``
   keeps the seabed where it was last seen (zero-order hold of the seabed
   channel, which is what the observer (11b) integrates).
4. Seabed observer, eq. (11b) by backward Euler:
   ``eta2+ = M2 eta2 + m2 z_s`` with ``M2 = inv(I - dt (S + l2 F))`` and
   ``m2 = -dt M2 l2``, evaluated in the algebraically identical innovation
   form ``eta2+ = eta2 + (dt M2 S) eta2 + m2 (z_s - F eta2)``, which never
   subtracts two large depths (it matters in single precision).
5. Any state non-finite or beyond ``state_max``: re-initialise from the last
   valid depth and the held seabed depth (``bf_init``), flag ``REINIT``.
6. Depth-like states (``eta_z``, ``xi_0``, held ``z_s``) are stored relative
   to a reference depth ``z_ref`` (set by ``init``); when the estimated depth
   is more than ``recenter_m`` from it, ``z_ref`` moves to it. Bookkeeping
   only: in double it changes nothing beyond rounding, in single precision it
   keeps the rounding of the observers at the scale of metres, not of the
   depth.
7. Law: ``pi_z = F eta2``; ``(pi_w, pi_theta, alpha_q) = table(eta2[1:])``;
   ``q_r = alpha_q + K (eta1 - [pi_z, pi_w, pi_theta])`` (eq. 11c);
   ``u_r = (V_d - eta_w sin eta_theta) / cos eta_theta`` (eq. 13).
8. Safety layer (``[safety]`` of the configuration), which leaves the law
   untouched near the target:
   - the depth error ``eta_z - pi_z`` fed to ``K`` is bounded by ``e_max``
     (far from the target the vehicle glides to it at a bounded pitch);
   - altitude floor: if ``eta_z - z_s - floor_m`` (the measured altitude
     deficit) exceeds that error, it replaces it (capped at ``5 e_max``);
   - off the table (the exo-state estimate clamped), the simpler law of
     Section 5 on the measured seabed: ``pi = [z_s, 0, 0]``, ``alpha_q = 0``;
   - altimeter innovation gate: a seabed depth more than ``gate_m`` from the
     last accepted one is rejected, unless ``gate_max_reject`` were rejected
     in a row; after ``outage_s`` without a valid altitude the law holds a
     depth ``outage_climb_m`` above the depth at the start of the outage, and
     the first valid sample afterwards re-seeds ``eta2``;
   - pitch envelope ``k_env (-theta_env - eta_theta) <= q_r <= k_env
     (theta_env - eta_theta)`` with ``theta_env = theta_max - margin``;
   then ``|q_r| <= q_max``, ``|u_r| <= u_max``; a final guard replaces
   anything still out of range (NaN) by ``q_r = 0``, ``u_r = V_d``.

The echo-sounder path (``bf_init_range`` / ``bf_step_range``, :meth:`init_range`,
:meth:`step_range`; design notes, item 15) shares steps 1, 2 and 5 to 8 and replaces
3 and 4: the depth and the pitch used (the AHRS's, else ``eta_theta``) enter a
history of ``hist`` periods; the exo-state and its covariance are predicted by
``Phi = exp(S dt)``; a valid range (finite, ``0 < r < range_max``) is dated back by
its latency, placed at ``d`` ahead and depth ``z_p + r cos(phi)``
(:mod:`bottomfollow.designer.design.range_observer`), gated at
``max(gate_m, gate_sigmas sqrt(s))`` and used in a Kalman update whose correction
is spread over a ping period; the altitude floor acts on ``F eta2`` less
``floor_sigmas`` standard deviations.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .observer import observer1_step
from .params import STATE_MEMBERS, controller_params


def _basis(x: float, nodes: list[float], wts: list[float], tol: float) -> list[float]:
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
        lr = _basis(r, self.r_nodes, self.r_weights, self.r_tol)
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
        ls = _basis(s, self.s_nodes, self.s_weights, self.s_tol)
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
            lb = _basis(xj / hw, self.nodes, self.weights, self.tol)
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


class ReferenceController:
    """Python reference of the generated C controller (``bf_init``/``bf_step``).

    Depths are held relative to a reference depth ``z_ref`` (m), which follows
    the vehicle in steps of at least ``recenter_m``: the observers then work
    on numbers of a few metres, so single-precision rounding does not grow
    with the depth (at 50 m a float ulp is 4e-6 m, and ``q_ref`` sees it
    through ``K_z``). The frame is exact bookkeeping: every output and every
    absolute estimate (:attr:`state`) is the same as without it, up to
    rounding.

    Parameters
    ----------
    params : dict
        From :func:`controller_params`.

    Attributes
    ----------
    eta1 : list of 3 floats
        Vehicle-state estimate ``[eta_z - z_ref (m), eta_w (m/s), eta_theta
        (rad)]``; ``eta_z`` is the controller's depth channel, depth + ``h_d``.
    eta2 : list of 2N+1 floats
        Exo-state estimate ``[xi_0 - z_ref (m), xi_1 .. xi_2N (m)]``.
    z_ref : float
        Reference depth (m) of ``eta1[0]``, ``eta2[0]`` and ``z_s_hold``.
    q_prev : float
        Previous output ``q_ref`` (rad/s), used by the vehicle observer.
    z_s_hold : float
        Held seabed depth ``depth + altitude - z_ref`` of the last valid sample (m).
    depth_last : float
        Last valid depth (m, absolute), used for re-initialisation.
    alt_age_steps : int
        Control periods since the last valid altitude (saturating).
    """

    #: Field names of :meth:`snapshot`, as the members of ``struct bf_controller``.
    STATE_FIELDS = tuple(m[0] for m in STATE_MEMBERS)

    def __init__(self, params: dict[str, Any]) -> None:
        p = params
        self.params = params
        self.n_xi = int(p["n_xi"])
        self.dt = float(p["dt"])
        self.newton_steps = int(p["newton_steps"])
        self.V_d = float(p["V_d"])
        self.h_d = float(p["h_d"])
        self.fp_p = [float(v) for v in p["fp_p"]]
        self.K = [float(v) for v in p["K"]]
        self.l1 = [float(v) for v in p["l1"]]
        self.F = [float(v) for v in p["F"]]
        self.m2 = [float(v) for v in p["m2"]]
        self.dtM2S = [[float(v) for v in row] for row in p["dtM2S"]]
        self.u_max = float(p["u_max"])
        self.q_max = float(p["q_max"])
        self.theta_max = float(p["theta_max"])
        self.theta_env = float(p["theta_env"])
        self.theta_env_ahrs = float(p["theta_env_ahrs"])
        self.e_max = float(p["e_max"])
        self.gate_m = float(p["gate_m"])
        self.gate_max_reject = int(p["gate_max_reject"])
        self.outage_climb_m = float(p["outage_climb_m"])
        self.floor_m = float(p["floor_m"])
        self.k_env = float(p["k_env"])
        self.theta_est_max = float(p["theta_est_max"])
        self.altitude_max = float(p["altitude_max"])
        self.depth_max = float(p["depth_max"])
        self.state_max = float(p["state_max"])
        self.recenter_m = float(p["recenter_m"])
        self.outage_steps = int(p["alt_outage_steps"])
        self.age_cap = int(p["alt_age_cap"])
        self.flags = dict(p["flags"])
        self.table = ReferenceTable(p["table"])
        r = p["range"]
        self.r_vertical = bool(r["vertical"])
        self.r_mount = float(r["mount"])
        self.r_half = float(r["half_beam"])
        self.r_max = float(r["range_max"])
        self.r_two_over_c = float(r["two_over_c"])
        self.r_delay = float(r["delay"])
        self.hist = int(r["hist"])
        self.Phi = [[float(v) for v in row] for row in r["Phi"]]
        self.q_dt = [float(v) for v in r["q_dt"]]
        self.p0 = [float(v) for v in r["p0"]]
        self.Omega = [float(v) for v in r["Omega"]]
        self.sigma0 = float(r["sigma0"])
        self.sigma_rel = float(r["sigma_rel"])
        self.floor_sigmas = float(r["floor_sigmas"])
        self.gate_sigmas = float(r["gate_sigmas"])
        self.p_min = float(r["p_min"])
        self.spread = int(r["spread"])
        self.corr = [0.0] * self.n_xi
        self.corr_left = 0
        self.sigma_pitch = float(r["sigma_pitch"])
        self.rot_dt = [float(v) for v in r["rot_dt"]]
        self.speed_p0 = float(r["speed_p0"])
        self.speed_q_dt = float(r["speed_q_dt"])
        self.speed_max = float(r["speed_max"])
        self.r_lobe = float(r["sidelobe"])
        self.lobe_reach = float(r["lobe_reach"])
        self.tracker = bool(r["tracker"])
        self.trk_q_dt = [float(v) for v in r["trk_q_dt"]]
        self.trk_p0 = [float(v) for v in r["trk_p0"]]
        self.trk_shrink2 = float(r["trk_shrink2"])
        self.trk = [0.0, 0.0]
        self.trk_p = [0.0, 0.0, 0.0]
        self.trk_corr = [0.0, 0.0]
        self.spd = 0.0
        self.p_xs = [0.0] * self.n_xi
        self.p_ss = 0.0

        self.P = [0.0] * (self.n_xi * self.n_xi)
        self.hist_buf = [0.0] * (2 * self.hist)
        self.hist_head = 0
        self.eta1 = [0.0, 0.0, 0.0]
        self.eta2 = [0.0] * self.n_xi
        self.z_ref = 0.0
        self.q_prev = 0.0
        self.z_s_hold = 0.0
        self.depth_last = 0.0
        self.alt_age_steps = 0
        self.z_hold = 0.0
        self.reject_count = 0
        self.outage_active = 0
        self.init(0.0, math.nan)

    @classmethod
    def from_design(cls, design: Any) -> ReferenceController:
        """Build from a :class:`designer.design.Design`."""
        return cls(controller_params(design))

    # -------------------------------------------------------------- state

    @property
    def state(self) -> np.ndarray:
        """Absolute ``[eta1, eta2]`` (m, m/s, rad), length ``3 + 2N + 1``, as ``bf_get_state``."""
        out = self.eta1 + self.eta2
        out[0] = self.eta1[0] + self.z_ref
        out[3] = self.eta2[0] + self.z_ref
        return np.array(out)

    @property
    def eta1_abs(self) -> list[float]:
        """Absolute vehicle estimate ``[eta_z (m, depth + h_d), eta_w (m/s), eta_theta (rad)]``."""
        return [self.eta1[0] + self.z_ref, self.eta1[1], self.eta1[2]]

    @property
    def eta2_abs(self) -> list[float]:
        """Absolute exo-state estimate ``[xi_0 (m), xi_1 .. xi_2N (m)]``."""
        return [self.eta2[0] + self.z_ref] + self.eta2[1:]

    def seabed_estimate(self) -> float:
        """The seabed observer's output ``F eta2`` as an absolute depth (m), as
        ``bf_seabed_estimate`` (same summation order: bitwise equal in double)."""
        fe = 0.0
        for i in range(self.n_xi):
            fe = fe + self.F[i] * self.eta2[i]
        return fe + self.z_ref

    def snapshot(self) -> dict[str, Any]:
        """The complete state, keyed like the members of ``struct bf_controller``."""
        return {
            "eta1": list(self.eta1),
            "eta2": list(self.eta2),
            "z_ref": self.z_ref,
            "q_prev": self.q_prev,
            "z_s_hold": self.z_s_hold,
            "depth_last": self.depth_last,
            "z_hold": self.z_hold,
            "alt_age_steps": self.alt_age_steps,
            "reject_count": self.reject_count,
            "outage_active": self.outage_active,
            "P": list(self.P),
            "hist": list(self.hist_buf),
            "hist_head": self.hist_head,
            "corr": list(self.corr),
            "corr_left": self.corr_left,
            "spd": self.spd,
            "p_xs": list(self.p_xs),
            "p_ss": self.p_ss,
            "trk": list(self.trk),
            "trk_p": list(self.trk_p),
            "trk_corr": list(self.trk_corr),
        }

    def restore(self, snap: dict[str, Any]) -> None:
        """Set the complete state from :meth:`snapshot` output (or a C struct read)."""
        eta1 = [float(v) for v in snap["eta1"]]
        eta2 = [float(v) for v in snap["eta2"]]
        if len(eta1) != 3 or len(eta2) != self.n_xi:
            raise ValueError("snapshot has the wrong state dimensions")
        self.eta1 = eta1
        self.eta2 = eta2
        self.z_ref = float(snap["z_ref"])
        self.q_prev = float(snap["q_prev"])
        self.z_s_hold = float(snap["z_s_hold"])
        self.depth_last = float(snap["depth_last"])
        self.alt_age_steps = int(snap["alt_age_steps"])
        self.z_hold = float(snap["z_hold"])
        self.reject_count = int(snap["reject_count"])
        self.outage_active = int(snap["outage_active"])
        self.P = [float(v) for v in snap["P"]]
        self.hist_buf = [float(v) for v in snap["hist"]]
        self.hist_head = int(snap["hist_head"])
        self.corr = [float(v) for v in snap["corr"]]
        self.corr_left = int(snap["corr_left"])
        self.spd = float(snap["spd"])
        self.p_xs = [float(v) for v in snap["p_xs"]]
        self.p_ss = float(snap["p_ss"])
        self.trk = [float(v) for v in snap["trk"]]
        self.trk_p = [float(v) for v in snap["trk_p"]]
        self.trk_corr = [float(v) for v in snap["trk_corr"]]
        if len(self.trk) != 2 or len(self.trk_p) != 3 or len(self.trk_corr) != 2:
            raise ValueError("snapshot has the wrong slope-tracker dimensions")
        if len(self.P) != self.n_xi * self.n_xi or len(self.hist_buf) != 2 * self.hist:
            raise ValueError("snapshot has the wrong covariance or history dimensions")

    def _depth_ok(self, depth: float) -> bool:
        return math.isfinite(depth) and abs(depth) <= self.depth_max

    def _alt_ok(self, altitude: float) -> bool:
        return math.isfinite(altitude) and 0.0 < altitude <= self.altitude_max

    def _reset(self) -> None:
        """Observers from ``depth_last`` and ``z_s_hold`` (as ``bf_reset`` in C)."""
        self.eta1 = [(self.depth_last - self.z_ref) + self.h_d, 0.0, 0.0]
        self.eta2 = [self.z_s_hold] + [0.0] * (self.n_xi - 1)
        self.q_prev = 0.0
        self.reject_count = 0
        self.outage_active = 0
        self.z_hold = self.eta1[0]
        self.spd = 0.0
        self._p_reset()
        self.hist_buf = [self.eta1[0] - self.h_d, 0.0] * self.hist
        self.hist_head = 0

    def init(self, depth: float, altitude: float) -> None:
        """Start the observers from the first measurements (``bf_init``).

        Parameters
        ----------
        depth : float
            Depth (m, positive down); NaN/Inf or beyond ``depth_max`` is taken as 0.
        altitude : float
            Altitude (m); if invalid the seabed is assumed ``h_d`` below the
            vehicle and the altitude age starts at the outage time.
        """
        depth = float(depth)
        altitude = float(altitude)
        d = depth if self._depth_ok(depth) else 0.0
        self.depth_last = d
        self.z_ref = d
        if self._alt_ok(altitude):
            self.z_s_hold = altitude
            self.alt_age_steps = 0
        else:
            self.z_s_hold = self.h_d
            self.alt_age_steps = self.outage_steps
        self._reset()

    # --------------------------------------------------------------- step

    def _observer1(self, zc: float, gate: float) -> list[float]:
        """Backward-Euler vehicle observer by Newton (``bf_observer1_step`` in C)."""
        return observer1_step(self.eta1, self.q_prev, zc, gate, self.l1, self.fp_p, self.dt,
                              self.newton_steps, self.theta_est_max)

    def _bounded(self, v: list[float]) -> bool:
        sm = self.state_max
        return all(abs(x) <= sm for x in v)  # False for NaN

    def _age(self) -> None:
        if self.alt_age_steps < self.age_cap:
            self.alt_age_steps += 1

    def _front(self, depth: float) -> tuple[int, bool, float]:
        """Steps 1 and 2 (``bf_front``): depth and the vehicle observer; returns the
        flags, whether to re-initialise, and the depth (relative to ``z_ref``) used."""
        fl = self.flags
        flags = 0
        depth_ok = self._depth_ok(depth)
        if depth_ok:
            self.depth_last = depth
            dz = depth - self.z_ref
            zc = dz + self.h_d
            gate = 1.0
        else:
            flags |= fl["DEPTH_INVALID"]
            dz = 0.0
            zc = 0.0
            gate = 0.0
        e = self._observer1(zc, gate)
        reinit = False
        if self._bounded(e):
            self.eta1 = e
        else:
            reinit = True
        return flags, reinit, (dz if depth_ok else self.eta1[0] - self.h_d)

    def _gate(self, deviation: float, gate: float) -> bool:
        """The innovation gate (``bf_gate``): True (and the altitude aged) if rejected."""
        in_outage = self.alt_age_steps > self.outage_steps
        if (not in_outage) and deviation > gate and self.reject_count < self.gate_max_reject:
            self.reject_count += 1
            self._age()
            return True
        return False

    def _accept(self, z: float) -> None:
        """An accepted seabed sample ``z`` (relative to ``z_ref``) (``bf_accept``)."""
        self.z_s_hold = z
        self.alt_age_steps = 0
        self.reject_count = 0
        self.outage_active = 0

    def _no_sample(self, fresh: int | bool) -> int:
        """No usable sample: invalid (fresh) or stale (``bf_no_sample``)."""
        self._age()
        return int(self.flags["ALT_INVALID"] if fresh else self.flags["ALT_STALE"])

    def _outage(self) -> int:
        """The outage behaviour once the altitude is too old (``bf_outage``)."""
        if self.alt_age_steps > self.outage_steps:
            if not self.outage_active:
                self.outage_active = 1
                self.z_hold = self.eta1[0] - self.outage_climb_m
            return int(self.flags["ALT_OUTAGE"])
        return 0

    def step(self, depth: float, altitude: float, fresh: int | bool) -> tuple[float, float, int]:
        """One control period (``bf_step``).

        Parameters
        ----------
        depth : float
            Depth (m, positive down), sampled every call.
        altitude : float
            Altitude above the seabed (m); used only if ``fresh``.
        fresh : int or bool
            Non-zero when ``altitude`` is a new altimeter sample.

        Returns
        -------
        u_ref : float
            Surge-speed reference (m/s), ``|u_ref| <= u_max``.
        q_ref : float
            Pitch-rate reference (rad/s), ``|q_ref| <= q_max``.
        flags : int
            Bit mask of :data:`FLAGS`.
        """
        depth = float(depth)
        altitude = float(altitude)
        fl = self.flags
        # 1., 2. depth and the vehicle observer
        flags, reinit, depth_used = self._front(depth)
        # 3. altitude: validity, innovation gate, outage
        if fresh and self._alt_ok(altitude):
            cand = depth_used + altitude
            in_outage = self.alt_age_steps > self.outage_steps
            if self._gate(abs(cand - self.z_s_hold), self.gate_m):
                flags |= fl["ALT_OUTLIER"]
            else:
                if in_outage:
                    self.eta2 = [cand] + [0.0] * (self.n_xi - 1)
                self._accept(cand)
        else:
            flags |= self._no_sample(fresh)
        flags |= self._outage()
        # 4. seabed observer (innovation form of eta2+ = M2 eta2 + m2 z_s)
        if not reinit:
            eta2 = self.eta2
            n = self.n_xi
            fe = 0.0
            for i in range(n):
                fe = fe + self.F[i] * eta2[i]
            innov = self.z_s_hold - fe
            new = [0.0] * n
            for i in range(n):
                acc = 0.0
                row = self.dtM2S[i]
                for j in range(n):
                    acc = acc + row[j] * eta2[j]
                acc = acc + self.m2[i] * innov
                new[i] = eta2[i] + acc
            if self._bounded(new):
                self.eta2 = new
            else:
                reinit = True
        return self._back(flags, reinit, False, math.nan)

    # ------------------------------------------------------ echo-sounder path

    def _range_ok(self, r: float) -> bool:
        return math.isfinite(r) and 0.0 < r < self.r_max and r <= self.altitude_max

    def _pitch_ok(self, pitch: float) -> bool:
        return math.isfinite(pitch) and abs(pitch) <= self.theta_est_max

    def _answer(self, a: float, slope: float) -> float:
        """Direction of the first echo for the axis at ``a`` (``bf_answer``)."""
        phi = a
        if self.r_half > 0.0:
            phi = -math.atan(slope)
            if phi < a - self.r_half:
                phi = a - self.r_half
            if phi > a + self.r_half:
                phi = a + self.r_half
        return phi

    def _row(self, d: float) -> list[float]:
        """``H(d) = F exp(S d / V_d)`` (``bf_row``)."""
        h = [1.0] + [0.0] * (self.n_xi - 1)
        for i, om in enumerate(self.Omega):
            ang = om * d
            h[1 + 2 * i] = math.cos(ang)
            h[2 + 2 * i] = math.sin(ang)
        return h

    def _slope(self, xi: list[float], d: float) -> float:
        """Seabed slope ``d`` ahead (``bf_slope``)."""
        sl = 0.0
        for i, om in enumerate(self.Omega):
            ang = om * d
            sl = sl + om * (math.cos(ang) * xi[2 + 2 * i] - math.sin(ang) * xi[1 + 2 * i])
        return sl

    def _kf_predict(self) -> None:
        """``xi <- Phi (I + delta dt S) xi`` and the covariance of ``(xi, delta)``, ``g =
        dt S Phi xi`` its Jacobian in ``delta`` (``bf_kf_predict``)."""
        n = self.n_xi
        Phi, P = self.Phi, self.P
        x = [0.0] * n
        y = [0.0] * n
        g = [0.0] * n
        c = [0.0] * n
        pending = self.corr_left > 0
        for i in range(n):
            acc = 0.0
            acd = 0.0
            acp = 0.0
            for j in range(n):
                acc = acc + Phi[i][j] * self.eta2[j]
                acp = acp + Phi[i][j] * self.p_xs[j]
                if pending:
                    acd = acd + Phi[i][j] * self.corr[j]
            x[i] = acc
            y[i] = acd
            c[i] = acp
        for i, w in enumerate(self.rot_dt):
            a, b = 1 + 2 * i, 2 + 2 * i
            g[a] = w * x[b]
            g[b] = -(w * x[a])
            ya = y[a]
            y[a] = ya + self.spd * (w * y[b])
            y[b] = y[b] - self.spd * (w * ya)
        t = [[0.0] * n for _ in range(n)]
        for i in range(n):
            self.eta2[i] = x[i] + self.spd * g[i]
            if pending:
                self.corr[i] = y[i]
            for j in range(n):
                acc = 0.0
                for k in range(n):
                    acc = acc + Phi[i][k] * P[k * n + j]
                t[i][j] = acc
        pss = self.p_ss
        for i in range(n):
            for j in range(i, n):
                acc = 0.0
                for k in range(n):
                    acc = acc + t[i][k] * Phi[j][k]
                if i == j:
                    acc = acc + self.q_dt[i]
                acc = acc + (c[i] * g[j] + g[i] * c[j]) + pss * (g[i] * g[j])
                P[i * n + j] = acc
                P[j * n + i] = acc
            self.p_xs[i] = c[i] + pss * g[i]
        self.p_ss = pss + self.speed_q_dt

    def _kf_update(self, ph: list[float], pd: float, nu: float, s: float) -> None:
        """The Kalman update, ``pd = p_xs . H`` (``bf_kf_update``)."""
        n = self.n_xi
        P = self.P
        k = [0.0] * n
        for i in range(n):
            k[i] = ph[i] / s
            self.corr[i] = (self.corr[i] if self.corr_left > 0 else 0.0) + k[i] * nu
        self.corr_left = self.spread
        ks = pd / s
        sp = self.spd + ks * nu
        if sp > self.speed_max:
            sp = self.speed_max
        if sp < -self.speed_max:
            sp = -self.speed_max
        self.spd = sp
        for i in range(n):
            for j in range(i, n):
                v = P[i * n + j] - ph[i] * k[j]
                if i == j and not v >= self.p_min:
                    v = self.p_min
                P[i * n + j] = v
                P[j * n + i] = v
            self.p_xs[i] = self.p_xs[i] - ph[i] * ks
        v = self.p_ss - pd * ks
        self.p_ss = v if v >= 0.0 else 0.0

    def _p_reset(self) -> None:
        """``P = diag(P0)``, no correction pending (``bf_p_reset``)."""
        n = self.n_xi
        self.P = [0.0] * (n * n)
        for i in range(n):
            self.P[i * n + i] = self.p0[i]
        self.p_xs = [0.0] * n
        self.p_ss = self.speed_p0
        self.corr_left = 0  # corr and trk_corr are read only while corr_left > 0
        self.trk = [self.eta2[0], 0.0]
        self.trk_p = [self.trk_p0[0], 0.0, self.trk_p0[1]]
        self.trk_corr = [0.0, 0.0]

    def _spread(self) -> None:
        """One period's share of the pending corrections (``bf_spread``)."""
        if self.corr_left > 0:
            f = 1.0 / float(self.corr_left)
            for i in range(self.n_xi):
                dx = self.corr[i] * f
                self.eta2[i] = self.eta2[i] + dx
                self.corr[i] = self.corr[i] - dx
            if self.tracker:
                for i in range(2):
                    dx = self.trk_corr[i] * f
                    self.trk[i] = self.trk[i] + dx
                    self.trk_corr[i] = self.trk_corr[i] - dx
            self.corr_left -= 1

    def _trk_predict(self) -> None:
        """The slope tracker over one period (``bf_trk_predict``)."""
        dx = (self.V_d + self.V_d * self.spd) * self.dt
        pzs = self.trk_p[1]
        pss = self.trk_p[2]
        self.trk[0] = self.trk[0] + dx * self.trk[1]
        if self.corr_left > 0:
            self.trk_corr[0] = self.trk_corr[0] + dx * self.trk_corr[1]
        self.trk_p[0] = self.trk_p[0] + dx * (2.0 * pzs + dx * pss) + self.trk_q_dt[0]
        self.trk_p[1] = pzs + dx * pss
        self.trk_p[2] = pss + self.trk_q_dt[1]

    def _trk_update(self, d: float, z: float, r2: float) -> None:
        """The slope tracker's update with the sample ``z`` placed ``d`` ahead, of
        variance ``r2`` (``bf_trk_update``; before :meth:`_kf_update`)."""
        pending = self.corr_left > 0
        z0 = self.trk[0] + self.trk_corr[0] if pending else self.trk[0]
        s0 = self.trk[1] + self.trk_corr[1] if pending else self.trk[1]
        p = self.trk_p
        a = p[0] + d * p[1]
        b = p[1] + d * p[2]
        s = r2 + (a + d * b)
        nu = z - (z0 + d * s0)
        kz = a / s
        ks = b / s
        self.trk_corr[0] = (self.trk_corr[0] if pending else 0.0) + kz * nu
        self.trk_corr[1] = (self.trk_corr[1] if pending else 0.0) + ks * nu
        v = p[0] - a * kz
        p[0] = v if v >= self.p_min else self.p_min
        p[1] = p[1] - a * ks
        v = p[2] - b * ks
        p[2] = v if v >= self.p_min else self.p_min

    def _reseed(self, zpt: float) -> None:
        self.eta2 = [zpt] + [0.0] * (self.n_xi - 1)
        self._p_reset()

    def init_range(self, depth: float, rng: float, pitch: float) -> None:
        """Start from the first raw range and the AHRS pitch (``bf_init_range``).

        Parameters
        ----------
        depth : float
            Depth (m).
        rng : float
            Range along the beam (m); invalid: as an invalid altitude in :meth:`init`.
        pitch : float
            AHRS pitch (rad, nose up); NaN: none (0 is assumed).
        """
        depth, rng, pitch = float(depth), float(rng), float(pitch)
        th = pitch if self._pitch_ok(pitch) else 0.0
        a = 0.0 if self.r_vertical else th + self.r_mount
        self.init(depth, rng * math.cos(self._answer(a, 0.0)) if self._range_ok(rng) else -1.0)
        self.hist_buf[1::2] = [th] * self.hist

    def step_range(self, depth: float, rng: float, fresh: int | bool, pitch: float
                   ) -> tuple[float, float, int]:
        """One control period with the raw range of the echo sounder (``bf_step_range``).

        Parameters
        ----------
        depth : float
            Depth (m, positive down), sampled every call.
        rng : float
            Range along the beam (m); used only if ``fresh``; 0, NaN or at/beyond the
            maximum range is no return.
        fresh : int or bool
            Non-zero when ``rng`` is a new sample.
        pitch : float
            AHRS pitch (rad, nose up); NaN: none (the estimate ``eta_theta`` is used).

        Returns
        -------
        u_ref, q_ref, flags
            As :meth:`step`.
        """
        depth, rng, pitch = float(depth), float(rng), float(pitch)
        fl = self.flags
        n = self.n_xi
        flags, reinit, depth_used = self._front(depth)
        head = self.hist_head + 1
        if head >= self.hist:
            head = 0
        self.hist_head = head
        self.hist_buf[2 * head] = depth_used
        self.hist_buf[2 * head + 1] = pitch if self._pitch_ok(pitch) else self.eta1[2]
        if not reinit:
            self._kf_predict()
            if self.tracker:
                self._trk_predict()
            self._spread()
        if fresh and self._range_ok(rng):
            lat = self.r_delay + self.r_two_over_c * rng
            kf = lat / self.dt - 1.0e-6
            k = 0
            if kf >= float(self.hist - 1):
                k = self.hist - 1
            elif kf > 0.0:
                k = int(kf)
                if float(k) < kf:
                    k = k + 1
            idx = (head + self.hist - k) % self.hist
            back = (self.V_d + self.V_d * self.spd) * (self.dt * float(k))
            a = 0.0 if self.r_vertical else self.hist_buf[2 * idx + 1] + self.r_mount
            sl = self._slope(self.eta2, rng * math.sin(a) - back)
            phi = self._answer(a, sl)
            if self.r_half > 0.0:
                sl = self._slope(self.eta2, rng * math.sin(phi) - back)
                phi = self._answer(a, sl)
            sphi = math.sin(phi)
            cphi = math.cos(phi)
            d = rng * sphi - back
            zpt = self.hist_buf[2 * idx] + rng * cphi
            h = self._row(d)
            nu = zpt
            for i in range(n):
                nu = nu - h[i] * (self.eta2[i] + self.corr[i] if self.corr_left > 0
                                  else self.eta2[i])
            sig = self.sigma0 + self.sigma_rel * rng
            gp = rng * (abs(sphi) + abs(sl) * cphi) * self.sigma_pitch
            lob = 0.0
            if self.r_lobe > 0.0:
                for psi in (a - self.r_lobe, a + self.r_lobe):
                    nrm = -math.atan(self._slope(self.eta2, rng * math.sin(psi) - back))
                    if abs(psi - nrm) <= self.lobe_reach:
                        dz = rng * (math.cos(psi) - cphi) \
                            - sl * (rng * (math.sin(psi) - sphi))
                        if abs(dz) > lob:
                            lob = abs(dz)
            s = sig * sig + gp * gp + lob * lob
            r2 = s
            ph = [0.0] * n
            pd = 0.0
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc = acc + self.P[i * n + j] * h[j]
                ph[i] = acc
                s = s + h[i] * acc
                pd = pd + self.p_xs[i] * h[i]
            gate = self.gate_sigmas * math.sqrt(s)
            if gate < self.gate_m:
                gate = self.gate_m
            in_outage = self.alt_age_steps > self.outage_steps
            if self._gate(abs(nu), gate):
                flags |= fl["ALT_OUTLIER"]
            else:
                if in_outage:
                    self._reseed(zpt)
                elif not reinit:
                    if self.tracker:
                        self._trk_update(d, zpt, r2)
                    self._kf_update(ph, pd, nu, s)
                self._accept(zpt)
        else:
            flags |= self._no_sample(fresh)
        flags |= self._outage()
        if not reinit and not (self._bounded(self.eta2) and self._bounded(self.P)
                               and self._bounded(self.p_xs)
                               and self._bounded([self.p_ss, self.spd])
                               and self._bounded(self.trk + self.trk_p)
                               and (self.corr_left == 0
                                    or self._bounded(self.corr + self.trk_corr))):
            reinit = True
        return self._back(flags, reinit, True, pitch)

    def _back(self, flags: int, reinit: bool, kf: bool, pitch: float
              ) -> tuple[float, float, int]:
        """Steps 5 to 7 (``bf_back``): re-initialisation, the reference depth, the law;
        the pitch envelope acts on ``pitch`` when it is valid (the AHRS's), else on
        ``eta_theta``."""
        if reinit:
            flags |= self.flags["REINIT"]
            self._reset()
        shift = self.eta1[0] - self.h_d
        if abs(shift) > self.recenter_m:
            new_ref = self.z_ref + shift
            applied = new_ref - self.z_ref
            self.z_ref = new_ref
            self.eta1[0] = self.eta1[0] - applied
            self.eta2[0] = self.eta2[0] - applied
            self.z_s_hold = self.z_s_hold - applied
            self.z_hold = self.z_hold - applied
            self.trk[0] = self.trk[0] - applied
            for i in range(self.hist):
                self.hist_buf[2 * i] = self.hist_buf[2 * i] - applied
        zf = self.z_s_hold
        if kf:
            n = self.n_xi
            fe = 0.0
            var = 0.0
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc = acc + self.P[i * n + j] * self.F[j]
                var = var + self.F[i] * acc
                fe = fe + self.F[i] * self.eta2[i]
            zf = fe - self.floor_sigmas * math.sqrt(var if var > 0.0 else 0.0)
        u, q, flags = self._law(flags, zf, kf, pitch)
        self.q_prev = q
        return u, q, flags

    def _law(self, flags: int, zf: float, kf: bool, pitch: float
             ) -> tuple[float, float, int]:
        fl = self.flags
        eta1 = self.eta1
        eta2 = self.eta2
        if self.outage_active:
            # outage: hold depth z_hold over an assumed flat seabed
            pz, pw, pth, alpha = self.z_hold, 0.0, 0.0, 0.0
        else:
            pz = 0.0
            for i in range(self.n_xi):
                pz = pz + self.F[i] * eta2[i]
            xb = eta2[1:]
            if kf and self.tracker:
                # the slope tracker's slope below the vehicle, on the first harmonic
                sl0 = 0.0
                for i, om in enumerate(self.Omega):
                    sl0 = sl0 + om * eta2[2 + 2 * i]
                st = self.trk[1]
                if self.trk_shrink2 > 0.0:
                    s2 = st * st
                    st = st * (s2 / (s2 + self.trk_shrink2 * self.trk_p[2]))
                xb[1] = xb[1] + (st - sl0) / self.Omega[0]
            pw, pth, alpha, clamped = self.table(xb)
            if clamped:
                flags |= fl["TABLE_CLAMPED"]
                if not kf:
                    # off the table the regulator mappings do not hold: the
                    # simpler law of Section 5 on the measured seabed depth
                    pz, pw, pth, alpha = self.z_s_hold, 0.0, 0.0, 0.0
        K = self.K
        ez = eta1[0] - pz
        if ez > self.e_max:
            ez = self.e_max
            flags |= fl["DEPTH_ERROR_BOUNDED"]
        elif ez < -self.e_max:
            ez = -self.e_max
            flags |= fl["DEPTH_ERROR_BOUNDED"]
        if not self.outage_active:
            # altitude floor: eta_z - z_s = h_d - (estimated altitude)
            deficit = (eta1[0] - zf) - self.floor_m
            if deficit > ez:
                ez = deficit if deficit < 5.0 * self.e_max else 5.0 * self.e_max
                flags |= fl["ALT_FLOOR"]
        q = alpha
        q = q + K[0] * ez
        q = q + K[1] * (eta1[1] - pw)
        q = q + K[2] * (eta1[2] - pth)
        th = eta1[2]
        u = (self.V_d - eta1[1] * math.sin(th)) / math.cos(th)
        up = self.k_env * (self.theta_env - th)
        lo = self.k_env * (-self.theta_env - th)
        if self._pitch_ok(pitch):
            upm = self.k_env * (self.theta_env_ahrs - pitch)
            lom = self.k_env * (-self.theta_env_ahrs - pitch)
            up = upm if upm < up else up
            lo = lom if lom > lo else lo
        if q > up:
            q = up
            flags |= fl["PITCH_ENVELOPE"]
        if q < lo:
            q = lo
            flags |= fl["PITCH_ENVELOPE"]
        qm = self.q_max
        if q > qm:
            q = qm
            flags |= fl["Q_SATURATED"]
        elif q < -qm:
            q = -qm
            flags |= fl["Q_SATURATED"]
        um = self.u_max
        if u > um:
            u = um
            flags |= fl["U_SATURATED"]
        elif u < -um:
            u = -um
            flags |= fl["U_SATURATED"]
        if not (-qm <= q <= qm):
            q = 0.0
            flags |= fl["OUTPUT_GUARD"]
        if not (-um <= u <= um):
            u = self.V_d
            flags |= fl["OUTPUT_GUARD"]
        return u, q, flags
