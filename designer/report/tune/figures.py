"""The figures of ``bottomfollow tune`` (PNG bytes) and the cut and statistic helpers."""

from __future__ import annotations

import io
import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from ...seabed import Seabed
from ...tune import (
    T_SS_FRACTION,
    TuneResult,
)
from .verdicts import _finite, _flown, _label

_ENDPOINTS = re.compile(r"from \(([^,]+), ([^)]+)\) to \(([^,]+), ([^)]+)\) m grid-local")


def _endpoints(sb: Seabed) -> tuple[float, float, float, float] | None:
    m = _ENDPOINTS.search(sb.source)
    if m is None:
        return None
    x0, y0, x1, y1 = (float(g) for g in m.groups())
    return x0, y0, x1, y1


def _cut_json(sb: Seabed, seed: int) -> dict[str, Any]:
    ends = _endpoints(sb)
    return {"name": sb.name, "seed": seed, "source": sb.source,
            "start_xy": None if ends is None else [ends[0], ends[1]],
            "end_xy": None if ends is None else [ends[2], ends[3]],
            "depth_min": float(np.min(sb.depth)), "depth_max": float(np.max(sb.depth))}


def _stats(values: Sequence[Any]) -> dict[str, Any]:
    a = np.array([float(v) for v in values if _finite(v)])
    if a.size == 0:
        return {"n": 0, "median": None, "p95": None, "max": None}
    return {"n": int(a.size), "median": float(np.median(a)),
            "p95": float(np.percentile(a, 95.0)), "max": float(np.max(a))}


# ---------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> bytes:
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def fig_survey(r: TuneResult) -> bytes:
    """The survey depth with the training and held-out cuts drawn on it."""
    plt = _plt()
    g = r.grid
    ny, nx = g.depth.shape
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    ext = (-0.5 * g.dx, (nx - 0.5) * g.dx, -0.5 * g.dy, (ny - 0.5) * g.dy)
    im = ax.imshow(np.ma.masked_invalid(g.depth), origin="lower", extent=ext,
                   cmap="viridis_r", interpolation="nearest")
    fig.colorbar(im, ax=ax, label="depth (m)")
    for cuts, colour, label in ((r.train, "black", "training cut"),
                                (r.test, "tab:red", "held-out cut")):
        first = True
        for sb in cuts:
            ends = _endpoints(sb)
            if ends is None:
                continue
            ax.plot([ends[0], ends[2]], [ends[1], ends[3]], color=colour, lw=1.6,
                    label=label if first else None)
            ax.plot([ends[0]], [ends[1]], "o", color=colour, ms=3)
            first = False
    ax.set_xlabel("x east (m, grid-local)")
    ax.set_ylabel("y north (m, grid-local)")
    ax.set_title(f"survey: {len(r.train)} training and {len(r.test)} held-out cuts of "
                 f"{r.cut_length_m:g} m (dot = start)", fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_aspect("equal")
    return _png(fig)


def fig_spectrum(r: TuneResult) -> bytes:
    """Depth PSD of the training cuts, the followable band and the chosen harmonics."""
    plt = _plt()
    sp = r.spectrum
    c = r.chosen
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    ax.loglog(sp.k, sp.psd_depth, color="tab:blue", lw=1.2, label="depth PSD (training cuts)")
    bd = r.band
    if bd is not None:
        ax.axvspan(bd.k_low, bd.k_high, color="tab:green", alpha=0.12,
                   label="followable band")
        ax.axvline(bd.k_cutoff, color="tab:green", ls=":", lw=1.0, label="vehicle cutoff")
    for i in range(1, c.N + 1):
        k = 2.0 * math.pi * i / c.T_x
        ax.axvline(k, color="tab:red", ls="--", lw=1.2,
                   label=f"chosen harmonics (T_x = {c.T_x:.3g} m, N = {c.N})" if i == 1
                   else None)
    ax.set_xlabel("wavenumber k (rad/m)")
    ax.set_ylabel("PSD of depth (m^2 per rad/m)")
    ax.set_title("along-track spectrum", fontsize=9)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(True, which="both", alpha=0.3)
    return _png(fig)


def fig_errors(r: TuneResult) -> bytes:
    """e_ss_inf of the regulator and the baselines on the held-out cuts."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    data = []
    keys = _flown(r)
    for ctrl in keys:
        vals = [float(m["e_ss_inf"]) for m in r.test_runs[ctrl] if _finite(m["e_ss_inf"])]
        data.append(vals if vals else [float("nan")])
    ax.boxplot(data, showfliers=False)
    ax.set_xticks(range(1, len(keys) + 1), [_label(c) for c in keys])
    n = len(r.test)
    for k, ctrl in enumerate(keys, start=1):
        ys = [m["e_ss_inf"] for m in r.test_runs[ctrl]]
        xs = [k + 0.25 * ((j + 0.5) / max(n, 1) - 0.5) for j in range(n)]
        ax.plot([x for x, y in zip(xs, ys, strict=True) if _finite(y)],
                [y for y in ys if _finite(y)], "o", ms=4, alpha=0.8)
    ax.set_yscale("log")
    ax.set_ylabel("e_ss_inf (m)")
    ax.set_title(f"held-out cuts ({n}): e_ss_inf on [{T_SS_FRACTION * r.options.t_final:g}, "
                 f"{r.options.t_final:g}] s, sensor {r.sensor}", fontsize=9)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    return _png(fig)


# ---------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------


