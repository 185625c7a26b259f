"""The vehicle side of the Python reference: depth, the vehicle observer (eq. 11a),
the altimeter gate and the outage (``bf_front``, ``bf_gate``, ``bf_accept``,
``bf_no_sample``, ``bf_outage`` of the generated C; :mod:`.reference`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .observer import observer1_step

if TYPE_CHECKING:
    from .reference import ReferenceController


def observer1(c: ReferenceController, zc: float, gate: float) -> list[float]:
    """Backward-Euler vehicle observer by Newton (``bf_observer1_step`` in C)."""
    return observer1_step(c.eta1, c.q_prev, zc, gate, c.l1, c.fp_p, c.dt,
                          c.newton_steps, c.theta_est_max)


def bounded(c: ReferenceController, v: list[float]) -> bool:
    sm = c.state_max
    return all(abs(x) <= sm for x in v)  # False for NaN


def age(c: ReferenceController) -> None:
    if c.alt_age_steps < c.age_cap:
        c.alt_age_steps += 1


def front(c: ReferenceController, depth: float) -> tuple[int, bool, float]:
    """Steps 1 and 2 (``bf_front``): depth and the vehicle observer; returns the
    flags, whether to re-initialise, and the depth (relative to ``z_ref``) used."""
    fl = c.flags
    flags = 0
    depth_ok = c._depth_ok(depth)
    if depth_ok:
        c.depth_last = depth
        dz = depth - c.z_ref
        zc = dz + c.h_d
        gate = 1.0
    else:
        flags |= fl["DEPTH_INVALID"]
        dz = 0.0
        zc = 0.0
        gate = 0.0
    e = c._observer1(zc, gate)
    reinit = False
    if c._bounded(e):
        c.eta1 = e
    else:
        reinit = True
    return flags, reinit, (dz if depth_ok else c.eta1[0] - c.h_d)


def gate(c: ReferenceController, deviation: float, gate: float) -> bool:
    """The innovation gate (``bf_gate``): True (and the altitude aged) if rejected."""
    in_outage = c.alt_age_steps > c.outage_steps
    if (not in_outage) and deviation > gate and c.reject_count < c.gate_max_reject:
        c.reject_count += 1
        c._age()
        return True
    return False


def accept(c: ReferenceController, z: float) -> None:
    """An accepted seabed sample ``z`` (relative to ``z_ref``) (``bf_accept``)."""
    c.z_s_hold = z
    c.alt_age_steps = 0
    c.reject_count = 0
    c.outage_active = 0


def no_sample(c: ReferenceController, fresh: int | bool) -> int:
    """No usable sample: invalid (fresh) or stale (``bf_no_sample``)."""
    c._age()
    return int(c.flags["ALT_INVALID"] if fresh else c.flags["ALT_STALE"])


def outage(c: ReferenceController) -> int:
    """The outage behaviour once the altitude is too old (``bf_outage``)."""
    if c.alt_age_steps > c.outage_steps:
        if not c.outage_active:
            c.outage_active = 1
            c.z_hold = c.eta1[0] - c.outage_climb_m
        return int(c.flags["ALT_OUTAGE"])
    return 0
