"""The seabed estimator of the echo-sounder path in the Python reference: the answering
direction, the measurement row ``H(d)`` (the exo-system's ``F exp(S d / V_d)``, damped as
the prediction damps it, and the plane's slope), the exo-state Kalman filter with its
speed scale and the spreading of the corrections
(``bf_answer`` ... ``bf_spread`` of the generated C; :mod:`.reference`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .reference import ReferenceController


def range_ok(c: ReferenceController, r: float) -> bool:
    """A usable range (``bf_range_ok``): finite, in ``(0, range_max)``, within ``altitude_max``."""
    return math.isfinite(r) and 0.0 < r < c.r_max and r <= c.altitude_max


def pitch_ok(c: ReferenceController, pitch: float) -> bool:
    """A usable AHRS pitch (``bf_pitch_ok``): finite, within ``theta_est_max``."""
    return math.isfinite(pitch) and abs(pitch) <= c.theta_est_max


def answer(c: ReferenceController, a: float, slope: float) -> float:
    """Direction of the first echo for the axis at ``a`` (``bf_answer``)."""
    phi = a
    if c.r_half > 0.0:
        phi = -math.atan(slope)
        if phi < a - c.r_half:
            phi = a - c.r_half
        if phi > a + c.r_half:
            phi = a + c.r_half
    return phi


def row(c: ReferenceController, d: float) -> list[float]:
    """``H(d) = F exp((S - lambda V_d I_h) |d| / V_d)``, the harmonics damped as the
    prediction damps them, and the plane's slope ``d`` (``bf_row``; design notes, item 17)."""
    h = [1.0] + [0.0] * (c.n_kf - 1)
    g = math.exp(-(c.damp_m * abs(d)))
    for i, om in enumerate(c.Omega):
        ang = om * d
        h[1 + 2 * i] = g * math.cos(ang)
        h[2 + 2 * i] = g * math.sin(ang)
    if c.tracker:
        h[c.n_xi] = d
    return h


def slope(c: ReferenceController, xi: list[float], d: float) -> float:
    """Seabed slope ``d`` ahead, ``dH(d)/dd xi`` of :func:`row` (``bf_slope``)."""
    sl = 0.0
    hv = 0.0
    for i, om in enumerate(c.Omega):
        ang = om * d
        ca = math.cos(ang)
        sa = math.sin(ang)
        sl = sl + om * (ca * xi[2 + 2 * i] - sa * xi[1 + 2 * i])
        hv = hv + (ca * xi[1 + 2 * i] + sa * xi[2 + 2 * i])
    k = c.damp_m if d > 0.0 else (-c.damp_m if d < 0.0 else 0.0)
    sl = math.exp(-(c.damp_m * abs(d))) * (sl - k * hv)
    return sl + xi[c.n_xi] if c.tracker else sl


def kf_predict(c: ReferenceController) -> None:
    """``xi <- Phi (I + delta dt S) xi`` and the covariance of ``(xi, delta)``, ``g =
    dt S Phi xi`` its Jacobian in ``delta`` (``bf_kf_predict``)."""
    n = c.n_kf
    Phi, P = c.Phi, c.P
    x = [0.0] * n
    y = [0.0] * n
    g = [0.0] * n
    cx = [0.0] * n
    pending = c.corr_left > 0
    for i in range(n):
        acc = 0.0
        acd = 0.0
        acp = 0.0
        for j in range(n):
            acc = acc + Phi[i][j] * c.eta2[j]
            acp = acp + Phi[i][j] * c.p_xs[j]
            if pending:
                acd = acd + Phi[i][j] * c.corr[j]
        x[i] = acc
        y[i] = acd
        cx[i] = acp
    for i, w in enumerate(c.rot_dt):
        a, b = 1 + 2 * i, 2 + 2 * i
        g[a] = w * x[b]
        g[b] = -(w * x[a])
        ya = y[a]
        y[a] = ya + c.spd * (w * y[b])
        y[b] = y[b] - c.spd * (w * ya)
    if c.tracker:
        # the plane: xi_0 gains V_d dt s a period, (1 + delta) of it at the actual speed
        g[0] = (c.V_d * c.dt) * x[c.n_xi]
        y[0] = y[0] + c.spd * ((c.V_d * c.dt) * y[c.n_xi])
    t = [[0.0] * n for _ in range(n)]
    for i in range(n):
        c.eta2[i] = x[i] + c.spd * g[i]
        if pending:
            c.corr[i] = y[i]
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc = acc + Phi[i][k] * P[k * n + j]
            t[i][j] = acc
    pss = c.p_ss
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for k in range(n):
                acc = acc + t[i][k] * Phi[j][k]
            if i == j:
                acc = acc + c.q_dt[i]
            acc = acc + (cx[i] * g[j] + g[i] * cx[j]) + pss * (g[i] * g[j])
            P[i * n + j] = acc
            P[j * n + i] = acc
        c.p_xs[i] = cx[i] + pss * g[i]
    c.p_ss = pss + c.speed_q_dt


