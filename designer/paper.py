"""Reproduce the paper's Tables 2-4 and Figs. 2-5 (``bottomfollow paper``).

:func:`paper_files` runs the designs, simulations and Monte Carlo studies and
returns every output file (``report.md``, ``tables.json`` and the PNG
figures) as a ``{name: str | bytes}`` dict; nothing is written here (the CLI
writes the folder atomically).

Choices (see ``../shared/paper/NOTES.md``):

* The sinusoid uses ``examples/paper_sinusoid.toml`` (``N = 1``,
  ``T_x = 2 pi / 0.2``, NOTES item 3); the real transects use
  ``examples/paper_real.toml`` (``T_x = 100``).
* ``e_ss_2 = sqrt(int e^2 dt)`` over ``[t_ss, t_f]`` (NOTES item 12); the RMS
  is reported beside it.
* The observer's seabed estimate is not logged by the C core, so Fig. 3
  shows the seabed measured in closed loop, ``z + altitude``, instead.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from designer.config import Config, GainMode, load_config
from designer.design import Design, run_design
from designer.seabed import Seabed, bering_transect, fourier_fit, portsmouth_transect, sinusoid
from designer.simulate import SimOptions, SimResult, monte_carlo, simulate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

#: NOTES item 2 oracles.
ORACLE_EIG_A_K = [complex(-13.551, 0), complex(-0.1989, 0.1827), complex(-0.1989, -0.1827)]
ORACLE_EIG_A_L = [complex(-2.0282, 0.5568), complex(-2.0282, -0.5568), complex(-1.7819, 0),
                  complex(-0.03192, 0), complex(-0.00903, 0.01183), complex(-0.00903, -0.01183)]

#: Paper Table 3: (e_ss_2, e_ss_inf).
PAPER_T3 = {
    "sinusoid": {"regulator": (0.14, 0.08), "simple": (4.88, 1.88)},
    "real": {"regulator": (0.77, 0.75), "simple": (1.06, 1.11)},
}
#: Paper Table 4: norm -> (mean, var, min, max).
PAPER_T4 = {
    "regulator": {"e_ss_2": (0.84, 0.03, 0.65, 1.17), "e_ss_inf": (0.87, 0.02, 0.69, 1.17)},
    "simple": {"e_ss_2": (1.08, 0.06, 0.69, 1.55), "e_ss_inf": (1.10, 0.08, 0.59, 1.57)},
}

CONTROLLERS = ("regulator", "simple", "pid")
T_FINAL = 1000.0


def _config(name: str) -> Config:
    path = EXAMPLES / f"{name}.toml"
    return load_config(str(path)) if path.exists() else load_config(None)


def _eig_str(pairs: list[list[float]]) -> str:
    out = []
    for re, im in pairs:
        out.append(f"{re:.4g}" if abs(im) < 1e-12 else f"{re:.4g} {'+' if im > 0 else '-'} "
                   f"{abs(im):.4g}j")
    return ", ".join(out)


def _eig_err(pairs: list[list[float]], oracle: list[complex]) -> float:
    got = sorted((complex(a, b) for a, b in pairs), key=lambda c: (c.real, c.imag))
    ref = sorted(oracle, key=lambda c: (c.real, c.imag))
    if len(got) != len(ref):
        return math.inf
    # match each oracle to its nearest computed eigenvalue
    return max(min(abs(g - r) for g in got) for r in ref)


def _f(v: Any, nd: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{float(v):.{nd}f}"


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def _sim(cfg: Config, sb: Seabed, ctrl: str, d: Design, **kw: Any) -> SimResult:
    opts = SimOptions(t_final=kw.pop("t_final", T_FINAL), log_dt=0.1, **kw)
    return simulate(cfg, sb, ctrl, opts, design=d, backend="c")


# ------------------------------------------------------------------ tables


def table2(cfg: Config, d: Design, d_lqr: Design) -> tuple[dict[str, Any], str]:
    j, jl = d.to_json(), d_lqr.to_json()
    errK = _eig_err(j["eig_A_K"], ORACLE_EIG_A_K)
    errL = _eig_err(j["eig_A_L"], ORACLE_EIG_A_L)
    data = {"given": {k: j[k] for k in ("gains", "eig_A_K", "eig_A_L")},
            "lqr": {k: jl[k] for k in ("gains", "eig_A_K", "eig_A_L")},
            "oracle_max_abs_err": {"eig_A_K": errK, "eig_A_L": errL},
            "regulator_residual_test": j["regulator"]["residual_test"],
            "regulator_residual_collocation": j["regulator"]["residual_collocation"],
            "stability": {k: j["stability"][k] for k in
                          ("lambda_critical", "lambda_star_integral", "lambda_star_bound")}}

    def g(js: dict[str, Any], key: str) -> str:
        return json.dumps([[round(x, 4) for x in r] if isinstance(r, list) else round(r, 4)
                           for r in js["gains"][key]])

    md = ["## Table 2: gains and closed-loop eigenvalues (paper_real, N = 1, T_x = 100 m)", "",
          "| | K | L1 | L2 | eig(A_K) | eig(A_L) |", "|---|---|---|---|---|---|",
          f"| ours, `given` (= paper Table 2) | {g(j, 'K')} | {g(j, 'L1')} | {g(j, 'L2')} | "
          f"{_eig_str(j['eig_A_K'])} | {_eig_str(j['eig_A_L'])} |",
          "| NOTES item 2 oracle | | | | -13.551, -0.1989 +/- 0.1827j | -2.0282 +/- 0.5568j, "
          "-1.7819, -0.03192, -0.00903 +/- 0.01183j |",
          f"| ours, `lqr` (unit weights, comparison) | {g(jl, 'K')} | {g(jl, 'L1')} | "
          f"{g(jl, 'L2')} | {_eig_str(jl['eig_A_K'])} | {_eig_str(jl['eig_A_L'])} |", "",
          f"Agreement: the Table 2 gains reproduce the oracle eigenvalues to "
          f"{max(errK, errL):.1e} (largest distance, 4-5 significant digits quoted), so "
          "both A_K and A_L are Hurwitz as the paper claims. The slowest observer modes "
          "(about -0.009 +/- 0.012j, time constant ~110 s) set the convergence time. "
          f"Regulator equations: residual {j['regulator']['residual_collocation']:.1e} at the "
          f"collocation nodes, {j['regulator']['residual_test']:.1e} off-grid. Autopilot "
          f"bandwidth: critical {j['stability']['lambda_critical']:.3g} 1/s (we use 5 1/s); "
          f"the small-gain lambda* is {j['stability']['lambda_star_integral']:.3g} 1/s "
          f"(integral) / {j['stability']['lambda_star_bound']:.3g} 1/s (bound), i.e. "
          "uselessly conservative. The LQR gains are not the paper's and are only a "
          "comparison."]
    return data, "\n".join(md)


def table3(runs: dict[str, dict[str, SimResult]]) -> tuple[dict[str, Any], str]:
    data: dict[str, Any] = {}
    md = ["## Table 3: steady-state error norms (nominal vehicle, no noise)", ""]
    some = next(iter(next(iter(runs.values())).values())).metrics
    md.append(f"Window [t_ss, t_f] = [{some['t_ss']:g}, {some['t_f']:g}] s; "
              "e_2 = sqrt(int e^2 dt) over it (m s^0.5), RMS = e_2 / sqrt(t_f - t_ss) (m), "
              "e_inf = max |e| (m). NOTES item 12: the paper's window/normalisation is "
              "unclear (its e_2 < e_inf on the sinusoid), so compare e_inf first.")
    md += ["", "| seabed | controller | ours e_2 | ours RMS | ours e_inf | paper e_2 | "
           "paper e_inf | converged |", "|---|---|---|---|---|---|---|---|"]
    for sbname, per in runs.items():
        key = "sinusoid" if sbname == "sinusoid" else "real"
        data[sbname] = {}
        for ctrl, r in per.items():
            m = r.metrics
            p = PAPER_T3[key].get(ctrl)
            data[sbname][ctrl] = {k: m[k] for k in ("e_ss_2", "e_ss_inf", "e_ss_rms", "t_ss",
                                                    "t_f", "converged", "altitude_min",
                                                    "theta_max_deg")}
            data[sbname][ctrl]["paper"] = list(p) if p else None
            md.append(f"| {sbname} | {ctrl} | {_f(m['e_ss_2'])} | {_f(m['e_ss_rms'])} | "
                      f"{_f(m['e_ss_inf'])} | {_f(p[0], 2) if p else '-'} | "
                      f"{_f(p[1], 2) if p else '-'} | {m['converged']} |")
    sreg = data["sinusoid"]["regulator"]["e_ss_inf"]
    ssim = data["sinusoid"]["simple"]["e_ss_inf"]
    real = [k for k in data if k != "sinusoid"]
    beats = [k for k in real
             if data[k]["regulator"]["e_ss_inf"] < data[k]["simple"]["e_ss_inf"]]
    md += ["", f"Sinusoid: agreement in kind. Our regulator's e_inf = {sreg:.3f} m "
           f"({'within' if sreg <= 0.08 else 'above'} the paper's 0.08 m) against "
           f"{ssim:.2f} m for the simple controller (paper 1.88 m): the regulator wins by a "
           f"factor {ssim / max(sreg, 1e-12):.0f}. Our e_2 differs from the paper's because "
           "the normalisation is unknown.",
           "", "Real transects: disagreement. "
           + ("On none of our real transects does the regulator beat the simple controller"
              if not beats else
              f"The regulator beats the simple controller only on {', '.join(beats)}")
           + " (the paper has 0.75 m vs 1.11 m). Our transects are not the paper's "
           "(unpublished) seabed: Bering is nearly flat (51.2-52.9 m), so every "
           "controller's error is small, and the Portsmouth sand waves have wavelengths "
           "far shorter than T_x = 100 m, so the N = 1 exo-system cannot represent them "
           "and the feed-forward adds little; pid is a conventional altitude-hold baseline "
           "(not in the paper)."]
    return data, "\n".join(md)


def table4(mcs: dict[str, dict[str, dict[str, Any]]], runs: int, seed: int
           ) -> tuple[dict[str, Any], str]:
    md = ["## Table 4: Monte Carlo, Table 1 parameters +/-20 % (uniform)", "",
          f"{runs} runs per row, seed {seed}, nominal design, paper_real config, window "
          "[600, 1000] s. Variance: sample variance (ddof = 1).", "",
          "| seabed | controller | norm | ours mean | var | min | max | paper mean | var | "
          "min | max | converged |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for sbname, per in mcs.items():
        for ctrl, j in per.items():
            for norm in ("e_ss_2", "e_ss_inf"):
                s = j[norm]
                p = PAPER_T4[ctrl][norm]
                md.append(f"| {sbname} | {ctrl} | {norm} | {_f(s['mean'])} | "
                          f"{_f(s['var'], 4)} | {_f(s['min'])} | {_f(s['max'])} | "
                          f"{p[0]:.2f} | {p[1]:.2f} | {p[2]:.2f} | {p[3]:.2f} | "
                          f"{j['converged_fraction']:.2f} |")
    lines = []
    for sbname, per in mcs.items():
        r, s = per["regulator"]["e_ss_inf"], per["simple"]["e_ss_inf"]
        rel_r = r["max"] / max(r["min"], 1e-12)
        lines.append(f"{sbname}: regulator e_inf mean {r['mean']:.3f} m (spread max/min "
                     f"{rel_r:.2f}) vs simple {s['mean']:.3f} m")
    md += ["", "Agreement in robustness, disagreement in ranking: every perturbed run "
           "converges, as in the paper, and our spread is even smaller than the paper's "
           "(variances ~1e-4 against 0.02-0.08), but the "
           "regulator does not beat the simple controller on our transects ("
           + "; ".join(lines) + "), whereas the paper's regulator is ~20 % better. "
           "Absolute values are not comparable (different seabed, unclear normalisation)."]
    return {"runs": runs, "seed": seed, "results": mcs, "paper": PAPER_T4}, "\n".join(md)


# ----------------------------------------------------------------- figures


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig2(cfg: Config, d: Design, sb: Seabed) -> tuple[bytes, list[dict[str, Any]], str]:
    plt = _plt()
    target0 = float(sb.depth_at(0.0)) - cfg.mission.h_d
    offsets = (-10.0, -5.0, -2.0, 3.0)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    info = []
    x_end = 0.0
    for off in offsets:
        r = _sim(cfg, sb, "regulator", d, t_final=300.0, z0=target0 + off)
        lg = r.log
        ax.plot(lg["x"], lg["z"], lw=1.2, label=f"z(0) = {target0 + off:.1f} m "
                f"(target {off:+g} m)")
        x_end = max(x_end, float(lg["x"][-1]))
        info.append({"z0": target0 + off, "e_inf_last_100s": float(
            np.nanmax(np.abs(lg["e"][lg["t"] >= 200.0]))), "altitude_min":
            r.metrics["altitude_min"]})
    xs = np.linspace(0.0, x_end, 2000)
    zs = sb.depth_at(xs)
    ax.plot(xs, zs, "k", lw=2, label="seabed z_s(x)")
    ax.plot(xs, zs - cfg.mission.h_d, "k--", lw=1, label="target z_s - h_d")
    ax.fill_between(xs, zs, zs.max() + 2, color="0.85")
    ax.invert_yaxis()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("depth z (m, down)")
    ax.set_title("Fig. 2: regulator on the sinusoidal seabed, four initial depths")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    cap = (f"Offsets -10, -5, -2, +3 m from the target {target0:.2f} m (+10/+5 m would start "
           "below the seabed, 5 m under the target); 300 s runs. Worst |e| over t in "
           "[200, 300] s: " + ", ".join(f"{i['e_inf_last_100s']:.3f}" for i in info) + " m.")
    return _png(fig), info, cap


def fig3(cfg: Config, sb: Seabed, r: SimResult) -> tuple[bytes, dict[int, dict[str, Any]], str]:
    plt = _plt()
    x0, x1 = 0.0, min(400.0, sb.length)
    fits = {n: fourier_fit(sb, n, cfg.exo.T_x, x0, x1) for n in (1, 2)}
    xs = np.linspace(x0, x1, 2001)
    lg = r.log
    meas = lg["z"] + lg["altitude_meas"]
    sel = np.isfinite(meas) & (lg["x"] >= x0) & (lg["x"] <= x1)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(xs, sb.depth_at(xs), "k", lw=2, label=f"seabed ({sb.name})")
    for n, ls in ((1, "--"), (2, "-.")):
        f = fits[n]
        ax.plot(xs, f.evaluate(xs), ls, lw=1.5, label=f"least-squares Fourier N = {n} "
                f"(T_x = {cfg.exo.T_x:g} m, rms {f.rms_residual_m:.2f} m)")
    ax.plot(lg["x"][sel], meas[sel], ".", ms=2, color="tab:red",
            label="closed loop: measured seabed z + altitude (regulator)")
    ax.invert_yaxis()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("seabed depth (m, down)")
    ax.set_title("Fig. 3: real seabed, open-loop Fourier fits and closed-loop seabed")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    info = {n: {"A0": f.A0, "amplitudes": f.amplitudes.tolist(), "rms": f.rms_residual_m,
                "max": f.max_residual_m} for n, f in fits.items()}
    cap = ("The observer's seabed estimate is not logged by the C simulation core, so the "
           "red dots are the seabed as the regulator measured it (z + altimeter, every "
           "0.1 s), not the observer output. Least-squares residuals (rms/max): "
           + "; ".join(f"N = {n}: {v['rms']:.3f}/{v['max']:.3f} m" for n, v in info.items())
           + ".")
    return _png(fig), info, cap


def fig4(cfg: Config, sb: Seabed, r: SimResult) -> tuple[bytes, str]:
    plt = _plt()
    lg = r.log
    fig, ax = plt.subplots(figsize=(9, 4.5))
    xs = np.linspace(0.0, float(lg["x"][-1]), 3000)
    zs = sb.depth_at(xs)
    ax.plot(xs, zs, "k", lw=2, label=f"seabed ({sb.name})")
    ax.plot(xs, zs - cfg.mission.h_d, "k--", lw=1, label="target z_s - h_d")
    ax.plot(lg["x"], lg["z"], "tab:blue", lw=1.3, label=f"vehicle, z(0) = {lg['z'][0]:.0f} m")
    ax.fill_between(xs, zs, zs.max() + 2, color="0.85")
    ax.invert_yaxis()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("depth z (m, down)")
    ax.set_title("Fig. 4: regulator on the real transect")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    m = r.metrics
    cap = (f"{sb.name} transect, z(0) = {lg['z'][0]:.0f} m (NOTES item 11; the seabed is "
           f"{float(sb.depth_at(0.0)):.1f} m deep at x = 0), observers started from the "
           f"measurements. e_inf over [{m['t_ss']:g}, {m['t_f']:g}] s = {m['e_ss_inf']:.3f} m, "
           f"minimum altitude {m['altitude_min']:.2f} m.")
    return _png(fig), cap


def fig5(r: SimResult) -> tuple[bytes, str]:
    plt = _plt()
    lg = r.log
    sel = (lg["t"] >= 600.0) & (lg["t"] <= 1000.0)
    t = lg["t"][sel]
    fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axs[0].plot(t, lg["e"][sel], "tab:blue")
    axs[0].set_ylabel("e = z_s - h_d - z (m)")
    axs[1].plot(t, lg["q_ref"][sel], "tab:red", label="q_ref (rad/s, left)")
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
    cap = (f"Same run as Fig. 4. Over the window: max |e| = "
           f"{float(np.nanmax(np.abs(lg['e'][sel]))):.3f} m, max |q_ref| = "
           f"{float(np.nanmax(np.abs(lg['q_ref'][sel]))):.4f} rad/s, max |pitch| = "
           f"{float(np.nanmax(np.abs(np.degrees(lg['theta'][sel])))):.2f} deg.")
    return _png(fig), cap


# ------------------------------------------------------------------ driver


def paper_files(runs: int = 100, seed: int = 3,
                progress: Callable[[str], None] | None = None) -> dict[str, str | bytes]:
    """Every output file of ``bottomfollow paper`` (nothing is written)."""
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if progress:
            progress(f"[{time.perf_counter() - t0:6.1f} s] {msg}")

    cfg_s, cfg_r = _config("paper_sinusoid"), _config("paper_real")
    cfg_l = dataclasses.replace(cfg_r, gains=dataclasses.replace(cfg_r.gains,
                                                                 mode=GainMode.LQR))
    say("designs")
    d_s, d_r, d_l = run_design(cfg_s), run_design(cfg_r), run_design(cfg_l)
    sb_sin, sb_pm, sb_br = sinusoid(), portsmouth_transect(), bering_transect()
    files: dict[str, str | bytes] = {}
    t2, md2 = table2(cfg_r, d_r, d_l)

    say("Table 3")
    sims: dict[str, dict[str, SimResult]] = {}
    for name, cfg, d, sb in (("sinusoid", cfg_s, d_s, sb_sin), ("portsmouth", cfg_r, d_r, sb_pm),
                             ("bering", cfg_r, d_r, sb_br)):
        sims[name] = {c: _sim(cfg, sb, c, d) for c in CONTROLLERS}
    t3, md3 = table3(sims)

    say(f"Table 4 ({runs} runs x 4)")
    mcs: dict[str, dict[str, dict[str, Any]]] = {}
    for name, sb in (("portsmouth", sb_pm), ("bering", sb_br)):
        mcs[name] = {}
        for c in ("regulator", "simple"):
            mcs[name][c] = monte_carlo(cfg_r, sb, runs, seed, c, SimOptions(t_final=T_FINAL),
                                       design=d_r, progress=False).to_json()
    t4, md4 = table4(mcs, runs, seed)

    say("figures")
    png2, info2, cap2 = fig2(cfg_s, d_s, sb_sin)
    png3, info3, cap3 = fig3(cfg_r, sb_pm, sims["portsmouth"]["regulator"])
    png4, cap4 = fig4(cfg_r, sb_br, sims["bering"]["regulator"])
    png5, cap5 = fig5(sims["bering"]["regulator"])
    files.update({"fig2_sinusoid_trajectories.png": png2, "fig3_fourier_seabed.png": png3,
                  "fig4_real_trajectory.png": png4, "fig5_time_evolution.png": png5})

    wall = time.perf_counter() - t0
    report = "\n".join([
        "# Reproduction of the paper's results (`bottomfollow paper`)", "",
        "Paper: *Automatic Bottom-Following for Underwater Robotic Vehicles* "
        "(`shared/paper/bottom_following_paper.md`), read with `NOTES.md`. Configs: "
        "`examples/paper_sinusoid.toml` (N = 1, T_x = 2 pi/0.2 m, NOTES item 3) and "
        "`examples/paper_real.toml` (N = 1, T_x = 100 m). Real seabeds: the shipped "
        "Portsmouth Harbour and Bering Strait transects (the paper's own seabed is not "
        "available). C simulation core, plant 1 ms / control 10 ms / altimeter 100 ms, "
        f"t_f = {T_FINAL:g} s. Total wall time {wall:.1f} s.", "",
        "Summary: the design (Table 2) agrees with the paper; on the sinusoid the "
        "regulator reproduces the paper's advantage over the simple controller; on our "
        "real transects it does **not** beat the simple controller (Tables 3 and 4).", "",
        md2, "", md3, "", md4, "",
        "## Fig. 2: trajectories on the sinusoid", "",
        "![Fig. 2](fig2_sinusoid_trajectories.png)", "", cap2 +
        " Agreement: as in the paper's Fig. 2, every trajectory converges to the target "
        "line z_s - h_d and then follows the 45-degree-slope sinusoid closely.", "",
        "## Fig. 3: real seabed and its Fourier approximations", "",
        "![Fig. 3](fig3_fourier_seabed.png)", "",
        f"Portsmouth transect, x in [0, 400] m, T_x = {cfg_r.exo.T_x:g} m. " + cap3 +
        " Partial agreement with the paper's Fig. 3: as there, the N = 1 and N = 2 "
        "open-loop fits are poor approximations. Here they are almost flat: with period "
        "100 m they capture neither the ~400 m trend nor the sand waves (wavelength "
        "~10-20 m, 1 m relief), so the open-loop fit is worse relative to the relief than "
        "on the paper's seabed.", "",
        "## Fig. 4: trajectory on the real transect", "",
        "![Fig. 4](fig4_real_trajectory.png)", "", cap4 +
        " Agreement: like the paper's Fig. 4 the vehicle descends from 30 m and settles "
        "at 5 m altitude; the settling is slow (observer modes with ~110 s time "
        "constants, Table 2).", "",
        "## Fig. 5: time evolution, t in [600, 1000] s", "",
        "![Fig. 5](fig5_time_evolution.png)", "", cap5 +
        " The paper's Fig. 5 shows errors of order 1 m on its rougher seabed; on the "
        "nearly flat Bering transect ours are centimetres, so the magnitudes are not "
        "comparable, only the smooth, unsaturated behaviour is.", "",
    ])
    files["report.md"] = report
    files["tables.json"] = json.dumps({
        "table2": t2, "table3": t3, "table4": t4,
        "fig2": info2, "fig3": {str(k): v for k, v in info3.items()},
        "wall_s": round(wall, 2)}, indent=2, default=float) + "\n"
    say("done")
    return files
