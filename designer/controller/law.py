"""The law and the safety layer of the Python reference: the reference depth, the
floor, the capture governor (docs/capture.md), eq. (11c) and (13), the pitch envelope
(with ``bf_step_range``'s dive bound that keeps the echo in range) and the saturations
(``bf_back``, ``bf_capture`` and the law of the generated C; :mod:`.reference`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from .safety import clearance, clr_cell, clr_row, footprint_pitch
from .table import basis

if TYPE_CHECKING:
    from .reference import ReferenceController


def back(c: ReferenceController, flags: int, reinit: bool, kf: bool, pitch: float
          ) -> tuple[float, float, int]:
    """Steps 5 to 7 (``bf_back``): re-initialisation, the reference depth, the law;
    the pitch envelope acts on ``pitch`` when it is valid (the AHRS's), else on
    ``eta_theta``."""
    if reinit:
        flags |= c.flags["REINIT"]
        c._reset()
    shift = c.eta1[0] - c.h_d
    if abs(shift) > c.recenter_m:
        new_ref = c.z_ref + shift
        applied = new_ref - c.z_ref
        c.z_ref = new_ref
        c.eta1[0] = c.eta1[0] - applied
        c.eta2[0] = c.eta2[0] - applied
        c.z_s_hold = c.z_s_hold - applied
        c.z_hold = c.z_hold - applied
        for i in range(c.hist):
            c.hist_buf[2 * i] = c.hist_buf[2 * i] - applied
    zf = c.z_s_hold
    if kf:
        n = c.n_xi
        m = c.n_kf
        fe = 0.0
        var = 0.0
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc = acc + c.P[i * m + j] * c.F[j]
            var = var + c.F[i] * acc
            fe = fe + c.F[i] * c.eta2[i]
        zf = fe - c.floor_sigmas * math.sqrt(var if var > 0.0 else 0.0)
    u, q, flags = c._law(flags, zf, kf, pitch)
    c.q_prev = q
    return u, q, flags


def plane(c: ReferenceController, b: float) -> tuple[float, float, float]:
    """The regulator table at the first harmonic's slope component ``b`` (m) alone,
    clamped to its reach, by barycentric interpolation of its values on the plane's
    nodes (``bf_plane``; :func:`..params._plane_params`)."""
    r = c.plane_reach
    b = r if b > r else (-r if b < -r else b)
    lb = basis(b, c.plane_nodes, c.plane_weights, c.plane_tol)
    v = c.plane_values
    o0 = 0.0
    o1 = 0.0
    o2 = 0.0
    for j, lj in enumerate(lb):
        o0 = o0 + v[0][j] * lj
        o1 = o1 + v[1][j] * lj
        o2 = o2 + v[2][j] * lj
    return o0, o1, o2


def capture(c: ReferenceController, tv: tuple[float, float, float],
            base: tuple[float, float, float]) -> tuple[float, float, float]:
    """The table's feed-forward ``tv`` beyond the plane's ``base`` scaled by the confidence
    ``E / (E + k2 V)`` of the harmonic estimate (``bf_capture``; docs/capture.md).

    ``E = |xi_1 .. xi_2N|^2`` (m^2), ``V`` the trace of its covariance (m^2), the
    exo-state's ``P``; ``base`` is the table at the plane's slope alone (zero without
    one), which passes whole.
    """
    n = c.n_xi
    m = c.n_kf
    e = 0.0
    v = 0.0
    for i in range(1, n):
        e = e + c.eta2[i] * c.eta2[i]
        v = v + c.P[i * m + i]
    d = e + c.cap_k2 * v
    w = e / d if d > 0.0 else 0.0
    return (base[0] + w * (tv[0] - base[0]), base[1] + w * (tv[1] - base[1]),
            base[2] + w * (tv[2] - base[2]))


def law(c: ReferenceController, flags: int, zf: float, kf: bool, pitch: float
         ) -> tuple[float, float, int]:
    fl = c.flags
    eta1 = c.eta1
    eta2 = c.eta2
    if c.outage_active:
        # outage: hold depth z_hold over an assumed flat seabed
        pz, pw, pth, alpha = c.z_hold, 0.0, 0.0, 0.0
    else:
        pz = 0.0
        for i in range(c.n_xi):
            pz = pz + c.F[i] * eta2[i]
        xb = eta2[1:c.n_xi]
        base = (0.0, 0.0, 0.0)
        if kf and c.tracker:
            # the plane's slope, on the first harmonic's slope component
            st = eta2[c.n_xi]
            if c.trk_shrink2 > 0.0:
                s2 = st * st
                st = st * (s2 / (s2 + c.trk_shrink2 * c.P[c.n_xi * c.n_kf + c.n_xi]))
            st = st / c.Omega[0]
            xb = [eta2[i] + (st if i == 2 else 0.0) for i in range(1, c.n_xi)]
            # the table at the plane alone: the base the governor passes whole
            base = plane(c, st)
        pw, pth, alpha, clamped = c.table(xb)
        if kf:
            pw, pth, alpha = capture(c, (pw, pth, alpha), base)
        if clamped:
            flags |= fl["TABLE_CLAMPED"]
            if not kf:
                # off the table the regulator mappings do not hold: the
                # simpler law of Section 5 on the measured seabed depth
                pz, pw, pth, alpha = c.z_s_hold, 0.0, 0.0, 0.0
    K = c.K
    ez = eta1[0] - pz
    if ez > c.e_max:
        ez = c.e_max
        flags |= fl["DEPTH_ERROR_BOUNDED"]
    elif ez < -c.e_max:
        ez = -c.e_max
        flags |= fl["DEPTH_ERROR_BOUNDED"]
    if not c.outage_active:
        # altitude floor: eta_z - z_s = h_d - (estimated altitude)
        deficit = (eta1[0] - zf) - c.floor_m
        if deficit > ez:
            ez = deficit if deficit < 5.0 * c.e_max else 5.0 * c.e_max
            flags |= fl["ALT_FLOOR"]
    q = alpha
    q = q + K[0] * ez
    q = q + K[1] * (eta1[1] - pw)
    q = q + K[2] * (eta1[2] - pth)
    th = eta1[2]
    if kf:
        # the capture governor: the command part low-passed at the autopilot bandwidth
        r = q - K[2] * th
        c.q_cmd = c.q_cmd + c.cmd_a * (r - c.q_cmd)
        q = K[2] * th + c.q_cmd
    sth = math.sin(th)
    cth = math.cos(th)
    u = (c.V_d - eta1[1] * sth) / cth
    q, flags, thu = clearance(c, q, flags, zf, u, sth, cth, kf, pitch)
    up = c.k_env * (c.theta_env - th)
    lo = c.k_env * (-c.theta_env - th)
    if kf:
        # the unseen ground's pitch bound (safety.clearance)
        lou = c.k_env * (thu - th)
        lo = lou if lou > lo else lo
    if kf and not c.r_vertical and not c.outage_active:
        # the dive keeps the first echo in range (docs/capture.md)
        sl = eta2[c.n_xi] if c.tracker else 0.0
        for i, om in enumerate(c.Omega):
            sl = sl + om * eta2[2 + 2 * i]
        alt = c.h_d - (eta1[0] - pz)
        if not c.captured:
            # the unseen ground: before the capture the nearest ray's footprint stays
            # within (alt - clearance - loss) / slope_top behind the vehicle
            ic, fc = clr_cell(((pitch if c._pitch_ok(pitch) else th) - c.clr_theta0)
                              * c.clr_inv_dth, c.clr_n)
            room = (alt - c.clr_m) - clr_row(c, c.clr_ns - 1, ic, fc)
            lou = c.k_env * (footprint_pitch(c, room, c.clr_top, alt) - th)
            lo = lou if lou > lo else lo
        gam = math.atan(sl) if sl < 0.0 else 0.0  # a falling seabed is not credited
        xr = alt / c.r_max
        if 0.0 < xr < 1.0:
            acc = math.atan2(math.sqrt(1.0 - xr * xr), xr)
            thl = (c.r_keep - gam) - c.r_mount - c.r_half - acc
            thl = thl if thl < 0.0 else 0.0
            lok = c.k_env * (thl - th)
            lo = lok if lok > lo else lo
    if c._pitch_ok(pitch):
        upm = c.k_env * (c.theta_env_ahrs - pitch)
        lom = c.k_env * (-c.theta_env_ahrs - pitch)
        up = upm if upm < up else up
        lo = lom if lom > lo else lo
    if q > up:
        q = up
        flags |= fl["PITCH_ENVELOPE"]
    if q < lo:
        q = lo
        flags |= fl["PITCH_ENVELOPE"]
    qm = c.q_max
    if q > qm:
        q = qm
        flags |= fl["Q_SATURATED"]
    elif q < -qm:
        q = -qm
        flags |= fl["Q_SATURATED"]
    um = c.u_max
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
        u = c.V_d
        flags |= fl["OUTPUT_GUARD"]
    return u, q, flags
