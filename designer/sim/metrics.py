"""Metrics of a run: the accumulators (same as ``acc`` in the C core) and their summary."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..strictjson import clean
from .layout import M, P
from .runspec import RunSpec


@dataclass
class SimResult:
    """A run: metrics, log, and what was run."""

    metrics: dict[str, Any]
    log: dict[str, np.ndarray]
    controller: str
    backend: str
    seabed: str
    z0: float
    wall_s: float
    warnings: list[str] = field(default_factory=list)
    plant: str = "vertical"
    sensor: str = "ideal"

    def to_json(self) -> dict[str, Any]:
        """The ``simulate --json`` object (``docs/interfaces.md`` keys first)."""
        out = dict(self.metrics)
        out.update({"controller": self.controller, "seabed": self.seabed,
                    "backend": self.backend, "plant": self.plant, "sensor": self.sensor,
                    "z0": self.z0,
                    "wall_s": round(self.wall_s, 4),
                    "warnings": list(self.warnings)})
        cleaned: dict[str, Any] = clean(out)
        return cleaned



def finish_metrics(Mv: np.ndarray, spec: RunSpec, converge_tol: float) -> dict[str, Any]:
    """The metrics dictionary from the accumulators.

    Besides the error and safety figures (package docstring): ``q_ref_rms``
    (rad/s), the RMS of the pitch-rate reference over the control steps in
    ``[t_ss, t_f]``, and ``theta_rms_deg``, the RMS pitch over the plant samples
    in the window (deg); NaN when the run diverged.
    """
    Pv = spec.P
    dt_c = Pv[P["dt_plant"]] * Pv[P["n_sub"]]
    t_f = Pv[P["n_ctrl"]] * dt_c
    m = {k: float(Mv[i]) for k, i in M.items()}
    t_ss = Pv[P["t_ss"]]
    diverged = m["diverged"] > 0
    win = t_f - m["t_win0"] if m["n_win"] > 0 else float("nan")
    e2 = math.sqrt(m["sum_e2"]) if not diverged else float("nan")
    rms = e2 / math.sqrt(win) if win > 0 else float("nan")
    e_inf = m["max_e"] if not diverged else float("nan")
    contact = m["contact"] > 0
    converged = bool(not diverged and not contact and math.isfinite(e_inf)
                     and m["e_end_max"] <= converge_tol)
    return {
        "e_ss_2": e2,
        "e_ss_inf": e_inf,
        "e_ss_rms": rms,
        "t_ss": float(t_ss),
        "t_f": float(t_f),
        "altitude_min": m["alt_min"],
        "theta_max_deg": math.degrees(m["th_max"]),
        "converged": converged,
        "e_ss_mean": m["sum_e"] / win if win > 0 and not diverged else float("nan"),
        "altitude_min_ss": m["alt_min_ss"],
        "theta_max_ss_deg": math.degrees(m["th_max_ss"]),
        "e_end_inf": m["e_end_max"],
        "converge_tol": converge_tol,
        "contact": contact,
        "t_contact": m["t_contact"] if contact else None,
        "diverged": diverged,
        "t_reached": m["t_reached"],
        "x_final": m["x_final"],
        "z_min": m["z_min"],
        "q_saturated_fraction": m["n_qsat"] / max(Pv[P["n_ctrl"]], 1.0),
        "q_ref_activity": m["sum_dq"] / (m["n_dq"] * dt_c) if m["n_dq"] > 0 else float("nan"),
        "flags_or": int(m["flags_or"]),
        "q_ref_rms": math.sqrt(m["sum_q2"] / m["n_q2"]) if m["n_q2"] > 0 and not diverged
        else float("nan"),
        "theta_rms_deg": math.degrees(math.sqrt(m["sum_th2"] / m["n_win"]))
        if m["n_win"] > 0 and not diverged else float("nan"),
        "window": [float(t_ss), float(t_f)],
    }



def _acc_init(Mv: list[float], Pv: np.ndarray) -> None:
    for i in range(len(Mv)):
        Mv[i] = 0.0
    Mv[M["alt_min"]] = math.inf
    Mv[M["alt_min_ss"]] = math.inf
    Mv[M["t_contact"]] = -1.0
    Mv[M["z_min"]] = math.inf


def _acc(Mv: list[float], Pv: np.ndarray, t: float, e: float, alt: float, th: float,
         z: float) -> None:
    """Accumulate the metrics at one plant sample (same as ``acc`` in the C core)."""
    dtp = float(Pv[P["dt_plant"]])
    ath = abs(th)
    if t >= Pv[P["t_ss"]] - 1e-9:
        if Mv[M["in_win"]] > 0.0:
            ep = Mv[M["e_prev"]]
            Mv[M["sum_e2"]] += 0.5 * dtp * (ep * ep + e * e)
            Mv[M["sum_e"]] += 0.5 * dtp * (ep + e)
        else:
            Mv[M["in_win"]] = 1.0
            Mv[M["t_win0"]] = t
        Mv[M["e_prev"]] = e
        Mv[M["n_win"]] += 1.0
        Mv[M["sum_th2"]] += th * th
        if abs(e) > Mv[M["max_e"]]:
            Mv[M["max_e"]] = abs(e)
        if alt < Mv[M["alt_min_ss"]]:
            Mv[M["alt_min_ss"]] = alt
        if ath > Mv[M["th_max_ss"]]:
            Mv[M["th_max_ss"]] = ath
        if t >= Pv[P["t_end"]] - 1e-9 and abs(e) > Mv[M["e_end_max"]]:
            Mv[M["e_end_max"]] = abs(e)
    if alt < Mv[M["alt_min"]]:
        Mv[M["alt_min"]] = alt
    if ath > Mv[M["th_max"]]:
        Mv[M["th_max"]] = ath
    if z < Mv[M["z_min"]]:
        Mv[M["z_min"]] = z
    if alt <= 0.0 and Mv[M["contact"]] == 0.0:
        Mv[M["contact"]] = 1.0
        Mv[M["t_contact"]] = t
