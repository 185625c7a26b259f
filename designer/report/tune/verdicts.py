"""The verdicts of ``bottomfollow tune``: wins, clearance, pitch, each stating its rule."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ...tune import (
    BASE_KEY,
    BASELINES,
    TuneResult,
)
from ..paper import Verdict

#: Fraction of held-out cuts on which the tuned design should beat both baselines.
WIN_TARGET = 0.8
CONTROLLERS = ("regulator", *BASELINES)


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



def _verdicts(r: TuneResult, wins: Mapping[str, Any]) -> list[Verdict]:
    """Clearance first (the tuned regulator's on the held-out cuts), then the wins."""
    out = [verdict_contact(r.test_runs["regulator"], r.options.min_altitude_m,
                           "the tuned regulator"),
           verdict_wins_both(int(wins["both"]), int(wins["n"]))]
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
        if ctrl != "regulator":
            out.append(verdict_contact(r.test_runs[ctrl], r.options.min_altitude_m, name))
        out.append(verdict_pitch(r.test_runs[ctrl], r.pitch_budget_deg, name))
    c = r.chosen
    out.append(Verdict(c.feasible, f"the chosen candidate {c.label} is "
                       f"{'feasible' if c.feasible else 'NOT feasible'} on the training cuts "
                       f"(rule: altitude >= {r.options.min_altitude_m:g} m and pitch <= "
                       f"{r.pitch_budget_deg:g} deg on every training run; only a feasible "
                       "candidate is chosen)"))
    if not r.held_out_clear:
        out.append(Verdict(False, f"no safe design: the chosen candidate {c.label} came below "
                           f"{r.options.min_altitude_m:g} m on a held-out cut, so no "
                           "config.toml is written (the held-out cuts check the choice, they "
                           "never make it)"))
    return out


