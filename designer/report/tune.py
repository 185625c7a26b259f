"""The files of ``bottomfollow tune``: ``config.toml``, ``tune.json``, ``report.md`` and PNGs.

:func:`tune_files` renders a :class:`~bottomfollow.designer.tune.TuneResult`; nothing is
written here (the CLI writes the folder, :mod:`bottomfollow.designer.cli.output`). The
files depend only on the inputs (survey, base configuration, options): no date, no wall
time, no host, no backend, so the same inputs give byte-identical files, locally or on a
dask cluster.

Every sentence of the report that judges a result is computed by a ``verdict_*``
function below from the numbers beside it and states its rule; a negative verdict
contains the word ``NOT``.
"""

from __future__ import annotations

import io
import json
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..seabed import Seabed
from ..sim.metrics import _json_clean
from ..tune import (
    BASE_KEY,
    BASELINES,
    T_SS_FRACTION,
    CandidateResult,
    TuneResult,
)
from .paper import Verdict

__all__ = ["WIN_TARGET", "count_wins", "tune_files", "verdict_contact", "verdict_pitch",
           "verdict_wins_both"]

#: Fraction of held-out cuts on which the tuned design should beat both baselines.
WIN_TARGET = 0.8
#: Names of the figures.
FIGURES = ("survey_map.png", "spectrum.png", "held_out_e_ss_inf.png")
CONTROLLERS = ("regulator", *BASELINES)
SCENARIO_DISTURBED = ("disturbed scenario (the base's [disturbance] noise and autopilot "
                      "disturbance bounds, a 2 cm/s current, 5 % dropouts, 1 % outliers)")
SCENARIO_NOMINAL = "nominal scenario (no disturbance)"
_ENDPOINTS = re.compile(r"from \(([^,]+), ([^)]+)\) to \(([^,]+), ([^)]+)\) m grid-local")


def _flown(r: TuneResult) -> list[str]:
    """Keys of ``r.test_runs`` in report order: the chosen design, the baselines, the base."""
    return [k for k in (*CONTROLLERS, BASE_KEY) if k in r.test_runs]


def _label(key: str) -> str:
    return {"regulator": "tuned regulator", BASE_KEY: "base design"}.get(key, key)


def _finite(v: Any) -> bool:
    return v is not None and isinstance(v, int | float) and math.isfinite(float(v))


def _f(v: Any, nd: int = 3) -> str:
    return f"{float(v):.{nd}f}" if _finite(v) else "n/a"


def beats(a: Any, b: Any) -> bool:
    """``a`` beats ``b`` (errors, smaller is better): ``a < b``, a finite ``a`` beats a
    non-finite ``b``, a non-finite ``a`` beats nothing."""
    if not _finite(a):
        return False
    if not _finite(b):
        return True
    return float(a) < float(b)


def count_wins(runs: Mapping[str, Sequence[Mapping[str, Any]]]) -> dict[str, Any]:
    """Per held-out cut, does the regulator's ``e_ss_inf`` beat each baseline's, and both?

    Returns
    -------
    dict
        ``per_cut`` (list of ``{baseline: bool, "both": bool}``), ``n``, and the counts
        ``both`` and one per baseline.
    """
    reg = runs["regulator"]
    per = []
    for j, m in enumerate(reg):
        row = {b: beats(m["e_ss_inf"], runs[b][j]["e_ss_inf"]) for b in BASELINES}
        row["both"] = all(row[b] for b in BASELINES)
        per.append(row)
    out: dict[str, Any] = {"per_cut": per, "n": len(per),
                           "both": sum(1 for r in per if r["both"])}
    for b in BASELINES:
        out[b] = sum(1 for r in per if r[b])
    return out


def verdict_wins_both(wins: int, n: int, target: float = WIN_TARGET) -> Verdict:
    """The tuned design beats both baselines on ``wins`` of ``n`` held-out cuts."""
    frac = wins / n if n else 0.0
    rule = (f"rule: a cut is won when the tuned regulator's e_ss_inf is below both "
            f"simple's and pid's; the target is {100 * target:g} % of the held-out cuts")
    ok = frac >= target
    word = "meets" if ok else "does NOT meet"
    return Verdict(ok, f"the tuned design beats both baselines on {wins} of {n} held-out cuts "
                       f"({100 * frac:.0f} %), which {word} the target ({rule})")


def verdict_contact(runs: Sequence[Mapping[str, Any]], min_alt: float, name: str) -> Verdict:
    """No held-out run of ``name`` came closer to the seabed than ``min_alt`` (m)."""
    alts = [m["altitude_min"] for m in runs]
    bad = sum(1 for a in alts if not _finite(a) or float(a) < min_alt)
    low = min((float(a) for a in alts if _finite(a)), default=float("nan"))
    rule = f"rule: contact when the altitude falls below {min_alt:g} m"
    if bad:
        return Verdict(False, f"{name} does NOT keep clear of the seabed: {bad} of {len(alts)} "
                              f"held-out runs come closer (lowest altitude {_f(low, 2)} m; "
                              f"{rule})")
    return Verdict(True, f"{name} keeps clear of the seabed on all {len(alts)} held-out runs "
                         f"(lowest altitude {_f(low, 2)} m; {rule})")


