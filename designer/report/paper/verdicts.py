"""The verdicts of ``bottomfollow paper``: judgements computed from numbers.

Every sentence of the report that judges a result is built by one of the
``verdict_*`` functions below from the numbers it sits beside, and states the
rule (threshold) it applies; a negative verdict always contains the word
``NOT``. Beside them: the numbers they judge against (the paper's Tables 3
and 4, the design notes, item 2 oracles), the thresholds, and the few
formatting helpers the sentences share.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

#: design notes, item 2 oracles.
ORACLE_EIG_A_K = [complex(-13.551, 0), complex(-0.1989, 0.1827), complex(-0.1989, -0.1827)]
ORACLE_EIG_A_L = [complex(-2.0282, 0.5568), complex(-2.0282, -0.5568), complex(-1.7819, 0),
                  complex(-0.03192, 0), complex(-0.00903, 0.01183), complex(-0.00903, -0.01183)]

#: Paper Table 3: (e_ss_2, e_ss_inf). "real" is the paper's Azores seabed.
PAPER_T3 = {
    "sinusoid": {"regulator": (0.14, 0.08), "simple": (4.88, 1.88)},
    "real": {"regulator": (0.77, 0.75), "simple": (1.06, 1.11)},
}
#: Paper Table 4 (Azores seabed): norm -> (mean, var, min, max).
PAPER_T4 = {
    "regulator": {"e_ss_2": (0.84, 0.03, 0.65, 1.17), "e_ss_inf": (0.87, 0.02, 0.69, 1.17)},
    "simple": {"e_ss_2": (1.08, 0.06, 0.69, 1.55), "e_ss_inf": (1.10, 0.08, 0.59, 1.57)},
}
#: Label of the rows that carry the paper's real-seabed numbers.
AZORES = "paper, Azores seabed (not available here)"

# Thresholds of the verdicts (each verdict sentence states the one it uses).
#: A controller "wins" when the other's error is at least this factor larger.
WIN_FACTOR = 1.1
#: Relative distance up to which computed eigenvalues match the item 2 oracles.
EIG_REL_TOL = 1e-3
#: Tolerance (m) on the paper's sinusoid e_inf of 0.08 m (one-sided: ours <= 0.08 + tol).
SINUSOID_TOL_M = 0.02
#: Relative tolerance on the paper's sinusoid simple-controller e_inf (1.88 m).
SIMPLE_REL_TOL = 0.1
#: "Close" (6-DOF against vertical plane): |a - b| <= max(CLOSE_REL |b|, CLOSE_ABS_M).
CLOSE_REL = 0.1
CLOSE_ABS_M = 0.01
#: q_ref is "smooth" when max |q_ref| <= CREST_MAX * RMS(q_ref) (no isolated spike).
CREST_MAX = 4.0
#: Fig. 4 settles when |e| stays within this fraction of h_d.
SETTLE_FRAC_HD = 0.1
#: design notes, item 14: honest off-grid residual target for paper_real.
RESIDUAL_TARGET = 1e-5


class Verdict(NamedTuple):
    """A judgement computed from numbers.

    Attributes
    ----------
    ok : bool
        ``True`` for a positive verdict (agrees, wins, converges, smooth).
    text : str
        The sentence, with the numbers and the rule it applies; a negative
        verdict contains the word ``NOT``.
    """

    ok: bool
    text: str

    def __str__(self) -> str:
        return self.text


def _finite(*vals: Any) -> bool:
    try:
        return all(v is not None and math.isfinite(float(v)) for v in vals)
    except (TypeError, ValueError):
        return False


def _ratio(r: float) -> str:
    if not math.isfinite(r):
        return "inf"
    if r >= 1e4:
        return f"{r:.1e}"
    return f"{r:.2f}" if r < 10 else f"{r:.0f}"


def verdict_agreement(ours: float, paper: float, tol: float, *, subject: str = "ours",
                      quantity: str = "e_inf", unit: str = "m",
                      one_sided: bool = False) -> Verdict:
    """Does our number reproduce the paper's?

    Parameters
    ----------
    ours, paper : float
        Our value and the paper's.
    tol : float
        Tolerance, in ``unit``.
    subject, quantity, unit : str
        Words of the sentence.
    one_sided : bool
        ``False``: agreement when ``|ours - paper| <= tol``. ``True`` (error
        norms, smaller is better): reproduced when ``ours <= paper + tol``.

    Returns
    -------
    Verdict
        ``ok`` and the sentence stating the rule.
    """
    head = f"{subject} {quantity}".strip()
    if not _finite(ours):
        return Verdict(False, f"{head} is not finite (the run diverged), so it does NOT "
                              f"reproduce the paper's {paper:g} {unit}")
    if one_sided:
        ok = ours <= paper + tol
        word = "reproduces" if ok else "does NOT reproduce"
        return Verdict(ok, f"{head} = {ours:.3f} {unit} {word}"
                           f" the paper's {paper:g} {unit} (rule: reproduced when ours <= paper "
                           f"+ {tol:g} = {paper + tol:g} {unit})")
    d = abs(ours - paper)
    ok = d <= tol
    return Verdict(ok, f"{head} = {ours:.3f} {unit} {'agrees' if ok else 'does NOT agree'} with "
                       f"the paper's {paper:g} {unit} (|ours - paper| = {d:.3f} {unit}; rule: "
                       f"agreement when it is <= {tol:g} {unit})")


def verdict_wins(a: float, b: float, *, name_a: str = "the regulator",
                 name_b: str = "the simple controller", quantity: str = "e_inf",
                 unit: str = "m", factor: float = WIN_FACTOR) -> Verdict:
    """Does ``a`` beat ``b``? Both are error norms (smaller is better).

    Parameters
    ----------
    a, b : float
        The errors of the candidate and of the competitor.
    name_a, name_b, quantity, unit : str
        Words of the sentence.
    factor : float
        ``a`` wins when ``b / a >= factor``; the two tie when the ratio lies
        strictly between ``1 / factor`` and ``factor`` (a tie is not a win).

    Returns
    -------
    Verdict
        ``ok`` only for a win.
    """
    rule = f"rule: a win needs {name_b}'s {quantity} / {name_a}'s >= {factor:g}"
    if not _finite(a):
        return Verdict(False, f"{name_a} does NOT win against {name_b}: its {quantity} is not "
                              f"finite ({rule})")
    if not _finite(b):
        return Verdict(True, f"{name_a} wins against {name_b}, whose {quantity} is not finite "
                             f"({rule})")
    a, b = float(a), float(b)
    if a <= 0.0:
        r = math.inf if b > 0.0 else 1.0
    else:
        r = b / a
    nums = f"{quantity} {a:.3f} vs {b:.3f} {unit}"
    if r >= factor:
        return Verdict(True, f"{name_a} wins against {name_b} by a factor {_ratio(r)} ({nums}; "
                             f"{rule})")
    if r > 1.0 / factor:
        return Verdict(False, f"{name_a} does NOT win against {name_b}: they tie ({nums}, ratio "
                              f"{r:.2f}; {rule}, a tie lies within ({1 / factor:.2f}, "
                              f"{factor:g}))")
    return Verdict(False, f"{name_a} does NOT win against {name_b}: {name_b} is better by a "
                          f"factor {_ratio(1.0 / r) if r > 0 else 'inf'} ({nums}; {rule})")


def verdict_converged(fractions: Mapping[str, float | bool], *, criterion: str = "",
                      what: str = "trajectory", rows: str = "rows") -> Verdict:
    """Does every trajectory converge?

    Parameters
    ----------
    fractions : mapping
        Row label -> converged fraction in ``[0, 1]`` (or a bool for one run).
    criterion : str
        The convergence criterion, appended to the sentence.
    what, rows : str
        Words of the sentence.

    Returns
    -------
    Verdict
        ``ok`` when every fraction is 1.
    """
    vals = {k: float(v) for k, v in fractions.items()}
    crit = "; rule: every converged fraction is 1" + (f"; {criterion}" if criterion else "")
    if not vals:
        return Verdict(False, f"NOT a single {what} was run{crit}")
    bad = {k: v for k, v in vals.items() if not (math.isfinite(v) and v >= 1.0)}
    if not bad:
        return Verdict(True, f"every {what} converges (converged fraction 1.00 in all "
                             f"{len(vals)} {rows}{crit})")
    lst = ", ".join(f"{k} ({v:.2f})" for k, v in bad.items())
    return Verdict(False, f"{len(bad)} of {len(vals)} {rows} do NOT converge fully (converged "
                          f"fraction below 1: {lst}){crit}")


def verdict_smooth(q_ref_max: float, q_max: float, sat_fraction: float, *,
                   q_ref_rms: float | None = None, crest_max: float = CREST_MAX,
                   t_peak: float | None = None) -> Verdict:
    """Is the pitch-rate reference unsaturated (and smooth)?

    Parameters
    ----------
    q_ref_max : float
        ``max |q_ref|`` over the window (rad/s).
    q_max : float
        Saturation limit ``|q_r| <= q_max`` (rad/s).
    sat_fraction : float
        Fraction of the window spent at the limit.
    q_ref_rms : float, optional
        RMS of ``q_ref`` over the window; when given, smoothness is judged too:
        smooth when ``max |q_ref| <= crest_max * RMS`` (no isolated spike).
    crest_max : float
        Largest peak-to-RMS ratio still called smooth.
    t_peak : float, optional
        Time of the peak (s), quoted when given.

    Returns
    -------
    Verdict
        ``ok`` when unsaturated (``max |q_ref| < q_max`` and ``sat_fraction == 0``)
        and, if judged, smooth.
    """
    if not _finite(q_ref_max, sat_fraction):
        return Verdict(False, "the pitch-rate reference q_ref is NOT finite over the window")
    sat = q_ref_max >= (1.0 - 1e-6) * q_max or sat_fraction > 0.0
    head = (f"the pitch-rate reference q_ref {'is NOT unsaturated' if sat else 'is unsaturated'}"
            f" (max |q_ref| = "
            f"{q_ref_max:.4f} rad/s {'reaches' if q_ref_max >= (1 - 1e-6) * q_max else '<'} "
            f"q_max = {q_max:g} rad/s, at the limit {100 * sat_fraction:.2f} % of the time; "
            "rule: unsaturated when max |q_ref| < q_max and that share is 0)")
    if q_ref_rms is None:
        return Verdict(not sat, head)
    crest = q_ref_max / q_ref_rms if q_ref_rms > 0 else (1.0 if q_ref_max == 0 else math.inf)
    smooth = crest <= crest_max
    at = f" at t = {t_peak:.1f} s" if t_peak is not None else ""
    tail = (f"{'smooth' if smooth else 'NOT smooth'}: its peak{at} is {_ratio(crest)} times "
            f"its RMS {q_ref_rms:.4f} rad/s (rule: smooth when peak / RMS <= {crest_max:g}, "
            f"otherwise a spike)")
    return Verdict(not sat and smooth, f"{head}, and {tail}")


def verdict_close(value: float, reference: float, *, name: str = "6-DOF",
                  ref_name: str = "the vertical plane", quantity: str = "e_inf",
                  unit: str = "m", rel_tol: float = CLOSE_REL,
                  abs_tol: float = CLOSE_ABS_M) -> Verdict:
    """Is ``value`` close to ``reference``?

    Close when ``|value - reference| <= max(rel_tol |reference|, abs_tol)``;
    otherwise the sentence gives the ratio ``value / reference``.
    """
    if not _finite(value, reference):
        return Verdict(False, f"{name} {quantity} is NOT close to {ref_name}'s: one of them is "
                              "not finite")
    d = abs(value - reference)
    tol = max(rel_tol * abs(reference), abs_tol)
    rule = (f"rule: close when |difference| <= max({100 * rel_tol:g} % of {ref_name}'s, "
            f"{abs_tol:g} {unit}) = {tol:.3f} {unit}")
    if d <= tol:
        return Verdict(True, f"{name} {quantity} = {value:.3f} {unit} is close to {ref_name}'s "
                             f"{reference:.3f} {unit} (|difference| {d:.3f} {unit}; {rule})")
    r = value / reference if reference != 0 else math.inf
    return Verdict(False, f"{name} {quantity} = {value:.3f} {unit} is NOT close to {ref_name}'s "
                          f"{reference:.3f} {unit}: {_ratio(r)} times it (|difference| {d:.3f} "
                          f"{unit}; {rule})")


def verdict_eigenvalues(rel_err: float, max_real: float, tol: float = EIG_REL_TOL) -> Verdict:
    """Do the computed eigenvalues match the design notes, item 2 oracles, and are they stable?

    Parameters
    ----------
    rel_err : float
        Largest relative distance ``|lambda - oracle| / |oracle|`` over the oracles.
    max_real : float
        Largest real part over the computed eig(A_K) and eig(A_L).
    tol : float
        Largest relative distance that counts as a match.
    """
    match = _finite(rel_err) and rel_err <= tol
    hurwitz = _finite(max_real) and max_real < 0.0
    return Verdict(match and hurwitz,
                   f"the computed eigenvalues {'reproduce' if match else 'do NOT reproduce'} "
                   f"the design notes, item 2 oracles (largest relative distance {rel_err:.1e}; "
                   f"rule: <= {tol:.0e}) and A_K, A_L {'are' if hurwitz else 'are NOT'} Hurwitz "
                   f"(largest real part {max_real:.4g}; rule: < 0)")


def verdict_at_most(value: float, limit: float, *, quantity: str, unit: str = "",
                    source: str = "") -> Verdict:
    """Is ``value <= limit``? (a target met or not)."""
    src = f", {source}" if source else ""
    u = f" {unit}" if unit else ""
    ok = _finite(value) and value <= limit
    return Verdict(ok, f"{quantity} = {value:.2g}{u} {'meets' if ok else 'does NOT meet'} the "
                       f"target <= {limit:g}{u}{src}")


def settle_time(t: Sequence[float] | np.ndarray, e: Sequence[float] | np.ndarray,
                tol: float) -> float | None:
    """First time after which ``|e| <= tol`` for the rest of the record; ``None`` if never."""
    t, e = np.asarray(t, float), np.asarray(e, float)
    bad = ~(np.abs(e) <= tol)
    if not np.any(bad):
        return float(t[0]) if len(t) else None
    last = int(np.nonzero(bad)[0][-1])
    return float(t[last + 1]) if last + 1 < len(t) else None


def verdict_settles(t_settle: float | None, tol: float, *, t_final: float) -> Verdict:
    """Does the error settle? ``t_settle`` from :func:`settle_time` (``None``: never)."""
    rule = f"rule: settled from the first time after which |e| stays <= {tol:g} m"
    if t_settle is None:
        return Verdict(False, f"the vehicle does NOT settle: |e| exceeds {tol:g} m at the end "
                              f"of the {t_final:g} s run ({rule})")
    return Verdict(True, f"the vehicle settles: |e| <= {tol:g} m from t = {t_settle:.1f} s on "
                         f"({rule})")


def _f(v: Any, nd: int = 3) -> str:
    if not _finite(v):
        return "n/a"
    return f"{float(v):.{nd}f}"


def _cap(s: str) -> str:
    return s[:1].upper() + s[1:]


def _conv_rule(m: Mapping[str, Any]) -> str:
    return (f"converged: no contact, no divergence and max |e| over the last quarter of the "
            f"window <= {m.get('converge_tol', float('nan')):g} m")
