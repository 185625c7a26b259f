"""The tables of ``bottomfollow paper``: Tables 2-4, 3b, the 6-DOF and the sensor checks.

Each ``table*`` function returns ``(data, markdown, verdicts)``: the plain data
of ``tables.json``, its section of ``report.md``, and the verdicts
(:mod:`.verdicts`) its text states.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...config import (
    TABLE2_K,
    TABLE2_L1,
    TABLE2_L2,
    Config,
    GainMode,
)
from ...controller.flags import FLAGS
from ...design import Design
from ...seabed import (
    Seabed,
)
from ...sim import Plant, SimOptions, SimResult, simulate
from ...sim.sixdof import SixDofParams
from .runs import PLACED, ROWS, T_FINAL, TABLE2_ROW, config_label
from .verdicts import (
    AZORES,
    ORACLE_EIG_A_K,
    ORACLE_EIG_A_L,
    PAPER_T3,
    PAPER_T4,
    RESIDUAL_TARGET,
    SIMPLE_REL_TOL,
    SINUSOID_TOL_M,
    Verdict,
    _cap,
    _conv_rule,
    _f,
    _finite,
    _ratio,
    verdict_agreement,
    verdict_at_most,
    verdict_close,
    verdict_converged,
    verdict_eigenvalues,
    verdict_wins,
)


def _eig_str(pairs: list[list[float]]) -> str:
    out = []
    for re, im in pairs:
        out.append(f"{re:.4g}" if abs(im) < 1e-12 else f"{re:.4g} {'+' if im > 0 else '-'} "
                   f"{abs(im):.4g}j")
    return ", ".join(out)


def _eig_err(pairs: list[list[float]], oracle: list[complex], relative: bool = False) -> float:
    got = [complex(a, b) for a, b in pairs]
    if len(got) != len(oracle):
        return math.inf
    # match each oracle to its nearest computed eigenvalue
    return max(min(abs(g - r) for g in got) / (abs(r) if relative else 1.0) for r in oracle)


def table2(cfg: Config, d: Design, d_lqr: Design
           ) -> tuple[dict[str, Any], str, dict[str, Verdict]]:
    """Table 2: gains and eigenvalues against the design notes, item 2 oracles."""
    j, jl = d.to_json(), d_lqr.to_json()
    errK = _eig_err(j["eig_A_K"], ORACLE_EIG_A_K)
    errL = _eig_err(j["eig_A_L"], ORACLE_EIG_A_L)
    rel = max(_eig_err(j["eig_A_K"], ORACLE_EIG_A_K, True),
              _eig_err(j["eig_A_L"], ORACLE_EIG_A_L, True))
    max_re = max(re for re, _ in [*j["eig_A_K"], *j["eig_A_L"]])
    slow = min(j["eig_A_L"], key=lambda p: abs(p[0]))
    label = config_label(cfg)
    st = j["stability"]
    data = {"config": label,
            "given": {k: j[k] for k in ("gains", "eig_A_K", "eig_A_L")},
            "lqr": {k: jl[k] for k in ("gains", "eig_A_K", "eig_A_L")},
            "oracle_max_abs_err": {"eig_A_K": errK, "eig_A_L": errL},
            "oracle_max_rel_err": rel,
            "regulator_residual_test": j["regulator"]["residual_test"],
            "regulator_residual_collocation": j["regulator"]["residual_collocation"],
            "stability": {k: st[k] for k in
                          ("lambda_critical", "lambda_star_integral", "lambda_star_bound")}}

    def g(js: dict[str, Any], key: str) -> str:
        return json.dumps([[round(x, 4) for x in r] if isinstance(r, list) else round(r, 4)
                           for r in js["gains"][key]])

    v_eig = verdict_eigenvalues(rel, max_re)
    v_res = verdict_at_most(j["regulator"]["residual_test"], RESIDUAL_TARGET,
                            quantity="the off-grid residual of eq. (10)",
                            source="design notes, item 14")
    lam = min(cfg.autopilot.lambda_u, cfg.autopilot.lambda_q)
    lc, ls = st["lambda_critical"], st["lambda_star_integral"]
    bw_ok = _finite(lc) and lam > lc
    sg_ok = _finite(ls) and lam >= ls
    bw = Verdict(bw_ok, f"the autopilot bandwidth min(lambda_u, lambda_q) = {lam:g} 1/s "
                 f"{'is above' if bw_ok else 'is NOT above'} the critical {lc:.3g} 1/s (rule: the "
                 "linearised loop is Hurwitz above lambda_critical, design notes, item 9); the "
                 f"small-gain condition of eq. (26) (lambda* = {ls:.3g} 1/s integral form, "
                 f"{st['lambda_star_bound']:.3g} 1/s closed form) "
                 f"{'is met' if sg_ok else 'is NOT met'} at {lam:g} 1/s and is "
                 f"{_ratio(ls / lc) if _finite(ls, lc) and lc > 0 else 'n/a'} times "
                 "lambda_critical")
    given = (" (= paper Table 2)" if cfg.gains.mode == GainMode.GIVEN and not cfg.gains.L2_poles
             and (cfg.gains.K, cfg.gains.L1, cfg.gains.L2) == (TABLE2_K, TABLE2_L1, TABLE2_L2)
             else "")
    md = [f"## Table 2: gains and closed-loop eigenvalues ({label}, N = {cfg.exo.N}, "
          f"T_x = {cfg.exo.T_x:g} m)", "",
          "| | config | K | L1 | L2 | eig(A_K) | eig(A_L) |", "|---|---|---|---|---|---|---|",
          f"| ours, `{cfg.gains.mode}`{given} | {label} | {g(j, 'K')} | {g(j, 'L1')} | "
          f"{g(j, 'L2')} | "
          f"{_eig_str(j['eig_A_K'])} | {_eig_str(j['eig_A_L'])} |",
          "| design notes, item 2 oracle (paper Table 2 gains) | - | | | | "
          "-13.551, -0.1989 +/- 0.1827j | -2.0282 +/- 0.5568j, "
          "-1.7819, -0.03192, -0.00903 +/- 0.01183j |",
          f"| ours, `lqr` (unit weights, comparison) | {label} with gains.mode = lqr | "
          f"{g(jl, 'K')} | {g(jl, 'L1')} | {g(jl, 'L2')} | {_eig_str(jl['eig_A_K'])} | "
          f"{_eig_str(jl['eig_A_L'])} |", "",
          f"Agreement: {v_eig}. The largest absolute distance is {max(errK, errL):.1e}; the "
          f"oracles are quoted to 4-5 significant digits. The slowest mode of A_L is "
          f"{_eig_str([slow])} (time constant 1/|Re| = {1 / abs(slow[0]):.0f} s). Regulator "
          f"equations: residual {j['regulator']['residual_collocation']:.1e} at the "
          f"collocation nodes; {v_res}. Stability: {bw}. The LQR gains are not the paper's "
          "and are only a comparison."]
    return data, "\n".join(md), {"table2_eigenvalues": v_eig, "table2_residual": v_res,
                                 "table2_bandwidth": bw}


def table3(runs: dict[str, dict[str, SimResult]], configs: dict[str, dict[str, str]],
           cfg_describe: Mapping[str, str] | None = None, slow_tau_s: float | None = None
           ) -> tuple[dict[str, Any], str, dict[str, Verdict]]:
    """Table 3: steady-state error norms; ``configs[seabed][label]`` names each row's config."""
    data: dict[str, Any] = {}
    md = ["## Table 3: steady-state error norms (nominal vehicle, no noise)", ""]
    some = next(iter(next(iter(runs.values())).values())).metrics
    desc = ""
    if cfg_describe:
        desc = " Real seabeds: " + "; ".join(f"`{k}` is {v}" for k, v in cfg_describe.items()) \
            + "."
    md.append(f"Window [t_ss, t_f] = [{some['t_ss']:g}, {some['t_f']:g}] s; "
              "e_2 = sqrt(int e^2 dt) over it (m s^0.5), RMS = e_2 / sqrt(t_f - t_ss) (m), "
              "e_inf = max |e| (m). design notes, item 12: the paper's window/normalisation is "
              "unclear (its e_2 < e_inf on the sinusoid), so compare e_inf first. The paper's "
              "numbers stand only beside the cases it ran: the sinusoid, and its own real "
              f"seabed (Azores), which is not available here and has rows of its own.{desc} "
              f"{_cap(_conv_rule(some))}.")
    md += ["", "| seabed | controller | config | ours e_2 | ours RMS | ours e_inf | paper e_2 | "
           "paper e_inf | converged |", "|---|---|---|---|---|---|---|---|---|"]
    for sbname, per in runs.items():
        data[sbname] = {}
        for label, r in per.items():
            m = r.metrics
            p = PAPER_T3["sinusoid"].get(label) if sbname == "sinusoid" else None
            row = {k: m[k] for k in ("e_ss_2", "e_ss_inf", "e_ss_rms", "t_ss", "t_f",
                                     "converged", "altitude_min", "theta_max_deg")}
            row["paper"] = list(p) if p else None
            row["config"] = configs[sbname][label]
            data[sbname][label] = row
            md.append(f"| {sbname} | {label} | {row['config']} | {_f(m['e_ss_2'])} | "
                      f"{_f(m['e_ss_rms'])} | {_f(m['e_ss_inf'])} | "
                      f"{_f(p[0], 2) if p else '-'} | {_f(p[1], 2) if p else '-'} | "
                      f"{m['converged']} |")
    for ctrl, (p2, pinf) in PAPER_T3["real"].items():
        md.append(f"| {AZORES} | {ctrl} | - | - | - | - | {p2:.2f} | {pinf:.2f} | - |")

    verdicts: dict[str, Verdict] = {}
    sin = data["sinusoid"]
    sreg, ssim = sin["regulator"]["e_ss_inf"], sin["simple"]["e_ss_inf"]
    preg, psim = PAPER_T3["sinusoid"]["regulator"][1], PAPER_T3["sinusoid"]["simple"][1]
    verdicts["sinusoid_regulator"] = verdict_agreement(
        sreg, preg, SINUSOID_TOL_M, subject="our regulator's", one_sided=True)
    verdicts["sinusoid_simple"] = verdict_agreement(
        ssim, psim, SIMPLE_REL_TOL * psim, subject="our simple controller's")
    verdicts["sinusoid_wins"] = verdict_wins(sreg, ssim)
    verdicts["sinusoid_converged"] = verdict_converged(
        {lab: bool(r["converged"]) for lab, r in sin.items()}, what="sinusoid run", rows="runs",
        criterion="converged as defined above")
    md += ["", f"Sinusoid ({sin['regulator']['config']}): "
           f"{_cap(str(verdicts['sinusoid_regulator']))}. "
           f"{_cap(str(verdicts['sinusoid_simple']))}. "
           f"{_cap(str(verdicts['sinusoid_wins']))}; in the paper the factor is "
           f"{psim / preg:.1f}. {_cap(str(verdicts['sinusoid_converged']))}. Our e_2 differs "
           "from the paper's because its normalisation is unknown."]

    real = [k for k in data if k != "sinusoid"]

    def best(k: str) -> str:
        return min(data[k], key=lambda lab: (data[k][lab]["e_ss_inf"]
                                             if _finite(data[k][lab]["e_ss_inf"]) else math.inf))

    lines = []
    for k in real:
        row = data[k]
        vt = verdict_wins(row[TABLE2_ROW]["e_ss_inf"], row["simple"]["e_ss_inf"],
                          name_a=TABLE2_ROW, name_b="simple")
        vp = verdict_wins(row[PLACED]["e_ss_inf"], row["simple"]["e_ss_inf"],
                          name_a=PLACED, name_b="simple")
        vpid = verdict_wins(row[PLACED]["e_ss_inf"], row["pid"]["e_ss_inf"],
                            name_a=PLACED, name_b="pid")
        verdicts[f"{k}_table2_vs_simple"] = vt
        verdicts[f"{k}_placed_vs_simple"] = vp
        verdicts[f"{k}_placed_vs_pid"] = vpid
        lines.append(f"{k}: {vt}; {vp}; {vpid}; smallest e_inf: {best(k)}")
    wins = [k for k in real if best(k) == PLACED]
    tau = (f" (Table 2's slowest seabed-observer mode has a time constant of "
           f"{slow_tau_s:.0f} s, Table 2 above)" if slow_tau_s else "")
    clamp = []
    for k in real:
        r = runs[k][PLACED]
        if int(r.metrics.get("flags_or", 0)) & FLAGS["TABLE_CLAMPED"]:
            clamp.append(k)
    md += ["", "Real transects, regulator against the simple controller and the PID "
           f"altitude hold{tau}. " + ". ".join(f"On {s}" for s in lines) + ".",
           "", f"`{PLACED}` has the smallest e_inf on "
           + (", ".join(wins) if wins else "none of the real transects")
           + (f"; not on {', '.join(k + ' (best: ' + best(k) + ')' for k in real if k not in wins)}"
              if len(wins) < len(real) else "") + ". "
           + (f"The exo-state estimate left the regulator's table (flag TABLE_CLAMPED: the "
              f"simple law takes over) in the `{PLACED}` run on {', '.join(clamp)}"
              if clamp else f"The exo-state estimate never left the table (no TABLE_CLAMPED) "
              f"in the `{PLACED}` runs") + ". "
           "Portsmouth's sand waves (wavelength 10-20 m) are far shorter than T_x = 100 m, "
           "which an N = 1 exo-system cannot represent. pid is a conventional altitude-hold "
           f"baseline (not in the paper). The paper's real-seabed figures ({AZORES}) are "
           "listed once; they are not comparable to our transects."]
    return data, "\n".join(md), verdicts


