"""The closed loop in Python, one plant step at a time (twin of ``csrc/sim_core.c``)."""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from .layout import LOG_COLUMNS, M_FIELDS, M, P
from .metrics import _acc, _acc_init
from .plants import _PyPlant
from .runspec import RunSpec
from .scenario import SimulationError
from .sensors import delay_steps, measure


def run_python(spec: RunSpec, controller: Any) -> tuple[np.ndarray, np.ndarray]:
    """The loop in Python with any controller object (``init``/``step``; see module doc).

    Returns the metric accumulators and the log (rows x ``LOG_COLUMNS``).

    Raises
    ------
    SimulationError
        For the 6-DOF plant, which only the C core has.
    """
    Pv = spec.P
    if Pv[P["plant"]] != 0.0:
        raise SimulationError("the 6-DOF plant runs on the C back end")
    plant = _PyPlant(spec)
    n_ctrl, n_sub, n_alt = (int(Pv[P[k]]) for k in ("n_ctrl", "n_sub", "n_alt"))
    log_every = int(Pv[P["log_every"]])
    dtp = float(Pv[P["dt_plant"]])
    h_d = float(Pv[P["h_d"]])
    z_abort = float(Pv[P["z_abort"]])
    q_sat = float(Pv[P["q_max"]]) * (1.0 - 1e-12)
    s = [float(Pv[P[k]]) for k in ("x0", "z0", "w0", "th0", "u0", "q0")]
    Mv = [0.0] * len(M_FIELDS)
    _acc_init(Mv, Pv)
    zs0 = plant.seabed(s[0])
    _acc(Mv, Pv, 0.0, zs0 - h_d - s[1], zs0 - s[1], s[3], s[1])
    dhi = plant.dist(0.0)
    fh = 1.0 / float(Pv[P["n_sub"]])
    rows: list[list[float]] = []
    uses_pitch = bool(getattr(controller, "uses_pitch", False))
    alt = math.nan
    n_plant = 0
    u_ref = q_ref = 0.0
    diverged = False
    n_depth = int(Pv[P["n_depth"]])
    has_ahrs = Pv[P["sn_ahrs"]] != 0.0
    no_ahrs = Pv[P["sn_no_ahrs"]] != 0.0
    tilt = Pv[P["sn_vertical"]] == 0.0 and spec.controller in ("simple", "pid") and not no_ahrs
    tilted = hasattr(controller, "set_tilt")  # the baselines (sim_core.c)
    ranged = Pv[P["reg_range"]] != 0.0 and hasattr(controller, "step_range")
    pending: deque[tuple[int, float]] = deque()  # (delivery step, range): the ring buffer
    depth = math.nan
    for k in range(n_ctrl):
        tk = (k * n_sub) * dtp
        dlo = dhi
        dhi = plant.dist(((k + 1) * n_sub) * dtp)
        if k % n_depth == 0:
            depth = s[1] + float(spec.noise_depth[k])
        if k % n_alt == 0:  # a ping, delivered after its latency
            val, travel = measure(Pv, spec.seabed, s[0], s[1], s[3], spec.ping[k // n_alt],
                                  float(spec.alt_add[k // n_alt]))
            pending.append((k + delay_steps(Pv, travel), val))
            if k == 0:
                alt = val  # the controller starts from the first ping, undelayed
        fresh = 0
        while pending and pending[0][0] <= k:
            alt = pending.popleft()[1]
            fresh = 1
        pitch_m = s[3] + float(spec.pitch_add[k]) if has_ahrs else s[3]  # the AHRS's pitch
        if uses_pitch:
            controller.set_pitch(pitch_m)
        alt_in = alt
        if tilted:  # the raw range and the beam's tilt: simple and pid check and
            # compensate the range themselves (NaN: no AHRS; 0: the vertical altimeter)
            controller.set_tilt(pitch_m + float(Pv[P["sn_mount"]]) if tilt
                                else (0.0 if Pv[P["sn_vertical"]] != 0.0 else math.nan))
        if ranged:  # the raw range and the AHRS pitch (NaN: none), bf_step_range
            pitch_in = math.nan if no_ahrs else pitch_m
            if k == 0:
                controller.init_range(depth, alt_in, pitch_in)
            out = controller.step_range(depth, alt_in, fresh, pitch_in)
        else:
            if k == 0:
                controller.init(depth, alt_in)
            out = controller.step(depth, alt_in, fresh)
        q_last = q_ref
        u_ref, q_ref = float(out[0]), float(out[1])
        flags = int(out[2]) if len(out) > 2 else 0
        if k > 0 and tk >= Pv[P["t_ss"]] - 1e-9:
            Mv[M["sum_dq"]] += abs(q_ref - q_last)
            Mv[M["n_dq"]] += 1.0
        if tk >= Pv[P["t_ss"]] - 1e-9:
            Mv[M["sum_q2"]] += q_ref * q_ref
            Mv[M["n_q2"]] += 1.0
        Mv[M["flags_or"]] = float(int(Mv[M["flags_or"]]) | flags)
        if abs(q_ref) >= q_sat:
            Mv[M["n_qsat"]] += 1.0
        if log_every and k % log_every == 0:
            zs = plant.seabed(s[0])
            est = controller.seabed_estimate() if hasattr(controller, "seabed_estimate") \
                else math.nan
            rows.append([tk, s[0], s[1], s[2], s[3], s[4], s[5], u_ref, q_ref, zs,
                         zs - h_d - s[1], depth, alt if fresh else math.nan, float(flags),
                         float(est)])
        for j in range(n_sub):
            s = plant.rk4(dtp, s, u_ref, q_ref, dlo, dhi, j * fh, fh)
            n_plant += 1
            t = n_plant * dtp
            if not all(math.isfinite(v) for v in s) or abs(s[1]) > z_abort:
                diverged = True
                break
            zs = plant.seabed(s[0])
            _acc(Mv, Pv, t, zs - h_d - s[1], zs - s[1], s[3], s[1])
        if diverged:
            Mv[M["diverged"]] = 1.0
            break
    Mv[M["t_reached"]] = n_plant * dtp
    Mv[M["x_final"]] = s[0]
    Mv[M["n_steps"]] = float(n_plant)
    log = np.array(rows, dtype=float).reshape(-1, len(LOG_COLUMNS))
    return np.array(Mv), log
