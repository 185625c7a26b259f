"""The figures of ``bottomfollow paper``: Figs. 2-5 as PNG bytes, with computed captions.

Each ``fig*`` function returns the PNG, its caption (and data, for Figs. 2 and
3) and the verdicts (:mod:`.verdicts`) the report quotes beside it. Fig. 3's
closed-loop curve is the seabed observer's output ``F eta2``
(``bf_seabed_estimate``, log column ``z_s_est``).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...config import (
    Config,
)
from ...controller.flags import FLAGS
from ...design import Design
from ...seabed import (
    Seabed,
    fourier_fit,
)
from ...sim import SimResult
from .runs import _sim, config_label
from .verdicts import (
    PAPER_T3,
    SETTLE_FRAC_HD,
    SINUSOID_TOL_M,
    Verdict,
    _conv_rule,
    _f,
    settle_time,
    verdict_agreement,
    verdict_converged,
    verdict_settles,
    verdict_smooth,
    verdict_wins,
)


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def fig2(cfg: Config, d: Design, sb: Seabed
         ) -> tuple[bytes, list[dict[str, Any]], str, dict[str, Verdict]]:
    """Fig. 2: the regulator on the sinusoid from four initial depths."""
    plt = _plt()
    h_d = cfg.mission.h_d
    target0 = float(sb.depth_at(0.0)) - h_d
    offsets = (-10.0, -5.0, -2.0, 3.0)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    info = []
    x_end = 0.0
    conv_rule = ""
    for off in offsets:
        r = _sim(cfg, sb, "regulator", d, t_final=300.0, z0=target0 + off)
        lg = r.log
        ax.plot(lg["x"], lg["z"], lw=1.2, label=f"z(0) = {target0 + off:.1f} m "
                f"(target {off:+g} m)")
        x_end = max(x_end, float(lg["x"][-1]))
        conv_rule = _conv_rule(r.metrics)
        info.append({"z0": target0 + off, "e_inf_last_100s": float(
            np.nanmax(np.abs(lg["e"][lg["t"] >= 200.0]))), "altitude_min":
            r.metrics["altitude_min"], "converged": bool(r.metrics["converged"])})
    xs = np.linspace(0.0, x_end, 2000)
    zs = sb.depth_at(xs)
    ax.plot(xs, zs, "k", lw=2, label="seabed z_s(x)")
    ax.plot(xs, zs - h_d, "k--", lw=1, label="target z_s - h_d")
    ax.fill_between(xs, zs, zs.max() + 2, color="0.85")
    ax.invert_yaxis()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("depth z (m, down)")
    ax.set_title(f"Fig. 2: regulator on the sinusoidal seabed, four initial depths "
                 f"({config_label(cfg)})")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    worst = max((i["e_inf_last_100s"] for i in info), default=float("nan"))
    v_conv = verdict_converged({f"z(0) = {i['z0']:.1f} m": i["converged"] for i in info},
                               criterion=conv_rule + " (window [180, 300] s)", rows="runs")
    v_follow = verdict_agreement(worst, PAPER_T3["sinusoid"]["regulator"][1], SINUSOID_TOL_M,
                                 subject="the worst |e| over t in [200, 300] s", quantity="",
                                 one_sided=True)
    cap = (f"Config {config_label(cfg)}. Offsets -10, -5, -2, +3 m from the target "
           f"{target0:.2f} m (offsets >= +{h_d:g} m would start at or below the seabed); "
           "300 s runs. Worst |e| over t in [200, 300] s: "
           + ", ".join(f"{i['e_inf_last_100s']:.3f}" for i in info) + " m, minimum altitude "
           + ", ".join(f"{i['altitude_min']:.2f}" for i in info) + " m.")
    return _png(fig), info, cap, {"fig2_converged": v_conv, "fig2_follows": v_follow}


def fig3(cfg: Config, sb: Seabed, runs: dict[str, SimResult],
         run_configs: Mapping[str, str] | None = None
         ) -> tuple[bytes, dict[str, Any], str, dict[str, Verdict]]:
    """Fig. 3: open-loop Fourier fits and the closed-loop seabed observers, with their errors.

    ``runs`` maps a label to a closed-loop run; ``run_configs`` the same label
    to the config label of that run.
    """
    plt = _plt()
    x0, x1 = 0.0, min(400.0, sb.length)
    fits = {n: fourier_fit(sb, n, cfg.exo.T_x, x0, x1) for n in (1, 2)}
    xs = np.linspace(x0, x1, 2001)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 2]})
    ax.plot(xs, sb.depth_at(xs), "k", lw=2.5, label=f"seabed ({sb.name})")
    for n, ls in ((1, "--"), (2, "-.")):
        f = fits[n]
        ax.plot(xs, f.evaluate(xs), ls, lw=1.5, label=f"open loop: least-squares N = {n} "
                f"(T_x = {cfg.exo.T_x:g} m, rms {f.rms_residual_m:.2f} m)")
        ax2.semilogy(xs, np.maximum(np.abs(f.evaluate(xs) - sb.depth_at(xs)), 1e-4), ls,
                     color="0.55", lw=1.0, label=f"open loop N = {n}")
    closed: dict[str, Any] = {}
    x_100 = None
    for (label, r), color in zip(runs.items(), ("tab:red", "tab:blue"), strict=False):
        lg = r.log
        sel = (lg["x"] >= x0) & (lg["x"] <= x1) & np.isfinite(lg["z_s_est"])
        err = lg["z_s_est"][sel] - lg["z_s"][sel]
        late = lg["t"][sel] >= 100.0
        if np.any(late):
            x_100 = float(lg["x"][sel][late][0])
        rms = float(np.sqrt(np.mean(err[late] ** 2))) if np.any(late) else float("nan")
        closed[label] = {"rms_after_100s": rms,
                         "max_after_100s": float(np.max(np.abs(err[late]))) if np.any(late)
                         else float("nan"), "config": (run_configs or {}).get(label, "-")}
        ax.plot(lg["x"][sel], lg["z_s_est"][sel], color=color, lw=1.0, alpha=0.9,
                label=f"closed loop: observer output F eta2, {label} "
                f"(rms {rms:.3f} m after 100 s)")
        ax2.semilogy(lg["x"][sel], np.maximum(np.abs(err), 1e-4), color=color, lw=1.0,
                     label=f"closed loop, {label}")
    if x_100 is not None:
        ax2.axvline(x_100, color="k", ls=":", lw=0.8)
        ax2.annotate("t = 100 s", (x_100, 1.5e-4), fontsize=7, xytext=(3, 0),
                     textcoords="offset points")
    ax.invert_yaxis()
    ax.set_ylabel("seabed depth (m, down)")
    ax.set_title("Fig. 3: real seabed, open-loop Fourier fits and the closed-loop exo-system")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("|estimate - z_s| (m, log)")
    ax2.set_ylim(1e-4, None)
    ax2.legend(fontsize=7, ncol=2, loc="upper right")
    ax2.grid(alpha=0.3, which="both")
    info = {"open_loop": {str(n): {"A0": f.A0, "amplitudes": f.amplitudes.tolist(),
                                   "rms": f.rms_residual_m, "max": f.max_residual_m}
                          for n, f in fits.items()},
            "closed_loop": closed}
    verdicts: dict[str, Verdict] = {}
    labels = list(closed)
    for lab in labels:
        verdicts[f"fig3_{lab}_vs_open"] = verdict_wins(
            closed[lab]["rms_after_100s"], fits[1].rms_residual_m,
            name_a=f"the closed-loop observer ({lab})", name_b="the open-loop N = 1 fit",
            quantity="rms error")
    if len(labels) == 2:
        verdicts["fig3_observers"] = verdict_wins(
            closed[labels[0]]["rms_after_100s"], closed[labels[1]]["rms_after_100s"],
            name_a=f"the {labels[0]} observer", name_b=f"the {labels[1]} observer",
            quantity="rms error after 100 s")
    cap = ("Open loop: least-squares Fourier series over the window (rms/max residual "
           + "; ".join(f"N = {n}: {f.rms_residual_m:.3f}/{f.max_residual_m:.3f} m"
                       for n, f in fits.items())
           + "). Closed loop: the seabed observer (11b) with N = 1, started from the "
           "first measurement (`bf_init`: eta2(0) = [depth + altitude, 0, 0]), its output "
           "F eta2 (`bf_seabed_estimate`) logged every 0.1 s; rms/max error to the true "
           "seabed after t = 100 s: "
           + "; ".join(f"{k} ({v['config']}): {v['rms_after_100s']:.3f}/"
                       f"{v['max_after_100s']:.3f} m" for k, v in closed.items())
           + ". The lower panel shows |F eta2 - z_s| and the open-loop residuals on a log "
           "scale (floored at 1e-4 m).")
    return _png(fig), info, cap, verdicts


def fig4_start(cfg: Config, sb: Seabed) -> float:
    """Initial depth of Fig. 4: the paper's 30 m where it is >= 5 m above the target.

    Otherwise 10 m above the target (design notes, item 11), but not above 1 m
    depth; always above the seabed.
    """
    target = float(sb.depth_at(0.0)) - cfg.mission.h_d
    if target - 30.0 >= 5.0:
        return 30.0
    return max(target - 10.0, min(1.0, target - 1.0))


def fig4(cfg: Config, sb: Seabed, r: SimResult) -> tuple[bytes, str, dict[str, Verdict]]:
    """Fig. 4: trajectory on the real transect from a start off the target, altitude and error."""
    plt = _plt()
    lg = r.log
    h_d = cfg.mission.h_d
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 2]})
    xs = np.linspace(0.0, float(lg["x"][-1]), 3000)
    zs = sb.depth_at(xs)
    ax.plot(xs, zs, "k", lw=2, label=f"seabed ({sb.name})")
    ax.plot(xs, zs - h_d, "k--", lw=1, label="target z_s - h_d")
    ax.plot(lg["x"], lg["z"], "tab:blue", lw=1.3, label=f"vehicle, z(0) = {lg['z'][0]:.1f} m")
    ax.fill_between(xs, zs, zs.max() + 2, color="0.85")
    ax.invert_yaxis()
    ax.set_ylabel("depth z (m, down)")
    ax.set_title(f"Fig. 4: regulator on the real transect ({config_label(cfg)})")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    alt = lg["z_s"] - lg["z"]
    ax2.plot(lg["x"], alt, "tab:blue", lw=1.1, label="altitude z_s - z (m, left)")
    ax2.axhline(h_d, color="tab:blue", ls="--", lw=0.8, label=f"h_d = {h_d:g} m")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("altitude z_s - z (m)", color="tab:blue")
    ax2.grid(alpha=0.3)
    ax3 = ax2.twinx()
    ax3.semilogy(lg["x"], np.maximum(np.abs(lg["e"]), 1e-3), "tab:red", lw=1.0,
                 label="|e| = |z_s - h_d - z| (m, right, log)")
    ax3.axhline(SETTLE_FRAC_HD * h_d, color="tab:red", ls=":", lw=0.8,
                label=f"settling band {SETTLE_FRAC_HD * h_d:g} m")
    ax3.set_ylabel("|e| (m, log)", color="tab:red")
    h1, l1 = ax2.get_legend_handles_labels()
    h2, l2 = ax3.get_legend_handles_labels()
    ax3.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper right", framealpha=0.9)
    m = r.metrics
    tol = SETTLE_FRAC_HD * h_d
    ts = settle_time(lg["t"], lg["e"], tol)
    v = verdict_settles(ts, tol, t_final=float(lg["t"][-1]))
    win = lg["t"] >= m["t_ss"]
    alt_w = alt[win]
    cap = (f"{sb.name} transect, z(0) = {lg['z'][0]:.1f} m: {lg['e'][0]:+.1f} m from the "
           f"target {float(sb.depth_at(0.0)) - h_d:.1f} m (the paper's z(0) = 30 m, design "
           f"notes, item 11, is used only where it lies >= 5 m above the target; the seabed is "
           f"{float(sb.depth_at(0.0)):.1f} m deep at x = 0), observers started from the "
           f"measurements. e_inf over [{m['t_ss']:g}, {m['t_f']:g}] s = {_f(m['e_ss_inf'])} m, "
           f"altitude over that window {_f(np.nanmin(alt_w), 2)} to {_f(np.nanmax(alt_w), 2)} m, "
           f"minimum altitude over the run {m['altitude_min']:.2f} m. Lower panel: altitude "
           "(left) and |e| on a log scale floored at 1e-3 m (right) against x.")
    return _png(fig), cap, {"fig4_settles": v}


def fig5(cfg: Config, r: SimResult) -> tuple[bytes, str, dict[str, Verdict]]:
    """Fig. 5: error, references and pitch over ``[600, 1000]`` s, with a computed caption."""
    plt = _plt()
    lg = r.log
    sel = (lg["t"] >= 600.0) & (lg["t"] <= 1000.0)
    t = lg["t"][sel]
    q = lg["q_ref"][sel]
    fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axs[0].plot(t, lg["e"][sel], "tab:blue")
    axs[0].set_ylabel("e = z_s - h_d - z (m)")
    axs[1].plot(t, q, "tab:red", label="q_ref (rad/s, left)")
    axs[1].set_ylabel("q_ref (rad/s)", color="tab:red")
    ax_u = axs[1].twinx()
    ax_u.plot(t, lg["u_ref"][sel], "tab:green", label="u_ref (m/s, right)")
    ax_u.set_ylabel("u_ref (m/s)", color="tab:green")
    h1, l1 = axs[1].get_legend_handles_labels()
    h2, l2 = ax_u.get_legend_handles_labels()
    ax_u.legend(h1 + h2, l1 + l2, fontsize=8, loc="lower left", framealpha=0.9)
    axs[2].plot(t, np.degrees(lg["theta"][sel]), "tab:purple")
    axs[2].set_ylabel("pitch theta (deg)")
    axs[2].set_xlabel("t (s)")
    for a in axs:
        a.grid(alpha=0.3)
    axs[0].set_title("Fig. 5: regulator on the real transect, t in [600, 1000] s")
    q_max = cfg.limits.q_max
    flags = np.nan_to_num(lg["flags"][sel]).astype(np.int64)
    at_lim = (np.abs(q) >= (1.0 - 1e-6) * q_max) | ((flags & FLAGS["Q_SATURATED"]) != 0)
    sat = float(np.mean(at_lim)) if len(q) else float("nan")
    qa = np.abs(q)
    i_pk = int(np.nanargmax(qa)) if len(q) else 0
    v = verdict_smooth(float(np.nanmax(qa)), q_max, sat,
                       q_ref_rms=float(np.sqrt(np.nanmean(q ** 2))), t_peak=float(t[i_pk]))
    e_max = float(np.nanmax(np.abs(lg["e"][sel])))
    cap = (f"Same run as Fig. 4. Over the window: max |e| = {e_max:.3f} m, max |q_ref| = "
           f"{float(np.nanmax(qa)):.4f} rad/s (at t = {float(t[i_pk]):.1f} s), max |pitch| = "
           f"{float(np.nanmax(np.abs(np.degrees(lg['theta'][sel])))):.2f} deg (from the 0.1 s "
           "log samples).")
    return _png(fig), cap, {"fig5_q_ref": v}
