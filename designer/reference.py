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
(NOTES: after eq. 7 ``z`` means ``z + h_d``) and its seabed channel is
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
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import math
from typing import Any

import numpy as np

from designer.config import CollocationMethod

#: Schema version of :func:`controller_params`.
PARAMS_SCHEMA = 1
#: Bound (deg) of the pitch estimate (at least ``limits.theta_max_deg``).
THETA_EST_MAX_DEG = 80.0
#: Largest valid ``|depth|`` (m); beyond it a depth sample is invalid.
DEPTH_MAX = 1.0e4
#: Largest ``|state|`` accepted before re-initialisation (m, m/s, rad).
STATE_MAX = 1.0e6
#: Distance (m) the estimated depth may move from ``z_ref`` before ``z_ref`` follows.
RECENTER_M = 8.0
#: Saturation of the altitude-age counter (control periods).
ALT_AGE_CAP = 2**31 - 1

#: Status bits returned by ``bf_step`` (and :meth:`ReferenceController.step`).
FLAGS: dict[str, int] = {
    "ALT_STALE": 1 << 0,
    "ALT_INVALID": 1 << 1,
    "DEPTH_INVALID": 1 << 2,
    "Q_SATURATED": 1 << 3,
    "U_SATURATED": 1 << 4,
    "PITCH_ENVELOPE": 1 << 5,
    "TABLE_CLAMPED": 1 << 6,
    "REINIT": 1 << 7,
    "ALT_OUTAGE": 1 << 8,
    "BAD_ARGUMENT": 1 << 9,
    "ALT_OUTLIER": 1 << 10,
    "DEPTH_ERROR_BOUNDED": 1 << 11,
    "ALT_FLOOR": 1 << 12,
}

#: One-line meaning of each flag (emitted beside the C ``#define``).
FLAG_DOCS: dict[str, str] = {
    "ALT_STALE": "no new altimeter sample this period (altitude_fresh == 0)",
    "ALT_INVALID": "fresh altitude rejected: NaN/Inf, <= 0 or > altitude_max",
    "DEPTH_INVALID": "depth NaN/Inf or |depth| > depth_max: observer ran open loop",
    "Q_SATURATED": "q_ref limited to +/- q_max",
    "U_SATURATED": "u_ref limited to +/- u_max",
    "PITCH_ENVELOPE": "q_ref limited by the pitch envelope k_env (+/-theta_env - eta_theta)",
    "TABLE_CLAMPED": "exo-state estimate outside the table: simple law on the measured seabed",
    "REINIT": "a state was non-finite or beyond state_max: observers re-initialised",
    "ALT_OUTAGE": "no valid altitude for longer than the outage time: climb, then hold depth",
    "BAD_ARGUMENT": "NULL controller pointer",
    "ALT_OUTLIER": "fresh altitude rejected by the innovation gate (outlier)",
    "DEPTH_ERROR_BOUNDED": "depth error fed to K bounded (capture glide)",
    "ALT_FLOOR": "measured altitude deficit drives K (seabed estimate lags or is off the table)",
}

_F_KEYS = ("K", "l1", "l2", "F")


def _floats(a: Any) -> Any:
    """Nested plain-float lists of an array-like."""
    return np.asarray(a, dtype=float).tolist()


def _hit_tol(nodes: np.ndarray) -> float:
    """Node-coincidence tolerance, exactly as :func:`designer.cheb.basis`."""
    return float(1e-14 * max(1.0, float(np.max(np.abs(nodes)))))


