"""Regulator residual against grid size, with a PNG plot.

Two sweeps on the default (paper) configuration, ``N = 1``:

* ORBIT (the default method): ``collocation.n_points`` (Lobatto points per
  half-period) from 10 to 30, ``n_radial`` as configured;
* CHEBYSHEV tensor collocation: ``n_points`` (points per axis) from 9 to 21.

Each point solves the regulator equations (10) and measures their residual
with :func:`designer.design.measure_residuals` (``residual_test``: the
max-norm of (10) at the seeded off-grid test points; ``residual_collocation``:
at the collocation points). ``plot`` writes ``regulator_residual.png``
(log y axis).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import Section, fmt_s
from bottomfollow.designer import regulator
from bottomfollow.designer.config import CollocationMethod, Config, default_config
from bottomfollow.designer.design import measure_residuals
from bottomfollow.designer.model import build_model

ORBIT_POINTS = tuple(range(10, 31))
CHEB_POINTS = tuple(range(9, 22))
PLOT_NAME = "regulator_residual.png"


def _with_grid(cfg: Config, method: CollocationMethod, n: int) -> Config:
    coll = dataclasses.replace(cfg.collocation, method=method, n_points=n)
    return dataclasses.replace(cfg, collocation=coll)


def sweep(method: CollocationMethod, points: tuple[int, ...]) -> list[dict[str, Any]]:
    """Solve and measure the residuals for every grid size in ``points``."""
    base = default_config()
    model = build_model(base)
    out = []
    for n in points:
        cfg = _with_grid(base, method, n)
        t0 = time.perf_counter()
        try:
            table = regulator.solve(cfg, model)
            res = measure_residuals(cfg, model, table)
        except regulator.RegulatorError as exc:
            out.append({"n_points": n, "error": str(exc)})
            continue
        out.append({
            "n_points": n,
            "table_values": int(np.asarray(table.data["values"]).size),
            "residual_test": float(res["test"]),
            "residual_collocation": float(res["collocation"]),
            "solve_s": time.perf_counter() - t0,
        })
    return out


def plot(orbit: list[dict[str, Any]], cheb: list[dict[str, Any]], path: Path) -> Path:
    """Residual (m/s or rad/s, max-norm of eq. 10) against grid size, log y axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.5), dpi=120)
    for rows, name, mk, col in ((orbit, "ORBIT (points per half-period)", "o", "C0"),
                                (cheb, "CHEBYSHEV tensor (points per axis)", "s", "C1")):
        ok = [r for r in rows if "residual_test" in r]
        ax.semilogy([r["n_points"] for r in ok], [r["residual_test"] for r in ok], "-" + mk,
                    color=col, label=f"{name}: off-grid test points")
        ax.semilogy([r["n_points"] for r in ok], [r["residual_collocation"] for r in ok],
                    ":" + mk, color=col, mfc="none", label=f"{name}: collocation points")
    ax.set_xlabel("grid size n_points (-)")
    ax.set_ylabel("max-norm residual of eq. (10) (m/s, rad/s)")
    ax.set_title("Regulator equations: residual vs grid size (default config, N = 1)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def run(results_dir: Path, quick: bool = False) -> Section:
    """Both sweeps, the plot and the table rows (``quick``: every 5th/4th size)."""
    sec = Section("grid")
    t0 = time.perf_counter()
    o_pts = ORBIT_POINTS[::5] if quick else ORBIT_POINTS
    c_pts = CHEB_POINTS[::4] if quick else CHEB_POINTS
    orbit = sweep(CollocationMethod.ORBIT, o_pts)
    cheb = sweep(CollocationMethod.CHEBYSHEV, c_pts)
    sec.data = {"orbit": orbit, "chebyshev": cheb}
    try:
        png = plot(orbit, cheb, results_dir / PLOT_NAME)
        sec.data["plot"] = png.name
        sec.add("residual vs grid size plot (log y axis)", str(png))
    except ImportError as exc:
        sec.skip("residual plot", f"matplotlib not available: {exc}")
    for name, rows in (("ORBIT", orbit), ("CHEBYSHEV", cheb)):
        ok = [r for r in rows if "residual_test" in r]
        bad = [r["n_points"] for r in rows if "error" in r]
        if not ok:
            sec.skip(f"{name} residual sweep", "no grid size converged")
            continue
        pick = {id(ok[0]): ok[0], id(ok[-1]): ok[-1]}
        best = min(ok, key=lambda r: r["residual_test"])
        pick[id(best)] = best
        cells = ", ".join(f"n={r['n_points']}: {r['residual_test']:.1e}"
                          for r in sorted(pick.values(), key=lambda r: r["n_points"]))
        sec.add(f"{name} N=1 residual_test (off-grid) over n_points {ok[0]['n_points']}.."
                f"{ok[-1]['n_points']} (all in results.json)",
                cells + (f"; failed: {bad}" if bad else ""))
    sec.add("grid sweeps wall time", fmt_s(time.perf_counter() - t0))
    return sec
