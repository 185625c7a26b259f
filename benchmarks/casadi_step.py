"""The control step of ``bf_step`` written as one CasADi Function (a baseline).

:func:`build_step_function` expresses one control period of
:class:`designer.reference.ReferenceController` with CasADi SX expressions:
depth and altitude validity, the backward-Euler vehicle observer (Newton
steps with the Jacobian from CasADi's algorithmic differentiation and a 3x3
``ca.solve``), the held seabed channel with its innovation gate and the
altitude-outage logic (climb, then hold depth), the seabed observer, the
re-initialisation guard, the moving reference depth, the regulator-table
interpolation (barycentric Lagrange bases with ``ca.if_else`` for node hits,
``atan2``/``fmod`` for the ORBIT phase) and the law with the bounded depth
error, the altitude floor, the fallback off the table, the pitch envelope
and the saturations. Every branch is an
``if_else`` (both sides evaluated, as CasADi does). Status flags are not
computed (``bf_step`` computes them; the baseline is the cheaper for it).

The reference is the specification: :func:`verify` compares the outputs
step by step, and the benchmark does not time a baseline that disagrees.

The Function maps ``(state, meas) -> (state_next, out)`` with

* ``state = [eta1 (3), eta2 (2N+1), z_ref, q_prev, z_s_hold, depth_last,
  alt_age_steps, z_hold, reject_count, outage_active]`` (the members of
  ``struct bf_controller``; counters held as reals),
* ``meas = [depth, altitude, altitude_fresh]``,
* ``out = [u_ref, q_ref]``.

:func:`generate_c` writes it with CasADi's own code generator
(:class:`casadi.CodeGenerator`) for the benchmark driver.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from bottomfollow.designer.controller.reference import ReferenceController

#: Name of the generated step function (and of the file stem).
FUNCTION_NAME = "bf_casadi_step"
#: Name of the generated init function.
INIT_NAME = "bf_casadi_init"
#: Extra state entries after eta1 and eta2.
TAIL = ("z_ref", "q_prev", "z_s_hold", "depth_last", "alt_age_steps", "z_hold",
        "reject_count", "outage_active")


def state_size(params: dict[str, Any]) -> int:
    """Length of the CasADi state vector for these controller parameters."""
    return 3 + int(params["n_xi"]) + len(TAIL)


def state_from_reference(ref: ReferenceController) -> np.ndarray:
    """The CasADi state vector holding the state of a reference controller."""
    return np.array([*ref.eta1, *ref.eta2[:ref.n_xi], *(float(getattr(ref, k)) for k in TAIL)],
                    dtype=float)


def _basis(x: ca.SX, nodes: list[float], wts: list[float], tol: float) -> list[ca.SX]:
    """Barycentric Lagrange basis at ``x``; the cardinal values at a node (as ``bf_basis``)."""
    hits = [ca.fabs(x - nd) < tol for nd in nodes]
    any_hit = hits[0]
    for h in hits[1:]:
        any_hit = ca.logic_or(any_hit, h)
    g = [w / (x - nd) for nd, w in zip(nodes, wts, strict=True)]
    total = g[0]
    for gj in g[1:]:
        total = total + gj
    return [ca.if_else(any_hit, ca.if_else(h, 1.0, 0.0), gj / total)
            for h, gj in zip(hits, g, strict=True)]


def _orbit_table(t: dict[str, Any], a: ca.SX, b: ca.SX) -> tuple[list[ca.SX], ca.SX]:
    """ORBIT table at ``(a, b)``: clamp to the disc, polar coordinates, two bases.

    Returns the three values and the "clamped" condition.
    """
    R = float(t["radius"])
    r0 = ca.sqrt(a * a + b * b)
    clamped = r0 > R
    f = ca.if_else(clamped, R / r0, 1.0)
    a = a * f
    b = b * f
    r = ca.sqrt(a * a + b * b)
    phi = ca.atan2(a, b)
    lr = _basis(r, t["r_nodes"], t["r_weights"], float(t["r_tol"]))
    lr_v = ca.vertcat(*lr)
    phi1 = ca.dot(lr_v, ca.DM(t["phi1"]))
    two_pi = float(t["two_pi"])
    pi = float(t["pi"])
    s = ca.fmod(phi - phi1, two_pi)
    s = ca.if_else(s < 0.0, s + two_pi, s)
    upper = s >= pi
    sign = ca.if_else(upper, -1.0, 1.0)
    s = ca.if_else(upper, s - pi, s)
    ls_v = ca.vertcat(*_basis(s, t["s_nodes"], t["s_weights"], float(t["s_tol"])))
    scale = r * sign if t["scale_by_r"] else sign
    V = np.asarray(t["values"], dtype=float)  # (3, n_r, n_s)
    return [ca.dot(ca.mtimes(ca.DM(V[c]), ls_v), lr_v) * scale for c in range(3)], clamped


def _tensor_table(t: dict[str, Any], x: list[ca.SX]) -> tuple[list[ca.SX], ca.SX]:
    """CHEBYSHEV tensor table: clamp to the box, one even/odd basis per axis, contract last
    axis first; ``pi_w`` by eq. (10a).

    Returns the three values and the "clamped" condition.
    """
    dim = int(t["dim"])
    n = int(t["n_axis"])
    ne = int(t["n_even"])
    bases = []
    xc = []
    clamped: Any = None
    for j in range(dim):
        hw = float(t["axis_half_width"][j])
        out_j = ca.fabs(x[j]) > hw
        clamped = out_j if clamped is None else ca.logic_or(clamped, out_j)
        xj = ca.fmin(ca.fmax(x[j], -hw), hw)
        xc.append(xj)
        lb = _basis(xj / hw, t["nodes"], t["weights"], float(t["tol"]))
        b: list[Any] = [0.0] * n
        for k in range(n // 2):
            b[k] = lb[k] + lb[n - 1 - k]
            b[ne + k] = lb[k] - lb[n - 1 - k]
        if n % 2:
            b[n // 2] = lb[n // 2]
        bases.append(ca.vertcat(*b))
    # the stored coefficients back into a dense (2, n^(dim-1), n) array, zeros included
    coef = np.asarray(t["values"], dtype=float)  # (2, n_coef)
    dense = np.zeros((2, len(t["prefix_odd"]), n))
    pos = 0
    for q, po in enumerate(t["prefix_odd"]):
        sel = np.arange(ne) if po else np.arange(ne, n)
        dense[:, q, sel] = coef[:, pos:pos + sel.size]
        pos += sel.size
    out = []
    for c in range(2):
        buf: Any = ca.DM(dense[c])  # rows: leading indices, columns: last axis
        for ax in range(dim - 1, -1, -1):
            vec = ca.mtimes(buf, bases[ax])  # (m,)
            m = vec.shape[0]
            buf = ca.reshape(vec, n, m // n).T if m > 1 else vec
        out.append(buf)
    th = out[0]
    fsx: Any = 0.0
    for i, om in enumerate(t["omega"]):
        fsx = fsx + float(om) * xc[2 * i + 1]
    pw = fsx * ca.cos(th) + float(t["V_d"]) * ca.sin(th)
    return [pw, th, out[1]], clamped


def build_step_function(params: dict[str, Any]) -> ca.Function:
    """One control period as a CasADi SX Function ``(state, meas) -> (state_next, out)``.

    Parameters
    ----------
    params : dict
        :func:`designer.reference.controller_params` output.
    """
    p = params
    n_xi = int(p["n_xi"])
    dt = float(p["dt"])
    h_d = float(p["h_d"])
    V_d = float(p["V_d"])
    _, c_w, c_ww, c_q = (float(v) for v in p["fp_p"])
    state_max = float(p["state_max"])
    state = ca.SX.sym("state", state_size(p))
    meas = ca.SX.sym("meas", 3)
    eta1 = [state[i] for i in range(3)]
    eta2 = [state[3 + i] for i in range(n_xi)]
    (z_ref, q_prev, z_s_hold, depth_last, age, z_hold, rejects,
     outage) = (state[3 + n_xi + i] for i in range(len(TAIL)))
    depth, altitude, fresh = meas[0], meas[1], meas[2]

    # plant f_p(e, q) and its Jacobian by AD
    e_sym = ca.SX.sym("e", 3)
    q_sym = ca.SX.sym("q")
    w, th = e_sym[1], e_sym[2]
    sec = 1.0 / ca.cos(th)
    tn = ca.sin(th) * sec
    f_expr = ca.vertcat(-V_d * tn + w * sec,
                        c_w * w + c_ww * w * ca.fabs(w) + c_q * (V_d * sec - w * tn) * q_sym,
                        q_sym)
    fp = ca.Function("fp", [e_sym, q_sym], [f_expr, ca.jacobian(f_expr, e_sym)])

    # 1. depth
    depth_ok = ca.fabs(depth) <= float(p["depth_max"])  # false for NaN and Inf
    depth_last_n = ca.if_else(depth_ok, depth, depth_last)
    dz = ca.if_else(depth_ok, depth - z_ref, 0.0)
    zc = ca.if_else(depth_ok, dz + h_d, 0.0)
    gate = ca.if_else(depth_ok, 1.0, 0.0)
    # 2. vehicle observer: Newton on the backward-Euler equation
    l1e = gate * ca.DM(p["l1"])
    e1 = ca.vertcat(*eta1)
    e = e1
    thm = float(p["theta_est_max"])
    sel0 = ca.DM([[1.0, 0.0, 0.0]])
    for _ in range(int(p["newton_steps"])):
        f, jf = fp(e, q_prev)
        innov = gate * (zc - e[0])
        G = (e - e1) - dt * (f - l1e * innov)
        A = ca.DM.eye(3) - dt * (jf + ca.mtimes(l1e, sel0))
        e = e - ca.solve(A, G)
        e = ca.vertcat(e[0], e[1], ca.fmin(ca.fmax(e[2], -thm), thm))

    def bounded(v: Any) -> Any:
        # element by element: fmax would skip a NaN, a comparison does not
        ok = ca.fabs(v[0]) <= state_max
        for i in range(1, v.shape[0]):
            ok = ca.logic_and(ok, ca.fabs(v[i]) <= state_max)
        return ok

    ok1 = bounded(e)
    eta1_n = ca.if_else(ok1, e, e1)
    depth_used = ca.if_else(depth_ok, dz, eta1_n[0] - h_d)
    # 3. altitude: validity, innovation gate, outage
    e2 = ca.vertcat(*eta2)
    alt_ok = ca.logic_and(fresh != 0.0,
                          ca.logic_and(altitude > 0.0, altitude <= float(p["altitude_max"])))
    cand = depth_used + altitude
    in_outage = age > float(p["alt_outage_steps"])
    reject = ca.logic_and(ca.logic_and(alt_ok, ca.logic_not(in_outage)),
                          ca.logic_and(ca.fabs(cand - z_s_hold) > float(p["gate_m"]),
                                       rejects < float(p["gate_max_reject"])))
    accept = ca.logic_and(alt_ok, ca.logic_not(reject))
    zeros_osc = ca.DM.zeros(n_xi - 1)
    e2 = ca.if_else(ca.logic_and(accept, in_outage), ca.vertcat(cand, zeros_osc), e2)
    z_s_n = ca.if_else(accept, cand, z_s_hold)
    cap = float(p["alt_age_cap"])
    age_n = ca.if_else(accept, 0.0, ca.if_else(age < cap, age + 1.0, age))
    rejects_n = ca.if_else(accept, 0.0, ca.if_else(reject, rejects + 1.0, rejects))
    outage_n = ca.if_else(accept, 0.0, outage)
    start_outage = ca.logic_and(age_n > float(p["alt_outage_steps"]), outage_n == 0.0)
    z_hold_n = ca.if_else(start_outage, eta1_n[0] - float(p["outage_climb_m"]), z_hold)
    outage_n = ca.if_else(start_outage, 1.0, outage_n)
    # 4. seabed observer, innovation form
    F = ca.DM(p["F"])
    innov2 = z_s_n - ca.dot(F, e2)
    new2 = e2 + (ca.mtimes(ca.DM(p["dtM2S"]), e2) + ca.DM(p["m2"]) * innov2)
    ok2 = bounded(new2)
    eta2_n = ca.if_else(ca.logic_and(ok1, ok2), new2, e2)
    # 5. re-initialisation
    reinit = ca.logic_not(ca.logic_and(ok1, ok2))
    reset1 = ca.vertcat((depth_last_n - z_ref) + h_d, 0.0, 0.0)
    eta1_n = ca.if_else(reinit, reset1, eta1_n)
    eta2_n = ca.if_else(reinit, ca.vertcat(z_s_n, zeros_osc), eta2_n)
    rejects_n = ca.if_else(reinit, 0.0, rejects_n)
    outage_n = ca.if_else(reinit, 0.0, outage_n)
    z_hold_n = ca.if_else(reinit, eta1_n[0], z_hold_n)
    # 6. moving reference depth
    shift = eta1_n[0] - h_d
    move = ca.fabs(shift) > float(p["recenter_m"])
    new_ref = z_ref + shift
    applied = ca.if_else(move, new_ref - z_ref, 0.0)
    z_ref_n = ca.if_else(move, new_ref, z_ref)
    eta1_n = ca.vertcat(eta1_n[0] - applied, eta1_n[1], eta1_n[2])
    eta2_n = ca.vertcat(eta2_n[0] - applied, eta2_n[1:])
    z_s_n = z_s_n - applied
    z_hold_n = z_hold_n - applied
    # 7. law with the table
    pz = ca.dot(F, eta2_n)
    t = p["table"]
    if t["kind"] == "orbit":
        (pw, pth, alpha), clamped = _orbit_table(t, eta2_n[1], eta2_n[2])
    else:
        (pw, pth, alpha), clamped = _tensor_table(
            t, [eta2_n[1 + i] for i in range(int(t["dim"]))])
    held = outage_n != 0.0  # outage: hold z_hold over an assumed flat seabed
    # off the table: the simpler law on the measured seabed depth
    simple = ca.logic_and(ca.logic_not(held), clamped)
    pz = ca.if_else(held, z_hold_n, ca.if_else(simple, z_s_n, pz))
    flat = ca.logic_or(held, simple)
    pw = ca.if_else(flat, 0.0, pw)
    pth = ca.if_else(flat, 0.0, pth)
    alpha = ca.if_else(flat, 0.0, alpha)
    K = [float(k) for k in p["K"]]
    e_max = float(p["e_max"])
    ez = ca.fmin(ca.fmax(eta1_n[0] - pz, -e_max), e_max)
    if "floor_m" in p:  # altitude floor (not in an outage)
        deficit = (eta1_n[0] - z_s_n) - float(p["floor_m"])
        floor = ca.logic_and(ca.logic_not(held), deficit > ez)
        ez = ca.if_else(floor, ca.fmin(deficit, 5.0 * e_max), ez)
    q = alpha + K[0] * ez + K[1] * (eta1_n[1] - pw) + K[2] * (eta1_n[2] - pth)
    th_n = eta1_n[2]
    u = (V_d - eta1_n[1] * ca.sin(th_n)) / ca.cos(th_n)
    k_env, th_max = float(p["k_env"]), float(p["theta_env"])
    q = ca.fmax(ca.fmin(q, k_env * (th_max - th_n)), k_env * (-th_max - th_n))
    qm, um = float(p["q_max"]), float(p["u_max"])
    q = ca.fmin(ca.fmax(q, -qm), qm)
    u = ca.fmin(ca.fmax(u, -um), um)
    q = ca.if_else(ca.fabs(q) <= qm, q, 0.0)  # final guard (NaN)
    u = ca.if_else(ca.fabs(u) <= um, u, V_d)
    q_prev_n = q
    state_n = ca.vertcat(eta1_n, eta2_n, z_ref_n, q_prev_n, z_s_n, depth_last_n, age_n,
                         z_hold_n, rejects_n, outage_n)
    return ca.Function(FUNCTION_NAME, [state, meas], [state_n, ca.vertcat(u, q)],
                       ["state", "meas"], ["state_next", "out"])


def build_init_function(params: dict[str, Any]) -> ca.Function:
    """``bf_init`` as a CasADi Function ``meas -> state`` (``meas[2]`` is ignored)."""
    p = params
    n_xi = int(p["n_xi"])
    h_d = float(p["h_d"])
    meas = ca.SX.sym("meas", 3)
    depth, altitude = meas[0], meas[1]
    d = ca.if_else(ca.fabs(depth) <= float(p["depth_max"]), depth, 0.0)
    alt_ok = ca.logic_and(altitude > 0.0, altitude <= float(p["altitude_max"]))
    z_s = ca.if_else(alt_ok, altitude, h_d)
    age = ca.if_else(alt_ok, 0.0, float(p["alt_outage_steps"]))
    eta_z = (d - d) + h_d
    state = ca.vertcat(eta_z, 0.0, 0.0, z_s, ca.DM.zeros(n_xi - 1),
                       d, 0.0, z_s, d, age, eta_z, 0.0, 0.0)
    return ca.Function(INIT_NAME, [meas], [state], ["meas"], ["state"])


def verify(params: dict[str, Any], meas: np.ndarray, steps: int = 50) -> float:
    """Largest ``|u, q|`` difference between the CasADi Function and the reference.

    Both start from ``init(meas[0, 0], meas[0, 1])`` and run ``steps`` periods.
    """
    fn = build_step_function(params)
    ref = ReferenceController(params)
    ref.init(float(meas[0, 0]), float(meas[0, 1]))
    x = state_from_reference(ref)
    x0 = np.asarray(build_init_function(params)(meas[0]), dtype=float).ravel()
    worst = float(np.max(np.abs(x0 - x)))
    for k in range(steps):
        d, a, fr = (float(v) for v in meas[k])
        u_ref, q_ref, _ = ref.step(d, a, int(fr))
        x_dm, out = fn(x, [d, a, fr])
        x = np.asarray(x_dm, dtype=float).ravel()
        o = np.asarray(out, dtype=float).ravel()
        worst = max(worst, abs(o[0] - u_ref), abs(o[1] - q_ref))
        if not math.isfinite(worst):
            return math.inf
    return worst


def generate_c(params: dict[str, Any], out_dir: Path) -> Path:
    """Write ``bf_casadi_step.c`` and ``.h`` (the init and step Functions) with
    CasADi's code generator; return the C file."""
    out_dir.mkdir(parents=True, exist_ok=True)
    gen = ca.CodeGenerator(f"{FUNCTION_NAME}.c", {"with_header": True})
    gen.add(build_init_function(params))
    gen.add(build_step_function(params))
    gen.generate(str(out_dir) + "/")
    return out_dir / f"{FUNCTION_NAME}.c"