def kf_update(c: ReferenceController, ph: list[float], pd: float, nu: float, s: float) -> None:
    """The Kalman update, ``pd = p_xs . H`` (``bf_kf_update``)."""
    n = c.n_kf
    P = c.P
    k = [0.0] * n
    for i in range(n):
        k[i] = ph[i] / s
        c.corr[i] = (c.corr[i] if c.corr_left > 0 else 0.0) + k[i] * nu
    # spread over the actual interval since the last accepted sample (this period
    # included), at most spread_max periods (the slowest ping rate covered)
    left = c.alt_age_steps + 1
    c.corr_left = left if left < c.spread_max else c.spread_max
    ks = pd / s
    sp = c.spd + ks * nu
    if sp > c.speed_max:
        sp = c.speed_max
    if sp < -c.speed_max:
        sp = -c.speed_max
    c.spd = sp
    for i in range(n):
        for j in range(i, n):
            v = P[i * n + j] - ph[i] * k[j]
            if i == j and not v >= c.p_min:
                v = c.p_min
            P[i * n + j] = v
            P[j * n + i] = v
        c.p_xs[i] = c.p_xs[i] - ph[i] * ks
    v = c.p_ss - pd * ks
    c.p_ss = v if v >= 0.0 else 0.0


def p_reset(c: ReferenceController) -> None:
    """``P = diag(P0)``, no correction pending (``bf_p_reset``)."""
    n = c.n_kf
    c.P = [0.0] * (n * n)
    for i in range(n):
        c.P[i * n + i] = c.p0[i]
    c.p_xs = [0.0] * n
    c.p_ss = c.speed_p0
    c.corr_left = 0  # corr is read only while corr_left > 0
    c.nu_last = 0.0
    c.captured = 0  # a new seabed estimate: not yet flown at the target over it
    c.run_n = 0  # the model test's run
    c.run_age0 = 0
    c.run_nu = 0.0


def spread(c: ReferenceController) -> None:
    """One period's share of the pending corrections, then each harmonic projected onto
    the collocation box's half-width ``amp_max`` (``bf_spread``)."""
    if c.corr_left > 0:
        f = 1.0 / float(c.corr_left)
        for i in range(c.n_kf):
            dx = c.corr[i] * f
            c.eta2[i] = c.eta2[i] + dx
            c.corr[i] = c.corr[i] - dx
        c.corr_left -= 1
    # a harmonic of at most amp_max (the collocation box's half-width) stays in the box at
    # every phase: a larger estimate is projected back onto it, the depth below and,
    # where the bound allows, the slope kept (the mean depth takes the difference)
    am = c.amp_max
    for i in range(len(c.Omega)):
        a = c.eta2[1 + 2 * i]
        b = c.eta2[2 + 2 * i]
        if a * a + b * b > am * am:
            if b * b <= am * am:
                an = math.sqrt(am * am - b * b)
                an = -an if a < 0.0 else an
            else:
                an = 0.0
                c.eta2[2 + 2 * i] = am if b > 0.0 else -am
            c.eta2[0] = c.eta2[0] + (a - an)
            c.eta2[1 + 2 * i] = an


def model_test(c: ReferenceController, nu: float, gate: float) -> bool:
    """The seabed model test (``bf_model_test``; docs/seabed-model.md, "Model rejection"):
    a gated echo of innovation ``nu`` (m; the gate holds its dating error) extends the
    run when it agrees with the run's last (the same sign, within ``gate``, m); True when
    the run's independent echoes, ``1 + (m - 1) (1 - a) / (1 + a)`` with
    ``a = exp(-ds / L)`` over its mean spacing, reach ``model_run``."""
    if c.run_n > 0 and nu * c.run_nu > 0.0 and abs(nu - c.run_nu) <= gate:
        c.run_n += 1
    else:
        c.run_n = 1
        c.run_age0 = c.alt_age_steps
    c.run_nu = nu
    n = 1.0
    if c.run_n > 1:
        m1 = float(c.run_n - 1)
        if c.rough_len > 0.0:
            a = math.exp(-((c.V_d * c.dt * float(c.alt_age_steps - c.run_age0))
                           / (m1 * c.rough_len)))
            n = 1.0 + m1 * ((1.0 - a) / (1.0 + a))
        else:
            n = 1.0 + m1
    return n >= float(c.model_run)


def reseed(c: ReferenceController, zpt: float) -> None:
    """The seabed as flat at the echo ``zpt`` (m, rel. ``z_ref``), ``P = P0`` (``bf_reseed``)."""
    c.eta2 = [zpt] + [0.0] * (c.n_kf - 1)
    c._p_reset()