def survey_table(rows: list[dict[str, Any]], length_m: float, seed: int,
                 configs: Mapping[str, str] | None = None
                 ) -> tuple[dict[str, Any], str, dict[str, Verdict]]:
    """Table 3b: random Monterey transects; ``configs[label]`` names each row's config."""
    labels = list(ROWS)
    configs = dict(configs or {})
    wins = {lab: 0 for lab in labels}
    for r in rows:
        wins[min(labels, key=lambda lab: r[lab] if _finite(r[lab]) else math.inf)] += 1
    reg = PLACED
    beats = {lab: sum(bool(_finite(r[reg]) and (not _finite(r[lab]) or r[reg] < r[lab]))
                      for r in rows) for lab in labels if lab != reg}
    med = {lab: float(np.median([r[lab] for r in rows])) for lab in labels}
    md = [f"## Table 3b: {len(rows)} random transects of the Monterey grid", "",
          f"Straight {length_m:g} m cuts of `monterey_canyon_grid.npz` (seed {seed}, "
          "steepest 10 m slope <= 25 deg), each run 1000 s from 5 m above the target, "
          "nominal; e_inf over [600, 1000] s (m).", "",
          "| controller | config | median e_inf | smallest e_inf on |", "|---|---|---|---|"]
    md += [f"| {lab} | {configs.get(lab, '-')} | {med[lab]:.3f} | {wins[lab]} of {len(rows)} |"
           for lab in labels]
    n = len(rows)
    majority = {lab: b > n / 2 for lab, b in beats.items()}
    v = Verdict(all(majority.values()) and n > 0,
                f"`{reg}` {'beats' if all(majority.values()) and n > 0 else 'does NOT beat'} "
                "every other controller on most cuts (rule: smaller e_inf on more than half of "
                f"the {n}): " + ", ".join(f"{lab} on {b} of {n}" for lab, b in beats.items()))
    md += ["", _cap(str(v)) + "."]
    return {"length_m": length_m, "seed": seed, "rows": rows, "median": med, "wins": wins,
            "beats": beats, "config": configs}, "\n".join(md), {"survey": v}