def _table_params(table: Any) -> dict[str, Any]:
    d = table.data
    if table.method is CollocationMethod.ORBIT:
        scale_by_r = "values_over_r" in d
        V = np.asarray(d["values_over_r"] if scale_by_r else d["values"], dtype=float)
        r_nodes = np.asarray(d["r_nodes"], dtype=float)
        s_nodes = np.asarray(d["s_nodes"], dtype=float)
        return {
            "kind": "orbit",
            "dim": 2,
            "radius": float(d["radius"]),
            "n_r": int(r_nodes.size),
            "n_s": int(s_nodes.size),
            "r_nodes": _floats(r_nodes),
            "r_weights": _floats(d["r_weights"]),
            "r_tol": _hit_tol(r_nodes),
            "s_nodes": _floats(s_nodes),
            "s_weights": _floats(d["s_weights"]),
            "s_tol": _hit_tol(s_nodes),
            "phi1": _floats(d["phi1"]),
            "scale_by_r": scale_by_r,
            "values": _floats(V),  # (3, n_r, n_s)
            "pi": math.pi,
            "two_pi": 2.0 * math.pi,
        }
    if table.method is CollocationMethod.PAPER:
        raise ValueError("PAPER (eq. 15) tables are for comparison only and are not generated")
    nodes = np.asarray(d["nodes"], dtype=float)
    n = int(nodes.size)
    dim = 2 * int(table.N)
    V = np.asarray(d["values"], dtype=float)
    if V.shape != (3,) + (n,) * dim:
        raise ValueError(f"chebyshev table has shape {V.shape}, expected {(3,) + (n,) * dim}")
    return {
        "kind": "chebyshev",
        "dim": dim,
        "n_axis": n,
        "size": n**dim,
        "tmp_size": n ** (dim - 1),
        "axis_half_width": _floats(d["axis_half_width"]),
        "nodes": _floats(nodes),
        "weights": _floats(d["weights"]),
        "tol": _hit_tol(nodes),
        "values": _floats(V.reshape(3, -1)),  # (3, n^dim), C order (last axis fastest)
    }


def controller_params(design: Any) -> dict[str, Any]:
    """Everything the discrete-time controller needs, as plain data.

    Parameters
    ----------
    design : designer.design.Design
        A finished design (ORBIT or CHEBYSHEV table).

    Returns
    -------
    dict
        JSON-serialisable: ints, floats, strings, bools and nested lists.
        Units: m, s, m/s, rad, rad/s. Keys include ``dt`` (s), ``V_d``
        (m/s), ``h_d`` (m), the heave coefficients ``c_w = Z_w/m_w`` (1/s),
        ``c_ww = Z_ww/m_w`` (1/m), ``c_q = m_u/m_w`` (-), the gains ``K``,
        ``l1 = L1[:, 0]``, ``l2 = L2[:, 1]``, the seabed-observer matrices
        ``M2``, ``m2``, ``dtM2S = dt M2 S``, the limits, the flag bits and
        ``table`` (the regulator lookup table).

    Raises
    ------
    ValueError
        For a PAPER table, or gains without the block structure of eq. (11)
        (``L1`` must act on the depth innovation only, ``L2`` on the seabed
        innovation only; guaranteed by config validation and by the LQR
        design).
    """
    cfg = design.cfg
    model = design.model
    gains = design.gains
    N = int(cfg.exo.N)
    n_xi = 2 * N + 1
    dt = float(cfg.sampling.dt_control)
    L1 = np.asarray(gains.L1, dtype=float)
    L2 = np.asarray(gains.L2, dtype=float)
    if L1.shape != (3, 2) or L2.shape != (n_xi, 2):
        raise ValueError(f"gain shapes L1 {L1.shape}, L2 {L2.shape} do not match N = {N}")
    if np.any(L1[:, 1] != 0.0) or np.any(L2[:, 0] != 0.0):
        raise ValueError("L1 must have only its first column and L2 only its second (eq. 11)")
    l1 = L1[:, 0]
    l2 = L2[:, 1]
    S = np.asarray(model.S, dtype=float)
    F = np.asarray(model.F, dtype=float)
    M2 = np.linalg.inv(np.eye(n_xi) - dt * (S + np.outer(l2, F)))
    m2 = -dt * (M2 @ l2)
    dtM2S = dt * (M2 @ S)
    v = cfg.vehicle
    lim = cfg.limits
    theta_est_max_deg = max(THETA_EST_MAX_DEG, float(lim.theta_max_deg))
    sf = cfg.safety
    theta_env = math.radians(float(lim.theta_max_deg) - float(sf.pitch_margin_deg))
    K = np.asarray(gains.K, dtype=float)
    if sf.depth_error_max is not None:
        e_max = float(sf.depth_error_max)
    elif K[0] != 0.0:
        e_max = float(0.8 * theta_env * abs(K[2]) / abs(K[0]))
    else:
        e_max = 1.0e6
    outage_ratio = float(sf.outage_s) / dt
    outage_steps = int(round(outage_ratio)) if abs(outage_ratio - round(outage_ratio)) < 1e-9 \
        else int(math.floor(outage_ratio))
    try:
        version = importlib.metadata.version("bottomfollow")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - not installed
        version = "0+unknown"
    return {
        "schema": PARAMS_SCHEMA,
        "version": version,
        "name": str(cfg.name),
        "N": N,
        "n_xi": n_xi,
        "method": design.table.method.value,
        "dt": dt,
        "newton_steps": int(cfg.sampling.newton_steps),
        "V_d": float(cfg.mission.V_d),
        "h_d": float(cfg.mission.h_d),
        "c_w": float(v.Z_w / v.m_w),
        "c_ww": float(v.Z_ww / v.m_w),
        "c_q": float(v.m_u / v.m_w),
        "K": _floats(gains.K),
        "l1": _floats(l1),
        "l2": _floats(l2),
        "F": _floats(F),
        "M2": _floats(M2),
        "m2": _floats(m2),
        "dtM2S": _floats(dtM2S),
        "u_max": float(lim.u_max),
        "q_max": float(lim.q_max),
        "theta_max": math.radians(float(lim.theta_max_deg)),
        "theta_max_deg": float(lim.theta_max_deg),
        "k_env": float(sf.k_env),
        "theta_env": theta_env,
        "e_max": e_max,
        "gate_m": float(sf.gate_m),
        "gate_max_reject": int(sf.gate_max_reject),
        "outage_climb_m": float(sf.outage_climb_m),
        "floor_m": float(sf.floor_m),
        "theta_est_max": math.radians(theta_est_max_deg),
        "altitude_max": float(lim.altitude_max),
        "depth_max": DEPTH_MAX,
        "state_max": STATE_MAX,
        "recenter_m": RECENTER_M,
        "alt_outage_s": float(sf.outage_s),
        "alt_outage_steps": outage_steps,
        "alt_age_cap": ALT_AGE_CAP,
        "flags": dict(FLAGS),
        "flag_docs": dict(FLAG_DOCS),
        "table": _table_params(design.table),
    }


