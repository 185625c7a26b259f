"""Controller parameters: a finished design as the plain data the C templates and the
Python reference share (:func:`controller_params`), and its fingerprint."""

from __future__ import annotations

import importlib.metadata
import math
from typing import Any

import numpy as np

from ...codegen.render import canonical_json, params_digest
from ..config import CollocationMethod
from ..config.parameters import c_comments, constant
from ..design.clearance import THETA_EST_MAX_DEG, clearance_params
from ..design.range_observer import range_params
from ..design.roots import bisect
from ..model import fp_parameters
from ..regulator import parity_coefficients
from .flags import FLAG_DOCS, FLAGS
from .observer import fp_jac_source

#: Members of ``struct bf_controller`` in order: name, C type, length (``None``: a
#: scalar; ``"n_kf"``: the exo-state with the plane's slope, 2N + 2 (2N + 1 without
#: ``seabed.slope_walk``); ``"n_kf2"``: its square; ``"hist2"``: ``2 BF_HIST``) and
#: meaning with units. The template declares the
#: struct from this list, :class:`..reference.ReferenceController` snapshots the same
#: names, and the tests' ctypes mirror of the struct is built from it.
STATE_MEMBERS: tuple[tuple[str, str, int | str | None, str], ...] = (
    ("eta1", "bf_real", 3,
     "[eta_z - z_ref (m; eta_z = depth + h_d), eta_w (m/s), eta_theta (rad)]"),
    ("eta2", "bf_real", "n_kf",
     "exo-state estimate [xi_0 - z_ref (m), xi_1 .. xi_2N (m), the plane's slope s (-)]; "
     "bf_step takes the first BF_N_XI = 2N + 1, s stays 0 there"),
    ("z_ref", "bf_real", None, "reference depth (m)"),
    ("q_prev", "bf_real", None, "previous q_ref (rad/s), input of the vehicle observer"),
    ("z_s_hold", "bf_real", None, "seabed depth - z_ref of the last valid altitude sample (m)"),
    ("depth_last", "bf_real", None, "last valid depth (m, absolute), for re-initialisation"),
    ("z_hold", "bf_real", None, "outage: depth + h_d - z_ref to hold (m)"),
    ("alt_age_steps", "uint32_t", None,
     "control periods since the last valid altitude (saturating)"),
    ("reject_count", "uint32_t", None, "altimeter samples rejected in a row by the gate"),
    ("outage_active", "uint32_t", None,
     "1 while the outage behaviour (climb, hold depth) is on"),
    ("P", "bf_real", "n_kf2",
     "bf_step_range: covariance of the exo-state estimate, row-major (m^2)"),
    ("hist", "bf_real", "hist2",
     "bf_step_range: [depth - z_ref (m), pitch used (rad)] of the last BF_HIST periods"),
    ("hist_head", "uint32_t", None, "bf_step_range: index of the newest history pair"),
    ("corr", "bf_real", "n_kf",
     "bf_step_range: Kalman correction still to apply, spread over a ping period (m)"),
    ("corr_left", "uint32_t", None, "bf_step_range: control periods left to spread corr over"),
    ("spd", "bf_real", None,
     "bf_step_range: speed scale delta, the seabed passes at V_d (1 + delta) (-)"),
    ("p_xs", "bf_real", "n_kf", "bf_step_range: covariance of the exo-state and delta (m)"),
    ("p_ss", "bf_real", None, "bf_step_range: variance of delta (-)"),
    ("nu_last", "bf_real", None,
     "bf_step_range: innovation of the last echo the filter took, or of a shallower "
     "gated echo that agrees with the one before (m; < 0: shallower; the clearance layer's)"),
    ("run_nu", "bf_real", None,
     "bf_step_range: innovation of the last gated echo of the current run (m)"),
    ("run_age0", "uint32_t", None,
     "bf_step_range: alt_age_steps at the run's first gated echo (the model test)"),
    ("run_n", "uint32_t", None,
     "bf_step_range: gated echoes in a row whose innovations agree (the model test)"),
    ("captured", "uint32_t", None,
     "bf_step_range: 1 once the vehicle came within e_max of its target over the current "
     "seabed estimate (0 again at a re-seed); before, the unseen-ground dive bound holds"),
    ("q_cmd", "bf_real", None,
     "bf_step_range: the law's command q_r - K_theta eta_theta, low-passed at the autopilot "
     "bandwidth lambda_q (rad/s)"),
)

#: C dimension of each symbolic length of :data:`STATE_MEMBERS`.
_DIM_MACRO = {"n_kf": "BF_N_KF", "n_kf2": "BF_N_KF * BF_N_KF", "hist2": "2 * BF_HIST"}


