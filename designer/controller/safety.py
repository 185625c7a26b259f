"""The clearance layer of the Python reference (``bf_clearance`` of the generated C).

The model, the table and the guarantee's assumptions are in
:mod:`..design.clearance` (and ``docs/clearance.md``); this is the online part,
operation for operation as the C::

    clr = ((z_low - eta_z) + h_d) - loss(theta, rise) - rise_per_step min(age, outage_steps)
          - unseen - (lat_rise + L |z'|)
    unseen = slope_max h tan(min(ang, theta_est_max)), ang = -(theta + mount) - b > 0
             (bf_step_range with a body-mounted beam and a slope walk; else 0)
    q_ref >= q_max - gain (clr - clearance_m),   gain = 2 q_max / band

with ``z_low`` the floor's seabed (m, relative to ``z_ref``), less the last echo's
innovation where the echo came shallower than predicted (``nu_last < 0``: the estimate
lags or is biased, e.g. by a latency off the design's; also set by the second of two
gated echoes in a row that agree on a shallower seabed), ``theta`` the AHRS pitch
when valid (else ``eta_theta``), ``rise = min(s_u + slope_max, max(s_u, slope_max))``
with ``s_u`` the estimated rise slope below (``-F S eta2 / V_d``) raised ``floor_sigmas``
std, ``loss`` bilinear in the table over the pitch and the rise, and
``z' = -u_r sin(eta_theta) + eta_w cos(eta_theta)`` (eq. 1b on the estimates).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .reference import ReferenceController


def clr_cell(t: float, n: int) -> tuple[int, float]:
    """The table cell of the fractional index ``t`` over ``n`` points, clamped to the table
    (NaN: the first), and the fraction within it (``bf_clr_cell``)."""
    if not t >= 0.0:
        t = 0.0
    if t > float(n - 1):
        t = float(n - 1)
    i = int(t)
    if i > n - 2:
        i = n - 2
    return i, t - float(i)


def clr_row(c: ReferenceController, j: int, i: int, f: float) -> float:
    """The loss table's row ``j`` at the pitch cell ``i``, fraction ``f`` (m; ``bf_clr_row``)."""
    r = c.clr_loss[j]
    return r[i] + f * (r[i + 1] - r[i])


def footprint_pitch(c: ReferenceController, room: float, slope: float, alt: float) -> float:
    """The nose-down pitch (rad) at which the cone's nearest ray lands ``room / slope``
    behind the vehicle over the estimated seabed ``alt`` below it: ground rising at
    ``slope`` from there eats at most ``room`` (m) (``bf_footprint_pitch``; level flight
    with the beam's edge vertical when there is no room)."""
    r = room / (slope * alt) if room > 0.0 and alt > 0.0 else 0.0
    return (-c.r_mount - c.r_half) - math.atan(r)


def clearance(c: ReferenceController, q: float, flags: int, zf: float, u: float, sth: float,
              cth: float, kf: bool, pitch: float) -> tuple[float, int, float]:
    """``q_ref`` raised by the clearance barrier, the flags, and the unseen ground's
    pitch bound (rad; below the pitch estimate's range when none) (``bf_clearance``).

    Parameters
    ----------
    q : float
        The law's ``q_ref`` before the envelope (rad/s).
    zf : float
        Seabed depth below the vehicle, lowered by ``floor_sigmas`` std (m, rel. ``z_ref``).
    u : float
        ``u_r`` of eq. (13) before its saturation (m/s).
    sth, cth : float
        ``sin``, ``cos`` of ``eta_theta``.
    kf : bool
        ``bf_step_range`` (the slope's variance from ``P``); else ``bf_step`` (none).
    pitch : float
        AHRS pitch (rad; NaN: none).
    """
    th = pitch if c._pitch_ok(pitch) else c.eta1[2]
    i, f = clr_cell((th - c.clr_theta0) * c.clr_inv_dth, c.clr_n)
    # the rise ahead: the estimated slope below (raised floor_sigmas std), at most
    # slope_max steeper, and no steeper than the larger of the two
    n = c.n_kf
    ns = c.n_xi  # the plane's slope, when the model has one
    # the plane's slope where it rises ahead (a falling plane is not credited, as in
    # the dive bound), its variance and covariances with the harmonics' always
    sl = (c.eta2[ns] if c.eta2[ns] < 0.0 else 0.0) if c.tracker else 0.0
    vs = c.P[ns * n + ns] if (kf and c.tracker) else 0.0
    for a, om in enumerate(c.Omega):
        sl = sl + om * c.eta2[2 + 2 * a]
        if kf:
            if c.tracker:
                vs = vs + 2.0 * (om * c.P[(2 + 2 * a) * n + ns])
            for b, om2 in enumerate(c.Omega):
                vs = vs + om * (om2 * c.P[(2 + 2 * a) * n + 2 + 2 * b])
    su = c.floor_sigmas * math.sqrt(vs if vs > 0.0 else 0.0) - sl
    rise = su + c.clr_slope
    hi = su if su > c.clr_slope else c.clr_slope
    if hi < rise:
        rise = hi
    j, g = clr_cell((rise - c.clr_slope0) * c.clr_inv_ds, c.clr_ns)
    la = clr_row(c, j, i, f)
    lb = clr_row(c, j + 1, i, f)
    loss = la + g * (lb - la)
    age = c.alt_age_steps if c.alt_age_steps < c.outage_steps else c.outage_steps
    unseen = 0.0
    alt = 0.0
    if kf and not c.r_vertical and c.tracker:
        # the unseen ground (where the seabed model lets the slope walk): nose down,
        # the nearest ray answers alt tan(ang) behind
        ang = -(th + c.r_mount) - c.r_half
        alt = (zf - c.eta1[0]) + c.h_d
        if ang > 0.0 and alt > 0.0:
            ang = ang if ang < c.theta_est_max else c.theta_est_max
            unseen = c.clr_slope * ((alt * math.sin(ang)) / math.cos(ang))
    if c.nu_last < 0.0:
        zf = zf + c.nu_last  # the last echo came shallower than the estimate predicted
    zdot = -(u * sth) + c.eta1[1] * cth
    clr = ((zf - c.eta1[0]) + c.h_d) - loss - c.clr_rise * float(age) \
        - (c.clr_lat_rise + c.clr_lat * math.fabs(zdot))
    thu = -c.theta_est_max - 1.0
    if alt > 0.0:
        # the same inequality solved for the pitch (the unseen ground's pitch bound)
        thu = footprint_pitch(c, (clr - c.clr_m) - c.clr_band, c.clr_slope, alt)
    clr = clr - unseen
    qlo = c.q_max - c.clr_gain * (clr - c.clr_m)
    if qlo > q:
        q = qlo
        flags |= c.flags["CLEARANCE"]
    return q, flags, thu