def table4(mcs: dict[str, dict[str, dict[str, Any]]], runs: int, seed: int
           ) -> tuple[dict[str, Any], str, dict[str, Verdict]]:
    """Table 4: Monte Carlo; each ``mcs[seabed][label]`` carries its ``config`` label."""
    md = ["## Table 4: Monte Carlo, Table 1 parameters +/-20 % (uniform)", "",
          f"{runs} runs per row, seed {seed}, nominal design (rows as in Table 3), window "
          "[600, 1000] s. Variance: sample variance (ddof = 1). The paper's Table 4 is on its "
          f"own real seabed ({AZORES}) and is listed in rows of its own.", "",
          "| seabed | controller | config | norm | ours mean | var | min | max | paper mean | "
          "var | min | max | converged |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for sbname, per in mcs.items():
        for label, j in per.items():
            for norm in ("e_ss_2", "e_ss_inf"):
                s = j[norm]
                md.append(f"| {sbname} | {label} | {j.get('config', '-')} | {norm} | "
                          f"{_f(s['mean'])} | {_f(s['var'], 4)} | {_f(s['min'])} | "
                          f"{_f(s['max'])} | - | - | - | - | {j['converged_fraction']:.2f} |")
    for ctrl, norms in PAPER_T4.items():
        for norm, p in norms.items():
            md.append(f"| {AZORES} | {ctrl} | - | {norm} | - | - | - | - | {p[0]:.2f} | "
                      f"{p[1]:.2f} | {p[2]:.2f} | {p[3]:.2f} | - |")
    verdicts: dict[str, Verdict] = {}
    verdicts["table4_converged"] = verdict_converged(
        {f"{sb}/{lab}": j["converged_fraction"] for sb, per in mcs.items()
         for lab, j in per.items()}, what="Monte Carlo trajectory",
        criterion="each run converged as defined under Table 3")
    lines = []
    for sbname, per in mcs.items():
        for label in (PLACED, TABLE2_ROW):
            if label not in per:
                continue
            v = verdict_wins(per[label]["e_ss_inf"]["mean"], per["simple"]["e_ss_inf"]["mean"],
                             name_a=label, name_b="simple", quantity="mean e_inf")
            verdicts[f"table4_{sbname}_{label}"] = v
            lines.append(f"on {sbname}, {v}")
    pr, ps = PAPER_T4["regulator"]["e_ss_inf"][0], PAPER_T4["simple"]["e_ss_inf"][0]
    md += ["", f"Robustness: {verdicts['table4_converged']}. " + ". ".join(
        _cap(s) for s in lines) + f". In the paper's Table 4 the regulator's mean e_inf is "
           f"{pr:.2f} m against {ps:.2f} m for its simple controller (a factor {ps / pr:.2f}); "
           "absolute values are not comparable (different seabed, unclear normalisation)."]
    return ({"runs": runs, "seed": seed, "results": mcs, "paper": PAPER_T4,
             "paper_seabed": "Azores (not available here)"}, "\n".join(md), verdicts)


def table_6dof(cases: dict[str, tuple[Config, Design, Seabed]]
               ) -> tuple[dict[str, Any], str, dict[str, Verdict]]:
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
          "| case | config | plant | e_inf (m) | e_2 | dz (m) | peak pitch (deg) | converged |",
          "|---|---|---|---|---|---|---|---|"]
    verdicts: dict[str, Verdict] = {}
    for name, (cfg, d, sb) in cases.items():
        runs = {k: simulate(cfg, sb, "regulator", o, design=d, backend="c")
                for k, o in plants.items()}
        ref = runs["vertical"].log
        win = ref["t"] >= 600.0
        data[name] = {}
        label = config_label(cfg)
        for k, r in runs.items():
            m = r.metrics
            dz = (float(np.max(np.abs(r.log["z"][win] - ref["z"][win])))
                  if len(r.log["z"]) == len(ref["z"]) else float("nan"))
            data[name][k] = {"e_ss_inf": m["e_ss_inf"], "e_ss_2": m["e_ss_2"], "dz_m": dz,
                             "theta_max_deg": m["theta_max_deg"], "converged": m["converged"],
                             "config": label}
            md.append(f"| {name} | {label} | {k} | {_f(m['e_ss_inf'])} | {_f(m['e_ss_2'])} | "
                      f"{'-' if k == 'vertical' else _f(dz)} | {_f(m['theta_max_deg'], 1)} | "
                      f"{m['converged']} |")
        verdicts[f"6dof_{name}"] = verdict_close(
            data[name]["6dof-paper"]["e_ss_inf"], data[name]["vertical"]["e_ss_inf"],
            name=f"{name}: 6dof-paper")
    remus = {n: data[n]["6dof (REMUS 100)"] for n in data}
    n_ok = sum(bool(r["converged"]) for r in remus.values())
    pitch = max((r["theta_max_deg"] for r in remus.values() if _finite(r["theta_max_deg"])),
                default=float("nan"))
    vert_pitch = max((data[n]["vertical"]["theta_max_deg"] for n in data
                      if _finite(data[n]["vertical"]["theta_max_deg"])), default=float("nan"))
    verdicts["6dof_remus"] = Verdict(
        n_ok == len(remus),
        f"the published REMUS 100 set {'converges' if n_ok == len(remus) else 'does NOT converge'}"
        f" in every case ({n_ok} of {len(remus)} converge; rule: converged as defined under "
        f"Table 3); its peak pitch is at most "
        f"{pitch:.1f} deg, against up to {vert_pitch:.1f} deg in the vertical-plane runs")
    md += ["", "With the paper's inner-loop assumptions: "
           + ". ".join(_cap(str(verdicts[f"6dof_{n}"])) for n in data) + ". "
           + _cap(str(verdicts["6dof_remus"])) + "."]
    return data, "\n".join(md), verdicts


