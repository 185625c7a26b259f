"""The files of ``bottomfollow tune``: ``config.toml``, ``tune.json``, ``report.md``."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...strictjson import clean
from ...tune import (
    T_SS_FRACTION,
    CandidateResult,
    TuneResult,
)
from .figures import _cut_json, _stats, fig_errors, fig_spectrum, fig_survey
from .verdicts import _f, _finite, _flown, _label, _verdicts, count_wins

SCENARIO_DISTURBED = ("disturbed scenario (the base's [disturbance] noise and autopilot "
                      "disturbance bounds, a 2 cm/s current, 5 % dropouts, 1 % outliers)")
SCENARIO_NOMINAL = "nominal scenario (no disturbance)"


def config_file(r: TuneResult, command: str) -> str:
    """``config.toml``: the chosen configuration, with a header saying where it came from."""
    c = r.chosen
    head = [
        "# bottomfollow tune: the design chosen by simulation for a surveyed area.",
        f"# survey: {r.survey} (sha256 {r.survey_sha256})",
        f"# command: {command}",
        f"# base configuration: {r.base_source}; candidate {c.label}: N = {c.N}, "
        f"T_x = {c.T_x:.6g} m, amplitude = {c.amplitude:.6g} m, box half-width = "
        f"{c.half_width:.6g} m, echo-sounder mount = {c.mount_deg:g} deg",
        f"# criterion: {r.options.criterion.value} of e_ss_inf over {len(r.train)} training "
        f"cuts = {_f(c.score, 4)} m ("
        + ("feasible" if c.feasible else "NOT feasible: " + c.why_infeasible) + ")",
        "# tune.json and report.md of the same folder give the candidates and the held-out runs.",
        "# Design it with: bottomfollow design config.toml",
        "",
    ]
    return "\n".join(head) + c.config_text


def tune_json(r: TuneResult, command: str) -> dict[str, Any]:
    """The ``tune.json`` object."""
    g = r.grid
    o = r.options
    wins = count_wins(r.test_runs)
    out: dict[str, Any] = {
        "survey": {"path": r.survey, "sha256": r.survey_sha256, "shape": list(g.depth.shape),
                   "dx": g.dx, "dy": g.dy, "crs": g.crs, "x0": g.x0, "y0": g.y0,
                   "covered_fraction": float(np.mean(np.isfinite(g.depth)))},
        "command": command,
        "base_config": r.base_source,
        "options": {"train_cuts": o.train_cuts, "test_cuts": o.test_cuts,
                    "cut_length_m": r.cut_length_m, "t_final": o.t_final,
                    "t_ss": T_SS_FRACTION * o.t_final, "seed": o.seed,
                    "max_candidates": o.max_candidates, "max_harmonics": o.max_harmonics,
                    "observer_scales": list(o.observer_scales),
                    "mounts_deg": list(o.mounts_deg),
                    "criterion": o.criterion.value, "pitch_budget_deg": r.pitch_budget_deg,
                    "min_altitude_m": o.min_altitude_m, "sensor": r.sensor,
                    "scenario": "disturbed" if o.disturbed else "nominal"},
        "criterion": {
            "name": o.criterion.value, "statistic": o.criterion.describe(),
            "of": "e_ss_inf (m) over the training cuts; a diverged run counts as inf",
            "feasible": f"altitude_min >= {o.min_altitude_m:g} m and theta_max_deg <= "
                        f"{r.pitch_budget_deg:g} deg on every training run",
            "ranking": "designed first, then feasible, then by the statistic, then candidate "
                       "order (base first, then the survey analysis' ranks); only a feasible "
                       "candidate is chosen",
        },
        "cuts": {"length_m": r.cut_length_m,
                 "spacing_m": float(r.train[0].spacing) if r.train else None,
                 "train": [_cut_json(sb, s) for sb, s in zip(r.train, r.seeds_train,
                                                             strict=True)],
                 "test": [_cut_json(sb, s) for sb, s in zip(r.test, r.seeds_test, strict=True)]},
        "spectrum": {"n_cuts": r.spectrum.n_cuts, "segment_m": r.spectrum.segment_m,
                     "depth_variance": r.spectrum.depth_variance,
                     "slope_variance": r.spectrum.slope_variance,
                     "band": None if r.band is None else {
                         "k_low": r.band.k_low, "k_high": r.band.k_high,
                         "k_cutoff": r.band.k_cutoff, "k_dominant": r.band.k_dominant,
                         "wavelengths_m": list(r.band.wavelengths_m),
                         "dominant_wavelength_m": r.band.dominant_wavelength_m}},
        "candidates": [c.to_json() for c in r.candidates],
        "chosen": {"label": r.chosen.label, "N": r.chosen.N, "T_x": r.chosen.T_x,
                   "amplitude": r.chosen.amplitude, "half_width": r.chosen.half_width,
                   "mount_deg": r.chosen.mount_deg,
                   "score": r.chosen.score, "feasible": r.chosen.feasible,
                   "held_out_clear": r.held_out_clear},
        "held_out": {
            "runs": {c: list(r.test_runs[c]) for c in _flown(r)},
            "e_ss_inf": {c: _stats([m["e_ss_inf"] for m in r.test_runs[c]])
                         for c in _flown(r)},
            "contact": {c: sum(1 for m in r.test_runs[c] if not _finite(m["altitude_min"])
                               or m["altitude_min"] < o.min_altitude_m) for c in _flown(r)},
            "theta_max_deg": {c: max((m["theta_max_deg"] for m in r.test_runs[c]
                                      if _finite(m["theta_max_deg"])), default=None)
                              for c in _flown(r)},
            "wins": wins,
        },
        "verdicts": [{"ok": v.ok, "text": v.text} for v in _verdicts(r, wins)],
        "pid_search": dict(r.pid_search),
        "warnings": list(r.warnings),
    }
    cleaned: dict[str, Any] = clean(out)
    return cleaned


def _candidate_row(c: CandidateResult, chosen: str) -> str:
    a = c.analysis
    cov = _f(a.get("coverage"), 2) if "rank" in a else "(base)"
    if c.error is not None:
        status = f"not designed: {c.error}"
    elif c.feasible:
        status = "feasible"
    else:
        status = f"infeasible: {c.why_infeasible}"
    name = f"**{c.label}**" if c.label == chosen else c.label
    pitch = max((m["theta_max_deg"] for m in c.per_cut if _finite(m["theta_max_deg"])),
                default=None)
    alt = min((m["altitude_min"] for m in c.per_cut if _finite(m["altitude_min"])),
              default=None)
    scale = a.get("observer_scale", 1.0) if a else 1.0
    slope = "" if not a or a.get("tracker", True) else ", exo slope"
    return (f"| {name} | {c.N} | {c.T_x:.2f} | {c.amplitude:.3f} | {c.half_width:.3f} | "
            f"x{scale:g}{slope} | {c.mount_deg:g} | {cov} | {_f(c.score)} | {_f(alt, 2)} | "
            f"{_f(pitch, 1)} | "
            f"{status} |")


def report_md(r: TuneResult, command: str, j: Mapping[str, Any]) -> str:
    """``report.md``."""
    o = r.options
    c = r.chosen
    g = r.grid
    ho = j["held_out"]
    wins = ho["wins"]
    verdicts = j["verdicts"]
    lines = [
        "# bottomfollow tune",
        "",
        f"Survey `{r.survey}` (sha256 `{r.survey_sha256}`), {g.depth.shape[0]} x "
        f"{g.depth.shape[1]} cells of {g.dx:g} x {g.dy:g} m, "
        f"{100 * j['survey']['covered_fraction']:.0f} % covered. Base configuration "
        f"`{r.base_source}`.",
        "",
        f"Command: `{command}`",
        "",
        "## Result",
        "",
        f"Chosen: **{c.label}**, `N = {c.N}`, `T_x = {c.T_x:.4g} m`, amplitude "
        f"{c.amplitude:.3g} m, box half-width {c.half_width:.3g} m, echo sounder mounted "
        f"{c.mount_deg:g} deg forward "
        f"(`config.toml`; `bottomfollow design config.toml` designs it).",
        "",
    ]
    lines += [f"- {v['text']}." for v in verdicts]
    lines += [
        "",
        "## Method",
        "",
        f"{len(r.train) + len(r.test)} straight cuts of {r.cut_length_m:g} m lying in covered "
        f"cells, one seeded draw (seed {o.seed}): the first {len(r.train)} train, the other "
        f"{len(r.test)} are held out. The survey analysis (spectrum, followable band, "
        "candidates) sees only the training cuts. Every run: "
        f"{o.t_final:g} s at V_d = {r.base.mission.V_d:g} m/s, starting at the target depth "
        f"z_s(0) - h_d, metrics on [{T_SS_FRACTION * o.t_final:g}, {o.t_final:g}] s, the "
        + (SCENARIO_DISTURBED if o.disturbed else SCENARIO_NOMINAL)
        + f", echo sounder `{r.sensor}`; cut i has its own noise seed, the same for every "
        "controller flown over it.",
        "",
        "Candidates: the base configuration as it is, and each of the survey analysis' "
        f"{o.max_candidates} best proposals (up to N = {o.max_harmonics}) with each seabed "
        "observer of the factors " + ", ".join(f"{v:g}" for v in o.observer_scales)
        + " on the base's gains.L2_poles (extended to 2N + 1 poles with the spacing of its "
        "first two), each with the base's slope tracker and, if it has one, without it "
        "(\"exo slope\": the law's slope from the exo-state), each designed for and flown "
        "with the echo sounder mounted at each of " + ", ".join(f"{v:g}" for v in o.mounts_deg)
        + " deg (sensor.mount_deg; the base too, at each besides its own); the baselines "
        "fly the base's mount.",
        "",
        f"Criterion: the {o.criterion.describe()} of e_ss_inf over the training cuts (a "
        f"diverged run counts as inf). Feasible: {j['criterion']['feasible']}. Ranking: "
        f"{j['criterion']['ranking']}. The baseline `simple` uses the chosen "
        "configuration's gains; `pid` the gains its search found on the same training cuts "
        "with as many candidates as regulator designs were flown (`pid_search` in tune.json).",
        "",
        "## Survey and cuts",
        "",
        "![survey map](survey_map.png)",
        "",
        "## Spectrum",
        "",
    ]
    if r.band is not None:
        lo, hi = r.band.wavelengths_m
        lines.append(f"Followable band: wavelengths {lo:.1f} to {hi:.1f} m (dominant "
                     f"{r.band.dominant_wavelength_m:.1f} m); the chosen harmonics are at "
                     + ", ".join(f"{c.T_x / i:.1f} m" for i in range(1, c.N + 1)) + ".")
        lines.append("")
    lines += [
        "![spectrum](spectrum.png)",
        "",
        "## Candidates (training cuts)",
        "",
        f"`score` = {o.criterion.value} of e_ss_inf (m); `alt min` and `pitch max` are over "
        "all training runs; `observer` = the factor on the base's seabed observer poles "
        "(gains.L2_poles); `mount` = sensor.mount_deg (deg); `coverage` = fraction of the "
        "followable slope energy the exo-system covers (survey analysis). Best first.",
        "",
        "| candidate | N | T_x (m) | amplitude (m) | box (m) | observer | mount (deg) | "
        "coverage | score (m) | alt min (m) | pitch max (deg) | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [_candidate_row(x, c.label) for x in r.candidates]
    lines += [
        "",
        "## Held-out cuts",
        "",
        "e_ss_inf (m) per held-out cut; `base design` is the base configuration as it is "
        "(no tuning), for comparison.",
        "",
        "| cut | " + " | ".join(_label(c) for c in _flown(r)) + " | beats both baselines |",
        "|---|" + "---|" * len(_flown(r)) + "---|",
    ]
    for k, sb in enumerate(r.test):
        row = [_f(r.test_runs[ctrl][k]["e_ss_inf"]) for ctrl in _flown(r)]
        lines.append(f"| {sb.name} | " + " | ".join(row)
                     + f" | {'yes' if wins['per_cut'][k]['both'] else 'no'} |")
    lines += [
        "",
        "| controller | median e_ss_inf (m) | p95 | max | runs below "
        f"{o.min_altitude_m:g} m altitude | max pitch (deg) |",
        "|---|---|---|---|---|---|",
    ]
    for ctrl in _flown(r):
        s = ho["e_ss_inf"][ctrl]
        lines.append(f"| {_label(ctrl)} | {_f(s['median'])} | {_f(s['p95'])} | {_f(s['max'])} | "
                     f"{ho['contact'][ctrl]} | {_f(ho['theta_max_deg'][ctrl], 1)} |")
    lines += ["", "![held-out e_ss_inf](held_out_e_ss_inf.png)", ""]
    if r.warnings:
        lines += ["## Warnings", ""] + [f"- {w}" for w in r.warnings] + [""]
    return "\n".join(lines)


def tune_files(r: TuneResult, command: str) -> dict[str, str | bytes]:
    """Every output file of ``bottomfollow tune`` (nothing is written).

    Parameters
    ----------
    r : TuneResult
        From :func:`bottomfollow.designer.tune.tune`.
    command : str
        The command line to record (without options that do not change the result).

    Returns
    -------
    dict
        ``config.toml``, ``tune.json``, ``report.md`` and the PNG figures.
    """
    j = tune_json(r, command)
    return {
        "config.toml": config_file(r, command),
        "tune.json": json.dumps(j, indent=2, allow_nan=False) + "\n",
        "report.md": report_md(r, command, j),
        "survey_map.png": fig_survey(r),
        "spectrum.png": fig_spectrum(r),
        "held_out_e_ss_inf.png": fig_errors(r),
    }