def member_length(n: int | str | None, n_kf: int, hist: int) -> int:
    """Number of elements of a :data:`STATE_MEMBERS` entry of length ``n`` (1 for a scalar)."""
    if n is None:
        return 1
    return {"n_kf": n_kf, "n_kf2": n_kf * n_kf, "hist2": 2 * hist}.get(str(n), None) or int(n)

#: Schema version of :func:`controller_params`.
PARAMS_SCHEMA = 8
# The compiled-in constants; values, units and reasons: designer/config/parameters.py.
#: Largest valid ``|depth|`` (m); beyond it a depth sample is invalid.
DEPTH_MAX = constant("DEPTH_MAX")
#: Largest ``|state|`` accepted before re-initialisation (m, m/s, rad).
STATE_MAX = constant("STATE_MAX")
#: Distance (m) the estimated depth may move from ``z_ref`` before ``z_ref`` follows.
RECENTER_M = constant("RECENTER_M")
#: Saturation of the altitude-age counter (control periods).
ALT_AGE_CAP = int(constant("ALT_AGE_CAP"))


def chi2_even_quantile(p: float, n: int) -> float:
    """The ``p`` quantile of chi-square with ``2 n`` degrees of freedom, by bisection on
    its closed-form distribution ``1 - exp(-x/2) sum_{k<n} (x/2)^k / k!`` (no scipy: the
    design command does not import ``scipy.stats``)."""
    def cdf(x: float) -> float:
        y = 0.5 * x
        term = 1.0
        acc = 1.0
        for k in range(1, n):
            term = term * y / k
            acc = acc + term
        return 1.0 - math.exp(-y) * acc

    hi = 1.0
    while cdf(hi) < p:
        hi = 2.0 * hi
    return bisect(lambda x: cdf(x) >= p, hi, 0.0)


def capture_params(cfg: Any, N: int, dt: float) -> dict[str, float]:
    """The capture governor's constants (docs/capture.md).

    ``k2``: the confidence ``E / (E + k2 V)`` of the harmonic estimate (``E = |x|^2``,
    ``V`` its variance) is at most 1/2 in ``CAPTURE_CONFIDENCE`` of the periods when the
    estimate is noise alone: then ``E / V`` is chi-square with ``2N`` degrees of freedom
    over ``2N``, so ``k2`` is its ``CAPTURE_CONFIDENCE`` quantile. ``cmd_a``: backward
    Euler of ``q_cmd' = lambda_q (r - q_cmd)`` over ``dt`` (the autopilot's own bandwidth,
    eq. 18: what the vehicle cannot follow is not commanded).
    """
    dof = 2 * int(N)
    k2 = chi2_even_quantile(constant("CAPTURE_CONFIDENCE"), int(N)) / dof
    a = float(cfg.autopilot.lambda_q) * dt
    return {"k2": k2, "cmd_a": a / (1.0 + a)}


def model_test_params() -> dict[str, int]:
    """The seabed model's consistency test (docs/seabed-model.md, "Model rejection").

    ``run``: echoes gated in a row whose innovations agree with each other (the same
    sign, differing by no more than the gate) after which they are taken as the seabed,
    not as outliers, and the estimator is re-seeded on the last: the least ``n`` with
    ``OUTLIER_RATE_MAX^n <= 1 - MODEL_CONFIDENCE`` (the probability that ``n``
    independent outliers come in a row, before asking them to agree). Echoes the
    roughness correlates count as fewer independent ones (``bf_model_test``).
    """
    conf = constant("MODEL_CONFIDENCE")
    rate = constant("OUTLIER_RATE_MAX")
    return {"run": max(1, int(math.ceil(math.log(1.0 - conf) / math.log(rate) - 1e-9)))}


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
    if V.shape != (2,) + (n,) * dim:
        raise ValueError(f"chebyshev table has shape {V.shape}, expected {(2,) + (n,) * dim}")
    coeffs, prefix_odd = parity_coefficients(V, n)
    return {
        "kind": "chebyshev",
        "dim": dim,
        "n_axis": n,
        "n_even": (n + 1) // 2,
        "n_odd": n // 2,
        "size": n**dim,
        "n_coef": int(coeffs.shape[1]),
        "tmp_size": n ** (dim - 1),
        "axis_half_width": _floats(d["axis_half_width"]),
        "nodes": _floats(nodes),
        "weights": _floats(d["weights"]),
        "tol": _hit_tol(nodes),
        # pi_w = (F S x) cos(pi_theta) + V_d sin(pi_theta), eq. (10a), with
        # F S x = sum_i omega_i x[2i + 1] (x = xi_osc, 0-based)
        "omega": _floats(table.omega),
        "V_d": float(d["V_d"]),
        "prefix_odd": [int(v) for v in prefix_odd],
        # [pi_theta, alpha_q] in the even/odd basis, zero half left out
        "values": _floats(coeffs),  # (2, n_coef)
    }