def verdict_pitch(runs: Sequence[Mapping[str, Any]], budget: float, name: str) -> Verdict:
    """No held-out run of ``name`` pitched beyond ``budget`` (deg)."""
    th = [m["theta_max_deg"] for m in runs]
    bad = sum(1 for t in th if not _finite(t) or float(t) > budget)
    top = max((float(t) for t in th if _finite(t)), default=float("nan"))
    rule = f"rule: the pitch budget is {budget:g} deg"
    if bad:
        return Verdict(False, f"{name} does NOT stay within the pitch budget: {bad} of {len(th)} "
                              f"held-out runs exceed it (max {_f(top, 1)} deg; {rule})")
    return Verdict(True, f"{name} stays within the pitch budget on all {len(th)} held-out runs "
                         f"(max {_f(top, 1)} deg; {rule})")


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


def config_file(r: TuneResult, command: str) -> str:
    """``config.toml``: the chosen configuration, with a header saying where it came from."""
    c = r.chosen
    head = [
        "# bottomfollow tune: the design chosen by simulation for a surveyed area.",
        f"# survey: {r.survey} (sha256 {r.survey_sha256})",
        f"# command: {command}",
        f"# base configuration: {r.base_source}; candidate {c.label}: N = {c.N}, "
        f"T_x = {c.T_x:.6g} m, amplitude = {c.amplitude:.6g} m, box half-width = "
        f"{c.half_width:.6g} m",
        f"# criterion: {r.options.criterion.value} of e_ss_inf over {len(r.train)} training "
        f"cuts = {_f(c.score, 4)} m ("
        + ("feasible" if c.feasible else "NOT feasible: " + c.why_infeasible) + ")",
        "# tune.json and report.md of the same folder give the candidates and the held-out runs.",
        "# Design it with: bottomfollow design config.toml",
        "",
    ]
    return "\n".join(head) + c.config_text


def _verdicts(r: TuneResult, wins: Mapping[str, Any]) -> list[Verdict]:
    out = [verdict_wins_both(int(wins["both"]), int(wins["n"]))]
    for b in BASELINES:
        n, w = int(wins["n"]), int(wins[b])
        out.append(Verdict(w * 2 > n, f"the tuned design beats {b} on {w} of {n} held-out cuts "
                           f"({'a' if w * 2 > n else 'NOT a'} majority; rule: lower e_ss_inf on "
                           "the cut)"))
    if BASE_KEY in r.test_runs:
        n = len(r.test_runs[BASE_KEY])
        w = sum(1 for a, b in zip(r.test_runs["regulator"], r.test_runs[BASE_KEY], strict=True)
                if beats(a["e_ss_inf"], b["e_ss_inf"]))
        out.append(Verdict(w * 2 > n, f"the tuned design beats the base design "
                           f"({r.base_source}: N = {r.base.exo.N}, T_x = {r.base.exo.T_x:g} m) "
                           f"on {w} of {n} held-out cuts ({'a' if w * 2 > n else 'NOT a'} "
                           "majority; rule: lower e_ss_inf on the cut)"))
    for ctrl in _flown(r):
        name = "the tuned regulator" if ctrl == "regulator" else (
            "the base design" if ctrl == BASE_KEY else ctrl)
        out.append(verdict_contact(r.test_runs[ctrl], r.options.min_altitude_m, name))
        out.append(verdict_pitch(r.test_runs[ctrl], r.pitch_budget_deg, name))
    c = r.chosen
    if c.feasible:
        out.append(Verdict(True, f"the chosen candidate {c.label} is feasible on the training "
                                 f"cuts (rule: altitude >= {r.options.min_altitude_m:g} m and "
                                 f"pitch <= {r.pitch_budget_deg:g} deg on every training run)"))
    else:
        out.append(Verdict(False, f"the chosen candidate {c.label} is NOT feasible on the "
                                  f"training cuts ({c.why_infeasible}); no candidate was, so the "
                                  f"best infeasible one was taken"))
    return out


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
                    "criterion": o.criterion.value, "pitch_budget_deg": r.pitch_budget_deg,
                    "min_altitude_m": o.min_altitude_m, "sensor": r.sensor,
                    "scenario": "disturbed" if o.disturbed else "nominal"},
        "criterion": {
            "name": o.criterion.value, "statistic": o.criterion.describe(),
            "of": "e_ss_inf (m) over the training cuts; a diverged run counts as inf",
            "feasible": f"altitude_min >= {o.min_altitude_m:g} m and theta_max_deg <= "
                        f"{r.pitch_budget_deg:g} deg on every training run",
            "ranking": "designed first, then feasible, then by the statistic, then candidate "
                       "order (base first, then the survey analysis' ranks)",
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
                   "score": r.chosen.score, "feasible": r.chosen.feasible},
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
    cleaned: dict[str, Any] = _json_clean(out)
    return cleaned


def _candidate_row(c: CandidateResult, chosen: str) -> str:
    a = c.analysis
    cov = _f(a.get("coverage"), 2) if a else "(base)"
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
            f"x{scale:g}{slope} | {cov} | {_f(c.score)} | {_f(alt, 2)} | {_f(pitch, 1)} | "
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
        f"{c.amplitude:.3g} m, box half-width {c.half_width:.3g} m "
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
        "(\"exo slope\": the law's slope from the exo-state).",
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
        "(gains.L2_poles); `coverage` = fraction of the followable slope energy the "
        "exo-system covers (survey analysis). Best first.",
        "",
        "| candidate | N | T_x (m) | amplitude (m) | box (m) | observer | coverage | score (m) | "
        "alt min (m) | pitch max (deg) | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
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