def canonical_json(params: dict[str, Any]) -> str:
    """Canonical JSON of ``params``: sorted keys, no spaces, ``repr`` floats."""
    return json.dumps(params, sort_keys=True, separators=(",", ":"), allow_nan=False)


def params_digest(params: dict[str, Any]) -> str:
    """SHA-256 (hex) of :func:`canonical_json`: the design's fingerprint."""
    return hashlib.sha256(canonical_json(params).encode("utf-8")).hexdigest()


# ------------------------------------------------------------- plant model


def f_p(params: dict[str, Any], x: Any, q: float) -> list[float]:
    """Reduced plant of eq. (7) in closed form (with the NOTES erratum ``m_u/m_w``).

    Parameters
    ----------
    params : dict
        From :func:`controller_params` (uses ``V_d``, ``c_w``, ``c_ww``, ``c_q``).
    x : sequence of 3 floats
        ``[z (m), w (m/s), theta (rad)]``, ``|theta| < 90 deg``.
    q : float
        Pitch rate (rad/s).

    Returns
    -------
    list of 3 floats
        ``[z', w', theta']``: ``z' = -V_d tan th + w / cos th``,
        ``w' = c_w w + c_ww w|w| + c_q (V_d / cos th - w tan th) q``, ``th' = q``.
    """
    f, _ = _fp_jac(float(params["V_d"]), float(params["c_w"]), float(params["c_ww"]),
                   float(params["c_q"]), float(x[1]), float(x[2]), float(q))
    return f


def f_p_jacobian(params: dict[str, Any], x: Any, q: float) -> list[list[float]]:
    """Exact Jacobian ``d f_p / d [z, w, theta]`` of :func:`f_p` (3x3, nested lists)."""
    _, J = _fp_jac(float(params["V_d"]), float(params["c_w"]), float(params["c_ww"]),
                   float(params["c_q"]), float(x[1]), float(x[2]), float(q))
    return J


def _fp_jac(V: float, cw: float, cww: float, cq: float, w: float, th: float,
            q: float) -> tuple[list[float], list[list[float]]]:
    """``f_p`` and its Jacobian; same operations, same order, as ``bf_fp_jac`` in C."""
    c = math.cos(th)
    s = math.sin(th)
    sec = 1.0 / c
    t = s * sec
    aw = abs(w)
    ur = V * sec - w * t
    f0 = -V * t + w * sec
    f1 = cw * w + cww * w * aw + cq * ur * q
    j02 = -V * sec * sec + w * sec * t
    j11 = cw + 2.0 * cww * aw - cq * q * t
    j12 = cq * q * (V * sec * t - w * sec * sec)
    return [f0, f1, q], [[0.0, sec, j02], [0.0, j11, j12], [0.0, 0.0, 0.0]]