def table_sensor(cases: dict[str, tuple[Config, Seabed]], preset: str
                 ) -> tuple[dict[str, Any], str, dict[str, Verdict]]:
    """The paper's results with a real echo sounder (``preset``) instead of its altimeter.

    For each case: the regulator through ``bf_step_range`` (designed for the sensor),
    the same regulator built for the ideal altimeter and fed the raw range
    (``bf_step``: what the paper's design does with a real sounder), and the two
    baselines with tilt compensation. Nominal runs, window [600, 1000] s.
    """
    data: dict[str, Any] = {}
    md = [f"## The real echo sounder: `{preset}` instead of the ideal altimeter", "",
          "Tables 3-4 above use the paper's altimeter (the vertical distance below the "
          f"vehicle). Here the plant measures with the `{preset}` preset (README, "
          "\"Sensors\"): a body-fixed beam, its cone, rate, latency and noise. `regulator` "
          "is designed for it (`bf_step_range`, design notes, item 15); `regulator (range "
          "as altitude)` is the same design built for the ideal altimeter and fed the raw "
          "range; `simple` and `pid` get the range times max(0.707, cos(pitch)).", "",
          "| case | config | controller | e_inf (m) | min altitude (m) | q_ref rms (rad/s) "
          "| converged |", "|---|---|---|---|---|---|---|"]
    verdicts: dict[str, Verdict] = {}
    for name, (base, sb) in cases.items():
        cfg = dataclasses.replace(base, sensor=dataclasses.replace(base.sensor, preset=preset))
        before = dataclasses.replace(base, sensor=dataclasses.replace(base.sensor,
                                                                      preset="ideal"))
        flown = SimOptions(t_final=T_FINAL, log_dt=None, sensor=preset)
        runs = {"regulator": simulate(cfg, sb, "regulator", flown, backend="c"),
                "regulator (range as altitude)": simulate(before, sb, "regulator", flown,
                                                          backend="c"),
                "simple": simulate(cfg, sb, "simple", flown, backend="c"),
                "pid": simulate(cfg, sb, "pid", flown, backend="c")}
        data[name] = {k: {kk: r.metrics[kk] for kk in ("e_ss_inf", "altitude_min",
                                                       "q_ref_rms", "converged")}
                      for k, r in runs.items()}
        for k, r in runs.items():
            m = r.metrics
            md.append(f"| {name} ({preset}) | {config_label(base)} | {k} | {_f(m['e_ss_inf'])} | "
                      f"{_f(m['altitude_min'], 2)} | {_f(m['q_ref_rms'])} | "
                      f"{m['converged']} |")
        reg = data[name]["regulator"]
        safe = [k for k, v in data[name].items() if v["altitude_min"] >= 1.0]
        best = min(data[name], key=lambda k: data[name][k]["e_ss_inf"])
        verdicts[f"sensor_{name}"] = Verdict(
            reg["altitude_min"] >= 1.0 and best == "regulator",
            f"{name}: the regulator through bf_step_range "
            + ("keeps" if reg["altitude_min"] >= 1.0 else "does NOT keep")
            + f" at least 1 m of altitude ({_f(reg['altitude_min'], 2)} m) and "
            + ("has" if best == "regulator" else "does NOT have")
            + f" the smallest e_inf ({_f(reg['e_ss_inf'])} m; smallest: {best}); "
            f"{len(safe)} of {len(runs)} controllers keep 1 m (rule: contact below 1 m of "
            "altitude at any time of the run; e_inf on the window)")
    md += ["", " ".join(_cap(str(v)) + "." for v in verdicts.values())]
    return data, "\n".join(md), verdicts