#: Nodes of the plane's table (the regulator table along the first harmonic's slope
#: component alone), Chebyshev points of the second kind over the table's reach.
PLANE_NODES = int(constant("PLANE_NODES"))


def _plane_params(table: dict[str, Any]) -> dict[str, Any]:
    """The regulator table at ``(0, b, 0, ...)``, ``b`` the first harmonic's slope
    component, on :data:`PLANE_NODES` Chebyshev points of ``[-R, R]`` (``R`` where the
    table clamps that component): the feed-forward of a plane of slope ``Omega_1 b``
    that the capture governor passes whole, by barycentric interpolation (one basis,
    not a second table lookup; docs/seabed-model.md, "The plane's slope")."""
    from .table import ReferenceTable  # here: the table module imports numpy only

    ref = ReferenceTable(table)
    reach = float(table["radius"]) if table["kind"] == "orbit" \
        else float(table["axis_half_width"][1])
    j = np.arange(PLANE_NODES)
    nodes = reach * np.cos(np.pi * j / (PLANE_NODES - 1))
    w = (-1.0) ** j
    w[0] *= 0.5
    w[-1] *= 0.5
    x = [0.0] * int(table["dim"])
    vals = []
    for b in nodes:
        x[1] = float(b)
        pw, pth, alpha, _ = ref(list(x))
        vals.append((pw, pth, alpha))
    return {"n": PLANE_NODES, "reach": reach, "nodes": _floats(nodes), "weights": _floats(w),
            "tol": _hit_tol(nodes), "values": _floats(np.asarray(vals).T)}  # (3, n)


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
        (m/s), ``h_d`` (m), ``fp_p`` (the parameters of f_p,
        :data:`bottomfollow.designer.model.FP_PARAMETERS`) and ``fp_jac_c`` (f_p and
        its Jacobian printed as C from the CasADi model), the gains ``K``,
        ``l1 = L1[:, 0]``, ``l2 = L2[:, 1]``, the seabed-observer matrices
        ``M2``, ``m2``, ``dtM2S = dt M2 S``, the limits, the flag bits,
        ``table`` (the regulator lookup table) and ``range`` (the echo-sounder
        path, :func:`bottomfollow.designer.design.range_observer.range_params`) and
        ``c_docs`` (the comment of each C parameter macro, from the table of
        parameters: :func:`bottomfollow.designer.config.parameters.c_comments`).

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
    lim = cfg.limits
    theta_est_max_deg = max(THETA_EST_MAX_DEG, float(lim.theta_max_deg))
    sf = cfg.safety
    theta_env = math.radians(float(lim.theta_max_deg) - float(sf.pitch_margin_deg))
    K = np.asarray(gains.K, dtype=float)
    if sf.depth_error_max is not None:
        e_max = float(sf.depth_error_max)
    elif K[0] != 0.0:
        e_max = float(constant("DEPTH_ERROR_GLIDE_FRACTION") * theta_env * abs(K[2]) / abs(K[0]))
    else:
        e_max = 1.0e6
    outage_ratio = float(sf.outage_s) / dt
    outage_steps = int(round(outage_ratio)) if abs(outage_ratio - round(outage_ratio)) < 1e-9 \
        else int(math.floor(outage_ratio))
    table = _table_params(design.table)
    rng = range_params(cfg, S, dt)
    clr = dict(design.clearance) if design.clearance else clearance_params(cfg, dt)
    clr["gain"] = 2.0 * float(lim.q_max) / float(clr["band_m"])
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
        "fp_p": fp_parameters(cfg),
        "fp_jac_c": fp_jac_source(),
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
        "theta_env_ahrs": math.radians(float(lim.theta_max_deg)
                                       - float(sf.pitch_margin_ahrs_deg)),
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
        "state": [{"name": name, "ctype": ctype,
                   "dim": "" if n is None else _DIM_MACRO.get(str(n), str(n)),
                   "length": member_length(n, int(rng["n_kf"]), int(rng["hist"])),
                   "doc": doc}
                  for name, ctype, n, doc in STATE_MEMBERS],
        "range": rng,
        "clearance": clr,
        "capture": capture_params(cfg, N, dt),
        "model": model_test_params(),
        "flags": dict(FLAGS),
        "flag_docs": dict(FLAG_DOCS),
        "c_docs": c_comments(),
        "table": table,
        "plane": _plane_params(table),
    }


__all__ = ["PARAMS_SCHEMA", "canonical_json", "controller_params", "params_digest"]