def _solve3(A: list[list[float]], b: list[float]) -> list[float] | None:
    """Gaussian elimination with partial pivoting, as ``bf_solve3`` in C.

    Returns ``None`` if a pivot is zero or not finite (the Newton step is then
    skipped).
    """
    M = [A[0][:] + [b[0]], A[1][:] + [b[1]], A[2][:] + [b[2]]]
    for col in range(3):
        piv = col
        best = abs(M[col][col])
        for row in range(col + 1, 3):
            a = abs(M[row][col])
            if a > best:
                best = a
                piv = row
        if not (best > 0.0 and math.isfinite(best)):
            return None
        if piv != col:
            M[col], M[piv] = M[piv], M[col]
        p = M[col][col]
        for row in range(col + 1, 3):
            fac = M[row][col] / p
            for k in range(col, 4):
                M[row][k] = M[row][k] - fac * M[col][k]
    x = [0.0, 0.0, 0.0]
    for row in (2, 1, 0):
        acc = M[row][3]
        for k in range(row + 1, 3):
            acc = acc - M[row][k] * x[k]
        x[row] = acc / M[row][row]
    return x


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
            self.hw = [float(v) for v in table["axis_half_width"]]
            self.nodes = [float(v) for v in table["nodes"]]
            self.weights = [float(v) for v in table["weights"]]
            self.tol = float(table["tol"])
            self.V = np.asarray(table["values"], dtype=float)  # (3, n^dim)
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
        bases = []
        for j in range(self.dim):
            hw = self.hw[j]
            xj = x[j]
            if xj > hw:
                xj = hw
                clamped = True
            elif xj < -hw:
                xj = -hw
                clamped = True
            bases.append(_basis(xj / hw, self.nodes, self.weights, self.tol))
        buf = self.V
        n = self.n
        for j in range(self.dim - 1, -1, -1):  # contract the last axis first, as in C
            blk = buf.reshape(3, -1, n) * np.asarray(bases[j])
            buf = np.add.accumulate(blk, axis=2)[:, :, -1]
        out = buf.reshape(3)
        return float(out[0]), float(out[1]), float(out[2]), clamped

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
    alt_age_s : float
        The same in seconds.
    """

    #: Field names of :meth:`snapshot`, as the members of ``struct bf_controller``.
    STATE_FIELDS = ("eta1", "eta2", "z_ref", "q_prev", "z_s_hold", "depth_last", "alt_age_s",
                    "z_hold", "alt_age_steps", "reject_count", "outage_active")

    def __init__(self, params: dict[str, Any]) -> None:
        p = params
        self.params = params
        self.n_xi = int(p["n_xi"])
        self.dt = float(p["dt"])
        self.newton_steps = int(p["newton_steps"])
        self.V_d = float(p["V_d"])
        self.h_d = float(p["h_d"])
        self.c_w = float(p["c_w"])
        self.c_ww = float(p["c_ww"])
        self.c_q = float(p["c_q"])
        self.K = [float(v) for v in p["K"]]
        self.l1 = [float(v) for v in p["l1"]]
        self.F = [float(v) for v in p["F"]]
        self.m2 = [float(v) for v in p["m2"]]
        self.dtM2S = [[float(v) for v in row] for row in p["dtM2S"]]
        self.u_max = float(p["u_max"])
        self.q_max = float(p["q_max"])
        self.theta_max = float(p["theta_max"])
        self.theta_env = float(p["theta_env"])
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
        self.eta1 = [0.0, 0.0, 0.0]
        self.eta2 = [0.0] * self.n_xi
        self.z_ref = 0.0
        self.q_prev = 0.0
        self.z_s_hold = 0.0
        self.depth_last = 0.0
        self.alt_age_steps = 0
        self.alt_age_s = 0.0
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
            "alt_age_s": self.alt_age_s,
            "z_hold": self.z_hold,
            "alt_age_steps": self.alt_age_steps,
            "reject_count": self.reject_count,
            "outage_active": self.outage_active,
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
        self.alt_age_s = float(snap["alt_age_s"])
        self.alt_age_steps = int(snap["alt_age_steps"])
        self.z_hold = float(snap["z_hold"])
        self.reject_count = int(snap["reject_count"])
        self.outage_active = int(snap["outage_active"])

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
        self.alt_age_s = float(self.alt_age_steps) * self.dt
        self._reset()

    # --------------------------------------------------------------- step

    def _observer1(self, zc: float, gate: float) -> list[float]:
        """Backward-Euler vehicle observer by Newton (``bf_observer1`` in C)."""
        dt = self.dt
        l1 = self.l1
        l1e = [gate * l1[0], gate * l1[1], gate * l1[2]]
        eta = self.eta1
        e = eta[:]
        thm = self.theta_est_max
        for _ in range(self.newton_steps):
            f, Jf = _fp_jac(self.V_d, self.c_w, self.c_ww, self.c_q, e[1], e[2], self.q_prev)
            innov = gate * (zc - e[0])
            G = [(e[i] - eta[i]) - dt * (f[i] - l1e[i] * innov) for i in range(3)]
            A = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
            for i in range(3):
                for j in range(3):
                    jij = Jf[i][j] + l1e[i] if j == 0 else Jf[i][j]
                    A[i][j] = (1.0 if i == j else 0.0) - dt * jij
            d = _solve3(A, G)
            if d is None:
                break
            e = [e[0] - d[0], e[1] - d[1], e[2] - d[2]]
            if e[2] > thm:
                e[2] = thm
            elif e[2] < -thm:
                e[2] = -thm
        return e

    def _bounded(self, v: list[float]) -> bool:
        sm = self.state_max
        return all(abs(x) <= sm for x in v)  # False for NaN

    def _age(self) -> None:
        if self.alt_age_steps < self.age_cap:
            self.alt_age_steps += 1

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
        flags = 0
        h_d = self.h_d
        # 1. depth, relative to z_ref
        depth_ok = self._depth_ok(depth)
        if depth_ok:
            self.depth_last = depth
            dz = depth - self.z_ref
            zc = dz + h_d
            gate = 1.0
        else:
            flags |= fl["DEPTH_INVALID"]
            dz = 0.0
            zc = 0.0
            gate = 0.0
        # 2. vehicle observer
        e = self._observer1(zc, gate)
        reinit = False
        if self._bounded(e):
            self.eta1 = e
        else:
            reinit = True
        depth_used = dz if depth_ok else self.eta1[0] - h_d
        # 3. altitude: validity, innovation gate, outage
        if fresh:
            if self._alt_ok(altitude):
                cand = depth_used + altitude
                in_outage = self.alt_age_steps > self.outage_steps
                jump = abs(cand - self.z_s_hold)
                if (not in_outage) and jump > self.gate_m \
                        and self.reject_count < self.gate_max_reject:
                    flags |= fl["ALT_OUTLIER"]
                    self.reject_count += 1
                    self._age()
                else:
                    if in_outage:
                        self.eta2 = [cand] + [0.0] * (self.n_xi - 1)
                    self.z_s_hold = cand
                    self.alt_age_steps = 0
                    self.reject_count = 0
                    self.outage_active = 0
            else:
                flags |= fl["ALT_INVALID"]
                self._age()
        else:
            flags |= fl["ALT_STALE"]
            self._age()
        if self.alt_age_steps > self.outage_steps:
            flags |= fl["ALT_OUTAGE"]
            if not self.outage_active:
                self.outage_active = 1
                self.z_hold = self.eta1[0] - self.outage_climb_m
        self.alt_age_s = float(self.alt_age_steps) * self.dt
        z_s = self.z_s_hold
        # 4. seabed observer (innovation form of eta2+ = M2 eta2 + m2 z_s)
        if not reinit:
            eta2 = self.eta2
            n = self.n_xi
            fe = 0.0
            for i in range(n):
                fe = fe + self.F[i] * eta2[i]
            innov = z_s - fe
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
        # 5. re-initialisation
        if reinit:
            flags |= fl["REINIT"]
            self._reset()
        # 6. move the reference depth with the vehicle
        shift = self.eta1[0] - h_d
        if abs(shift) > self.recenter_m:
            new_ref = self.z_ref + shift
            applied = new_ref - self.z_ref
            self.z_ref = new_ref
            self.eta1[0] = self.eta1[0] - applied
            self.eta2[0] = self.eta2[0] - applied
            self.z_s_hold = self.z_s_hold - applied
            self.z_hold = self.z_hold - applied
        # 7. law
        u, q, flags = self._law(flags)
        self.q_prev = q
        return u, q, flags

    def _law(self, flags: int) -> tuple[float, float, int]:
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
            pw, pth, alpha, clamped = self.table(eta2[1:])
            if clamped:
                # off the table the regulator mappings do not hold: the
                # simpler law of Section 5 on the measured seabed depth
                flags |= fl["TABLE_CLAMPED"]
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
            deficit = (eta1[0] - self.z_s_hold) - self.floor_m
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
        if not (-um <= u <= um):
            u = self.V_d
        return u, q, flags
