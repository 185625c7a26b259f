"""Reproduce the paper's Tables 2-4 and Figs. 2-5 (``bottomfollow paper``).

:func:`paper_files` runs the designs, simulations and Monte Carlo studies and
returns every output file (``report.md``, ``tables.json`` and the PNG
figures) as a ``{name: str | bytes}`` dict; nothing is written here (the CLI
writes the folder atomically).

Choices (see the project's design notes, ``docs/design-notes.md``):

* The sinusoid uses ``examples/paper_sinusoid.toml`` (``N = 1``,
  ``T_x = 2 pi / 0.2``, design notes, item 3); the real transects use
  ``examples/paper_real.toml`` (``T_x = 100``, Table 2 gains) and
  ``examples/real_seabed.toml`` (the same with the seabed observer poles
  placed, ``gains.L2_poles``).
* ``e_ss_2 = sqrt(int e^2 dt)`` over ``[t_ss, t_f]`` (design notes, item 12); the RMS
  is reported beside it.
* Fig. 3's closed-loop curve is the seabed observer's output ``F eta2``
  (``bf_seabed_estimate``, log column ``z_s_est``).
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

from bottomfollow.designer.config import Config, GainMode, load_config
from bottomfollow.designer.design import Design, run_design
from bottomfollow.designer.seabed import (
    Seabed,
    bathymetry_dir,
    bering_transect,
    fourier_fit,
    load_grid,
    monterey_flank_transect,
    portsmouth_transect,
    random_transects,
    sinusoid,
)
from bottomfollow.designer.sim import Plant, SimOptions, SimResult, monte_carlo, simulate
from bottomfollow.designer.sim.sixdof import SixDofParams

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

#: design notes, item 2 oracles.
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
          "| design notes, item 2 oracle | | | | -13.551, -0.1989 +/- 0.1827j | -2.0282 +/- 0.5568j, "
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


#: Rows of Tables 3 and 4: label -> (controller, design key). ``paper`` is
#: examples/paper_real.toml (Table 2 gains), ``placed`` examples/real_seabed.toml
#: (the same with the seabed observer poles placed at -1, -1.1, -1.2 1/s).
#: ``simple`` and ``pid`` use K and L1 only, which both designs share.
ROWS = {
    "regulator (L2 placed)": ("regulator", "placed"),
    "regulator (Table 2)": ("regulator", "paper"),
    "simple": ("simple", "paper"),
    "pid": ("pid", "paper"),
}


def table3(runs: dict[str, dict[str, SimResult]]) -> tuple[dict[str, Any], str]:
    data: dict[str, Any] = {}
    md = ["## Table 3: steady-state error norms (nominal vehicle, no noise)", ""]
    some = next(iter(next(iter(runs.values())).values())).metrics
    md.append(f"Window [t_ss, t_f] = [{some['t_ss']:g}, {some['t_f']:g}] s; "
              "e_2 = sqrt(int e^2 dt) over it (m s^0.5), RMS = e_2 / sqrt(t_f - t_ss) (m), "
              "e_inf = max |e| (m). design notes, item 12: the paper's window/normalisation is "
              "unclear (its e_2 < e_inf on the sinusoid), so compare e_inf first. "
              "Real seabeds: `regulator (Table 2)` is `examples/paper_real.toml`, "
              "`regulator (L2 placed)` is `examples/real_seabed.toml` (seabed observer "
              "poles at -1, -1.1, -1.2 1/s instead of Table 2's 30-110 s time constants).")
    md += ["", "| seabed | controller | ours e_2 | ours RMS | ours e_inf | paper e_2 | "
           "paper e_inf | converged |", "|---|---|---|---|---|---|---|---|"]
    for sbname, per in runs.items():
        key = "sinusoid" if sbname == "sinusoid" else "real"
        data[sbname] = {}
        for label, r in per.items():
            m = r.metrics
            p = PAPER_T3[key].get(label.split(" ")[0]) if "placed" not in label else None
            data[sbname][label] = {k: m[k] for k in ("e_ss_2", "e_ss_inf", "e_ss_rms", "t_ss",
                                                     "t_f", "converged", "altitude_min",
                                                     "theta_max_deg")}
            data[sbname][label]["paper"] = list(p) if p else None
            md.append(f"| {sbname} | {label} | {_f(m['e_ss_2'])} | {_f(m['e_ss_rms'])} | "
                      f"{_f(m['e_ss_inf'])} | {_f(p[0], 2) if p else '-'} | "
                      f"{_f(p[1], 2) if p else '-'} | {m['converged']} |")
    sreg = data["sinusoid"]["regulator"]["e_ss_inf"]
    ssim = data["sinusoid"]["simple"]["e_ss_inf"]
    real = [k for k in data if k != "sinusoid"]

    def best(k: str) -> str:
        return min(data[k], key=lambda lab: data[k][lab]["e_ss_inf"])

    wins = [k for k in real if best(k) == "regulator (L2 placed)"]
    losses = [f"{k} (best: {best(k)})" for k in real if k not in wins]
    md += ["", f"Sinusoid: agreement in kind. Our regulator's e_inf = {sreg:.3f} m "
           f"({'within' if sreg <= 0.08 else 'above'} the paper's 0.08 m) against "
           f"{ssim:.2f} m for the simple controller (paper 1.88 m): the regulator wins by a "
           f"factor {ssim / max(sreg, 1e-12):.0f}. Our e_2 differs from the paper's because "
           "the normalisation is unknown.",
           "", "Real transects: with Table 2's seabed observer the regulator loses to the "
           "simple controller everywhere (its seabed estimate lags by tens of seconds). "
           "With the seabed observer poles placed at about -1 1/s it has the smallest "
           "e_inf on " + (", ".join(wins) if wins else "none of them")
           + (f"; not on {', '.join(losses)}" if losses else "")
           + ". The paper's real seabed (Azores, unpublished) has 0.75 m vs 1.11 m. "
           "Portsmouth's sand waves (wavelength 10-20 m) are far shorter than T_x = 100 m: "
           "the N = 1 exo-system cannot represent them, its estimate leaves the table "
           "(TABLE_CLAMPED, the simple law takes over) and the feed-forward is wrong. "
           "pid is a conventional altitude-hold baseline (not in the paper)."]
    return data, "\n".join(md)


def survey_table(rows: list[dict[str, Any]], length_m: float, seed: int
                 ) -> tuple[dict[str, Any], str]:
    labels = list(ROWS)
    wins = {lab: 0 for lab in labels}
    for r in rows:
        wins[min(labels, key=lambda lab: r[lab])] += 1
    reg = "regulator (L2 placed)"
    beats = {lab: sum(r[reg] < r[lab] for r in rows) for lab in labels if lab != reg}
    med = {lab: float(np.median([r[lab] for r in rows])) for lab in labels}
    md = [f"## Table 3b: {len(rows)} random transects of the Monterey grid", "",
          f"Straight {length_m:g} m cuts of `monterey_canyon_grid.npz` (seed {seed}, "
          "steepest 10 m slope <= 25 deg), each run 1000 s from 5 m above the target, "
          "nominal; e_inf over [600, 1000] s (m).", "",
          "| controller | median e_inf | smallest e_inf on |", "|---|---|---|"]
    md += [f"| {lab} | {med[lab]:.3f} | {wins[lab]} of {len(rows)} |" for lab in labels]
    md += ["", "`regulator (L2 placed)` beats " + ", ".join(
        f"{lab} on {n} of {len(rows)}" for lab, n in beats.items()) + "."]
    return {"length_m": length_m, "seed": seed, "rows": rows, "median": med, "wins": wins,
            "beats": beats}, "\n".join(md)


def table4(mcs: dict[str, dict[str, dict[str, Any]]], runs: int, seed: int
           ) -> tuple[dict[str, Any], str]:
    md = ["## Table 4: Monte Carlo, Table 1 parameters +/-20 % (uniform)", "",
          f"{runs} runs per row, seed {seed}, nominal design (rows as in Table 3), window "
          "[600, 1000] s. Variance: sample variance (ddof = 1).", "",
          "| seabed | controller | norm | ours mean | var | min | max | paper mean | var | "
          "min | max | converged |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for sbname, per in mcs.items():
        for label, j in per.items():
            for norm in ("e_ss_2", "e_ss_inf"):
                s = j[norm]
                p = PAPER_T4.get(label.split(" ")[0], {}).get(norm) \
                    if "placed" not in label else None
                ps = (f"{p[0]:.2f} | {p[1]:.2f} | {p[2]:.2f} | {p[3]:.2f}" if p
                      else "- | - | - | -")
                md.append(f"| {sbname} | {label} | {norm} | {_f(s['mean'])} | "
                          f"{_f(s['var'], 4)} | {_f(s['min'])} | {_f(s['max'])} | {ps} | "
                          f"{j['converged_fraction']:.2f} |")
    lines = []
    for sbname, per in mcs.items():
        r, s = per["regulator (L2 placed)"]["e_ss_inf"], per["simple"]["e_ss_inf"]
        lines.append(f"{sbname}: regulator (L2 placed) e_inf mean {r['mean']:.3f} m, max "
                     f"{r['max']:.3f} m vs simple mean {s['mean']:.3f} m, max {s['max']:.3f} m")
    conv = min(j["converged_fraction"] for per in mcs.values() for j in per.values())
    md += ["", f"Robustness: the smallest converged fraction over the rows is {conv:.2f} "
           "(the paper: all converge). " + "; ".join(lines) + ". The paper's regulator is "
           "about 20 % better than its simple controller; absolute values are not "
           "comparable (different seabed, unclear normalisation)."]
    return {"runs": runs, "seed": seed, "results": mcs, "paper": PAPER_T4}, "\n".join(md)


def table_6dof(cases: dict[str, tuple[Config, Design, Seabed]]) -> tuple[dict[str, Any], str]:
    """The paper's Section 5 claim: the 6-DOF plant changes the result "almost negligibly"."""
    plants = {"vertical": SimOptions(t_final=T_FINAL, log_dt=0.1),
              "6dof-paper": SimOptions(t_final=T_FINAL, log_dt=0.1, plant=Plant.SIXDOF,
                                       sixdof=SixDofParams.paper_assumptions()),
              "6dof (REMUS 100)": SimOptions(t_final=T_FINAL, log_dt=0.1, plant=Plant.SIXDOF)}
    data: dict[str, Any] = {}
    md = ["## Section 5 check: 6-DOF plant against the vertical plane", "",
          "Regulator, nominal, window [600, 1000] s. `6dof-paper` is the REMUS 100 set "
          "with the paper's inner-loop assumptions (pure pitch moment from the stern "
          "planes, 30x fin area, 0.1 s propeller lag; README, \"6-DOF plant\"); "
          "`6dof (REMUS 100)` is the set as published. dz = max |z_6dof - z_vertical| "
          "over the window, at the same times.", "",
          "| case | plant | e_inf (m) | e_2 | dz (m) | peak pitch (deg) | converged |",
          "|---|---|---|---|---|---|---|"]
    for name, (cfg, d, sb) in cases.items():
        runs = {k: simulate(cfg, sb, "regulator", o, design=d, backend="c")
                for k, o in plants.items()}
        ref = runs["vertical"].log
        win = ref["t"] >= 600.0
        data[name] = {}
        for k, r in runs.items():
            m = r.metrics
            dz = (float(np.max(np.abs(r.log["z"][win] - ref["z"][win])))
                  if len(r.log["z"]) == len(ref["z"]) else float("nan"))
            data[name][k] = {"e_ss_inf": m["e_ss_inf"], "e_ss_2": m["e_ss_2"], "dz_m": dz,
                             "theta_max_deg": m["theta_max_deg"], "converged": m["converged"]}
            md.append(f"| {name} | {k} | {_f(m['e_ss_inf'])} | {_f(m['e_ss_2'])} | "
                      f"{'-' if k == 'vertical' else _f(dz)} | {_f(m['theta_max_deg'], 1)} | "
                      f"{m['converged']} |")
    md += ["", "With the paper's inner-loop assumptions the 6-DOF result is close to the "
           "vertical-plane one on the real seabeds, as the paper says; on the 45-degree "
           "sinusoid it is several times larger. The published REMUS 100 cannot fly the "
           "mission at 0.5 m/s: its stern planes hold only about 2.4 deg of pitch there."]
    return data, "\n".join(md)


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


