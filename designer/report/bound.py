"""The figure of ``bottomfollow bound --out``: the bounds beside the regulator's run."""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from ..bound import BoundResult
from ..config import Config
from ..seabed import Seabed
from ..sim import SimResult


def bound_figure(res: BoundResult, seabed: Seabed, cfg: Config, reg: SimResult | None) -> bytes:
    """PNG: on the window, the seabed and the flown depths (top), and the error
    ``e = z_s(x) - h_d - z`` of the regulator and of each bound (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    V, h_d = cfg.mission.V_d, cfg.mission.h_d
    runs: list[tuple[str, Any, Any, Any]] = []
    if reg is not None:
        t = reg.log["t"]
        keep = t >= reg.metrics["t_ss"] - 1e-9
        runs.append((f"regulator ({reg.metrics['e_ss_rms']:.3g} m rms)", t[keep],
                     reg.log["z"][keep], reg.log["e"][keep]))
    for label, tr in (("full preview", res.full), ("sensor preview", res.sensor)):
        if tr is not None:
            runs.append((f"{label} ({tr.metrics['e_ss_rms']:.3g} m rms)", tr.t, tr.z, tr.e))
    t0 = min(float(r[1][0]) for r in runs)
    t1 = max(float(r[1][-1]) for r in runs)
    tt = np.linspace(t0, t1, 2000)
    zs = np.asarray(seabed.depth_at(V * tt), dtype=float)
    ax1.plot(tt, zs, color="0.3", lw=1.2, label="seabed")
    ax1.plot(tt, zs - h_d, color="0.6", lw=0.8, ls="--", label="target (h_d above)")
    for label, t, z, e in runs:
        ax1.plot(t, z, lw=0.9, label=label)
        ax2.plot(t, e, lw=0.9, label=label)
    ax1.invert_yaxis()
    ax1.set_ylabel("depth (m)")
    ax1.legend(fontsize=8, loc="best")
    ax1.set_title(f"bound on {seabed.name} ({cfg.name})", fontsize=9)
    ax2.axhline(0.0, color="0.5", lw=0.6)
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("e = z_s - h_d - z (m)")
    ax2.legend(fontsize=8, loc="best")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()