def fig3(cfg: Config, sb: Seabed, runs: dict[str, SimResult]
         ) -> tuple[bytes, dict[str, Any], str]:
    plt = _plt()
    x0, x1 = 0.0, min(400.0, sb.length)
    fits = {n: fourier_fit(sb, n, cfg.exo.T_x, x0, x1) for n in (1, 2)}
    xs = np.linspace(x0, x1, 2001)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(xs, sb.depth_at(xs), "k", lw=2, label=f"seabed ({sb.name})")
    for n, ls in ((1, "--"), (2, "-.")):
        f = fits[n]
        ax.plot(xs, f.evaluate(xs), ls, lw=1.5, label=f"open loop: least-squares N = {n} "
                f"(T_x = {cfg.exo.T_x:g} m, rms {f.rms_residual_m:.2f} m)")
    closed: dict[str, Any] = {}
    for (label, r), color in zip(runs.items(), ("tab:red", "tab:orange"), strict=False):
        lg = r.log
        sel = (lg["x"] >= x0) & (lg["x"] <= x1) & np.isfinite(lg["z_s_est"])
        err = lg["z_s_est"][sel] - lg["z_s"][sel]
        late = lg["t"][sel] >= 100.0
        rms = float(np.sqrt(np.mean(err[late] ** 2))) if np.any(late) else float("nan")
        closed[label] = {"rms_after_100s": rms,
                         "max_after_100s": float(np.max(np.abs(err[late]))) if np.any(late)
                         else float("nan")}
        ax.plot(lg["x"][sel], lg["z_s_est"][sel], color=color, lw=1.2,
                label=f"closed loop: observer output F eta2, {label} "
                f"(rms {rms:.2f} m after 100 s)")
    ax.invert_yaxis()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("seabed depth (m, down)")
    ax.set_title("Fig. 3: real seabed, open-loop Fourier fits and the closed-loop exo-system")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    info = {"open_loop": {str(n): {"A0": f.A0, "amplitudes": f.amplitudes.tolist(),
                                   "rms": f.rms_residual_m, "max": f.max_residual_m}
                          for n, f in fits.items()},
            "closed_loop": closed}
    cap = ("Open loop: least-squares Fourier series over the window (rms/max residual "
           + "; ".join(f"N = {n}: {f.rms_residual_m:.3f}/{f.max_residual_m:.3f} m"
                       for n, f in fits.items())
           + "). Closed loop: the seabed observer (11b) with N = 1, started from the "
           "first measurement (`bf_init`: eta2(0) = [depth + altitude, 0, 0]), its output "
           "F eta2 (`bf_seabed_estimate`) logged every 0.1 s; rms/max error to the true "
           "seabed after t = 100 s: "
           + "; ".join(f"{k}: {v['rms_after_100s']:.3f}/{v['max_after_100s']:.3f} m"
                       for k, v in closed.items()) + ".")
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
    cap = (f"{sb.name} transect, z(0) = {lg['z'][0]:.0f} m (design notes, item 11; the seabed is "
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


def _survey(cfgs: dict[str, Config], ds: dict[str, Design], count: int, length_m: float,
            seed: int) -> list[dict[str, Any]]:
    grid = load_grid(bathymetry_dir() / "monterey_canyon_grid.npz")
    rows = []
    for sb in random_transects(grid, count, length_m, seed):
        z0 = float(sb.depth_at(0.0)) - cfgs["paper"].mission.h_d - 5.0
        row: dict[str, Any] = {"name": sb.name, "source": sb.source,
                               "relief_m": float(np.ptp(sb.depth))}
        for label, (ctrl, key) in ROWS.items():
            row[label] = _sim(cfgs[key], sb, ctrl, ds[key], z0=z0).metrics["e_ss_inf"]
        rows.append(row)
    return rows


def paper_files(runs: int = 100, seed: int = 3,
                progress: Callable[[str], None] | None = None,
                survey_count: int = 16) -> dict[str, str | bytes]:
    """Every output file of ``bottomfollow paper`` (nothing is written).

    ``runs`` Monte Carlo runs per row of Table 4 (seed ``seed``);
    ``survey_count`` random Monterey transects in Table 3b.
    """
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if progress:
            progress(f"[{time.perf_counter() - t0:6.1f} s] {msg}")

    cfg_s = _config("paper_sinusoid")
    cfgs = {"paper": _config("paper_real"), "placed": _config("real_seabed")}
    cfg_r = cfgs["paper"]
    cfg_l = dataclasses.replace(cfg_r, gains=dataclasses.replace(cfg_r.gains,
                                                                 mode=GainMode.LQR))
    say("designs")
    d_s, d_l = run_design(cfg_s), run_design(cfg_l)
    ds = {k: run_design(c) for k, c in cfgs.items()}
    sb_sin = sinusoid()
    real = {"bering": bering_transect(), "portsmouth": portsmouth_transect(),
            "monterey_flank": monterey_flank_transect()}
    files: dict[str, str | bytes] = {}
    t2, md2 = table2(cfg_r, ds["paper"], d_l)

    say("Table 3")
    sims: dict[str, dict[str, SimResult]] = {
        "sinusoid": {c: _sim(cfg_s, sb_sin, c, d_s) for c in CONTROLLERS}}
    for name, sb in real.items():
        sims[name] = {label: _sim(cfgs[key], sb, ctrl, ds[key])
                      for label, (ctrl, key) in ROWS.items()}
    t3, md3 = table3(sims)
    say(f"Table 3b ({survey_count} Monterey transects)")
    survey_len, survey_seed = 600.0, 5
    t3b, md3b = survey_table(_survey(cfgs, ds, survey_count, survey_len, survey_seed),
                             survey_len, survey_seed)

    say(f"Table 4 ({runs} runs x 6)")
    mcs: dict[str, dict[str, dict[str, Any]]] = {}
    for name in ("bering", "monterey_flank"):
        mcs[name] = {}
        for label in ("regulator (L2 placed)", "regulator (Table 2)", "simple"):
            ctrl, key = ROWS[label]
            mcs[name][label] = monte_carlo(cfgs[key], real[name], runs, seed, ctrl,
                                           SimOptions(t_final=T_FINAL), design=ds[key],
                                           progress=False).to_json()
    t4, md4 = table4(mcs, runs, seed)

    say("6-DOF check")
    t6, md6 = table_6dof({
        "sinusoid": (cfg_s, d_s, sb_sin),
        "bering, real_seabed": (cfgs["placed"], ds["placed"], real["bering"]),
        "monterey_flank, real_seabed": (cfgs["placed"], ds["placed"],
                                        real["monterey_flank"])})

    say("figures")
    flank = real["monterey_flank"]
    png2, info2, cap2 = fig2(cfg_s, d_s, sb_sin)
    png3, info3, cap3 = fig3(cfgs["placed"], flank,
                             {"L2 placed": sims["monterey_flank"]["regulator (L2 placed)"],
                              "Table 2 L2": sims["monterey_flank"]["regulator (Table 2)"]})
    fig_run = sims["monterey_flank"]["regulator (L2 placed)"]
    png4, cap4 = fig4(cfgs["placed"], flank, fig_run)
    png5, cap5 = fig5(fig_run)
    files.update({"fig2_sinusoid_trajectories.png": png2, "fig3_fourier_seabed.png": png3,
                  "fig4_real_trajectory.png": png4, "fig5_time_evolution.png": png5})

    wall = time.perf_counter() - t0
    report = "\n".join([
        "# Reproduction of the paper's results (`bottomfollow paper`)", "",
        "Paper: *Automatic Bottom-Following for Underwater Robotic Vehicles* "
        "(`shared/paper/bottom_following_paper.md`), read with `NOTES.md`. Configs: "
        "`examples/paper_sinusoid.toml` (N = 1, T_x = 2 pi/0.2 m, design notes, item 3), "
        "`examples/paper_real.toml` (N = 1, T_x = 100 m, Table 2 gains) and "
        "`examples/real_seabed.toml` (the same with the seabed observer poles placed at "
        "-1, -1.1, -1.2 1/s). Real seabeds: the shipped Bering Strait and Portsmouth "
        "Harbour transects, the Monterey canyon-flank transect (`monterey_flank`) and 16 "
        "random Monterey cuts (the paper's own seabed is not available). C simulation "
        "core, plant 1 ms / control 10 ms / altimeter 100 ms, "
        f"t_f = {T_FINAL:g} s. Total wall time {wall:.1f} s.", "",
        "Summary: the design (Table 2) agrees with the paper; on the sinusoid the "
        "regulator reproduces the paper's advantage over the simple controller. On real "
        "seabeds the Table 2 gains do not: their seabed observer is too slow. With its "
        "poles placed at about -1 1/s the regulator beats the simple controller and the "
        "PID altitude hold on Bering, on the Monterey flank and on most Monterey cuts "
        "(Tables 3, 3b, 4), but not on the Portsmouth sand waves.", "",
        md2, "", md3, "", md3b, "", md4, "", md6, "",
        "## Fig. 2: trajectories on the sinusoid", "",
        "![Fig. 2](fig2_sinusoid_trajectories.png)", "", cap2 +
        " Agreement: as in the paper's Fig. 2, every trajectory converges to the target "
        "line z_s - h_d and then follows the 45-degree-slope sinusoid closely.", "",
        "## Fig. 3: real seabed and its Fourier approximations", "",
        "![Fig. 3](fig3_fourier_seabed.png)", "",
        f"Monterey flank transect, x in [0, 400] m, T_x = {cfg_r.exo.T_x:g} m. " + cap3 +
        " Agreement with the paper's Fig. 3: the open-loop N = 1 and N = 2 fits are "
        "poor, while the closed-loop exo-system with one harmonic follows the seabed "
        "closely. Both observers' outputs do (Table 2's xi_0 gain alone makes the output "
        "follow); what Table 2's slow L2 gets wrong is the harmonic part (xi_1, xi_2), "
        "i.e. the slope and curvature that drive pi and alpha_q, which is why its "
        "regulator loses in Table 3.", "",
        "## Fig. 4: trajectory on the real transect", "",
        "![Fig. 4](fig4_real_trajectory.png)", "", cap4 +
        " Agreement: like the paper's Fig. 4 the vehicle settles at 5 m altitude and "
        "follows the seabed with a small error.", "",
        "## Fig. 5: time evolution, t in [600, 1000] s", "",
        "![Fig. 5](fig5_time_evolution.png)", "", cap5 +
        " The paper's Fig. 5 shows errors of order 1 m on its rougher seabed; ours are "
        "centimetres on the smoother terrain model, so the magnitudes are not "
        "comparable, only the smooth, unsaturated behaviour is.", "",
    ])
    files["report.md"] = report
    files["tables.json"] = json.dumps({
        "table2": t2, "table3": t3, "table3b": t3b, "table4": t4, "table_6dof": t6,
        "fig2": info2, "fig3": info3,
        "wall_s": round(wall, 2)}, indent=2, default=float) + "\n"
    say("done")
    return files
