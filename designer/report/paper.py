"""Reproduce the paper's Tables 2-4 and Figs. 2-5 (``bottomfollow paper``).

:func:`paper_files` runs the designs, simulations and Monte Carlo studies and
returns every output file (``report.md``, ``tables.json`` and the PNG
figures) as a ``{name: str | bytes}`` dict; nothing is written here (the CLI
writes the folder atomically).

Choices (see the project's design notes, ``docs/design-notes.md``):

* The configurations are the shipped examples of the package
  ``bottomfollow.examples`` (:func:`example_config`; a missing one is a
  :class:`~bottomfollow.designer.config.ConfigError`, never a silent default):
  ``paper_sinusoid.toml`` (``N = 1``, ``T_x = 2 pi / 0.2``, design notes,
  item 3) for the sinusoid, ``paper_real.toml`` (``T_x = 100``, Table 2 gains)
  and ``real_seabed.toml`` (the same with the seabed observer poles placed,
  ``gains.L2_poles``) for the real transects. Every table row names the
  configuration it ran.
* ``e_ss_2 = sqrt(int e^2 dt)`` over ``[t_ss, t_f]`` (design notes, item 12); the
  RMS is reported beside it.
* Every sentence of the report that judges a result is built by one of the
  ``verdict_*`` functions below from the numbers it sits beside, and states
  the rule (threshold) it applies. A negative verdict always contains the
  word ``NOT``.
* The paper's Table 3/4 numbers appear only beside the cases the paper ran:
  the sinusoid, and its real seabed (Azores), which is not available here and
  gets rows of its own.
* Fig. 3's closed-loop curve is the seabed observer's output ``F eta2``
  (``bf_seabed_estimate``, log column ``z_s_est``).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import io
import json
import math
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from ..config import (
    DEFAULT_SENSOR,
    TABLE2_K,
    TABLE2_L1,
    TABLE2_L2,
    Config,
    ConfigError,
    GainMode,
    from_dict,
)
from ..controller.flags import FLAGS
from ..design import Design, run_design
from ..seabed import (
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
from ..sim import Plant, SimOptions, SimResult, monte_carlo, simulate
from ..sim.sixdof import SixDofParams

#: The shipped example configurations :func:`paper_files` uses (keys of ``configs``).
EXAMPLE_NAMES = ("paper_sinusoid", "paper_real", "real_seabed")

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

CONTROLLERS = ("regulator", "simple", "pid")
T_FINAL = 1000.0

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


# ----------------------------------------------------------------- configs


@functools.cache
def example_config(name: str) -> Config:
    """A shipped example configuration, read from the package ``bottomfollow.examples``.

    Parameters
    ----------
    name : str
        Example name without suffix, e.g. ``"paper_real"``.

    Returns
    -------
    Config
        The validated configuration.

    Raises
    ------
    ConfigError
        If the example is not shipped (there is no fallback) or is invalid.
    """
    try:
        res = importlib.resources.files("bottomfollow.examples") / f"{name}.toml"
        text = res.read_text(encoding="utf-8")
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError, OSError) as exc:
        raise ConfigError("config", f"shipped example {name}.toml not found in the package "
                          f"bottomfollow.examples ({exc}); reinstall bottomfollow") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", f"shipped example {name}.toml is not valid TOML: "
                          f"{exc}") from None
    return from_dict(data, name=name)


def config_label(cfg: Config) -> str:
    """The configuration file a row ran: ``"<name>.toml"`` if ``cfg`` is that shipped example.

    A configuration that differs from the shipped file of its name (or has no
    shipped file) is labelled ``"<name> (in memory, not a shipped file)"``.
    """
    if cfg.name in EXAMPLE_NAMES:
        try:
            if example_config(cfg.name) == cfg:
                return f"{cfg.name}.toml"
        except ConfigError:
            pass
    return f"{cfg.name} (in memory, not a shipped file)"


def describe_config(cfg: Config) -> str:
    """One line on what a configuration is: file, ``N``, ``T_x`` and where ``L2`` comes from."""
    g = cfg.gains
    if g.L2_poles:
        l2 = "seabed observer poles placed at " + ", ".join(f"{p:g}" for p in g.L2_poles) \
            + " 1/s"
    elif g.mode == GainMode.GIVEN and g.L2 == TABLE2_L2:
        l2 = "Table 2 L2"
    else:
        l2 = f"L2 from gains.mode = {g.mode}"
    kl = ("Table 2 K, L1" if g.mode == GainMode.GIVEN and g.K == TABLE2_K
          and g.L1 == TABLE2_L1 else f"K, L1 from gains.mode = {g.mode}")
    return f"`{config_label(cfg)}` (N = {cfg.exo.N}, T_x = {cfg.exo.T_x:.4g} m, {kl}, {l2})"


# ---------------------------------------------------------------- verdicts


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


# ----------------------------------------------------------------- helpers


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


def _f(v: Any, nd: int = 3) -> str:
    if not _finite(v):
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


def _cap(s: str) -> str:
    return s[:1].upper() + s[1:]


def _conv_rule(m: Mapping[str, Any]) -> str:
    return (f"converged: no contact, no divergence and max |e| over the last quarter of the "
            f"window <= {m.get('converge_tol', float('nan')):g} m")


# ------------------------------------------------------------------ tables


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


#: Rows of Tables 3 and 4: label -> (controller, design key). ``paper`` is
#: the ``paper_real`` configuration (Table 2 gains), ``placed`` the
#: ``real_seabed`` one (the same with the seabed observer poles placed at -1,
#: -1.1, -1.2 1/s). ``simple`` and ``pid`` use K and L1 only, which both share.
ROWS = {
    "regulator (L2 placed)": ("regulator", "placed"),
    "regulator (Table 2)": ("regulator", "paper"),
    "simple": ("simple", "paper"),
    "pid": ("pid", "paper"),
}
PLACED = "regulator (L2 placed)"
TABLE2_ROW = "regulator (Table 2)"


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


# ----------------------------------------------------------------- figures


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


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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


def _configs(configs: Mapping[str, Config] | None) -> dict[str, Config]:
    given = dict(configs or {})
    unknown = sorted(set(given) - set(EXAMPLE_NAMES))
    if unknown:
        raise ConfigError("configs", f"unknown key(s) {', '.join(unknown)}; known: "
                          f"{', '.join(EXAMPLE_NAMES)}")
    return {n: given[n] if n in given else example_config(n) for n in EXAMPLE_NAMES}


def paper_files(runs: int = 100, seed: int = 3,
                progress: Callable[[str], None] | None = None,
                survey_count: int = 16,
                configs: Mapping[str, Config] | None = None) -> dict[str, str | bytes]:
    """Every output file of ``bottomfollow paper`` (nothing is written).

    Parameters
    ----------
    runs : int
        Monte Carlo runs per row of Table 4 (seed ``seed``).
    seed : int
        Monte Carlo seed.
    progress : callable, optional
        Called with one progress line per stage.
    survey_count : int
        Random Monterey transects in Table 3b.
    configs : mapping, optional
        Override of the shipped examples, keys ``"paper_sinusoid"``,
        ``"paper_real"``, ``"real_seabed"`` (a missing key uses the shipped
        file). Every table row names the configuration it used.

    Returns
    -------
    dict
        ``report.md``, ``tables.json`` and the four PNG figures.

    Raises
    ------
    ConfigError
        If a shipped example is missing or invalid, or ``configs`` has an
        unknown key.
    """
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if progress:
            progress(f"[{time.perf_counter() - t0:6.1f} s] {msg}")

    c = _configs(configs)
    cfg_s = c["paper_sinusoid"]
    cfgs = {"paper": c["paper_real"], "placed": c["real_seabed"]}
    labels = {k: config_label(v) for k, v in cfgs.items()}
    label_s = config_label(cfg_s)
    cfg_r = cfgs["paper"]
    cfg_l = dataclasses.replace(cfg_r, gains=dataclasses.replace(cfg_r.gains,
                                                                 mode=GainMode.LQR))
    say("designs")
    d_s, d_l = run_design(cfg_s), run_design(cfg_l)
    ds = {k: run_design(cc) for k, cc in cfgs.items()}
    sb_sin = sinusoid()
    real = {"bering": bering_transect(), "portsmouth": portsmouth_transect(),
            "monterey_flank": monterey_flank_transect()}
    files: dict[str, str | bytes] = {}
    verdicts: dict[str, Verdict] = {}
    t2, md2, v = table2(cfg_r, ds["paper"], d_l)
    verdicts.update(v)
    slow = min(ds["paper"].to_json()["eig_A_L"], key=lambda p: abs(p[0]))

    say("Table 3")
    sims: dict[str, dict[str, SimResult]] = {
        "sinusoid": {ctrl: _sim(cfg_s, sb_sin, ctrl, d_s) for ctrl in CONTROLLERS}}
    row_cfg: dict[str, dict[str, str]] = {"sinusoid": {ctrl: label_s for ctrl in CONTROLLERS}}
    for name, sb in real.items():
        sims[name] = {label: _sim(cfgs[key], sb, ctrl, ds[key])
                      for label, (ctrl, key) in ROWS.items()}
        row_cfg[name] = {label: labels[key] for label, (_, key) in ROWS.items()}
    t3, md3, v = table3(sims, row_cfg,
                        {PLACED: describe_config(cfgs["placed"]),
                         TABLE2_ROW: describe_config(cfgs["paper"])},
                        slow_tau_s=1.0 / abs(slow[0]) if slow[0] else None)
    verdicts.update(v)
    say(f"Table 3b ({survey_count} Monterey transects)")
    survey_len, survey_seed = 600.0, 5
    t3b, md3b, v = survey_table(_survey(cfgs, ds, survey_count, survey_len, survey_seed),
                                survey_len, survey_seed,
                                {label: labels[key] for label, (_, key) in ROWS.items()})
    verdicts.update(v)

    say(f"Table 4 ({runs} runs x 6)")
    mcs: dict[str, dict[str, dict[str, Any]]] = {}
    for name in ("bering", "monterey_flank"):
        mcs[name] = {}
        for label in (PLACED, TABLE2_ROW, "simple"):
            ctrl, key = ROWS[label]
            mc = monte_carlo(cfgs[key], real[name], runs, seed, ctrl,
                             SimOptions(t_final=T_FINAL), design=ds[key],
                             progress=False).to_json()
            mc["config"] = labels[key]
            mcs[name][label] = mc
    t4, md4, v = table4(mcs, runs, seed)
    verdicts.update(v)

    say("6-DOF check")
    t6, md6, v = table_6dof({
        "sinusoid": (cfg_s, d_s, sb_sin),
        f"bering, {cfgs['placed'].name}": (cfgs["placed"], ds["placed"], real["bering"]),
        f"monterey_flank, {cfgs['placed'].name}": (cfgs["placed"], ds["placed"],
                                                   real["monterey_flank"])})
    verdicts.update(v)

    say(f"echo sounder ({DEFAULT_SENSOR})")
    t7, md7, v = table_sensor({"sinusoid": (cfg_s, sb_sin),
                               "bering": (cfgs["placed"], real["bering"]),
                               "monterey_flank": (cfgs["placed"], real["monterey_flank"])},
                              DEFAULT_SENSOR)
    verdicts.update(v)

    say("figures")
    flank = real["monterey_flank"]
    png2, info2, cap2, v2 = fig2(cfg_s, d_s, sb_sin)
    png3, info3, cap3, v3 = fig3(cfgs["placed"], flank,
                                 {"L2 placed": sims["monterey_flank"][PLACED],
                                  "Table 2 L2": sims["monterey_flank"][TABLE2_ROW]},
                                 {"L2 placed": labels["placed"], "Table 2 L2": labels["paper"]})
    z4 = fig4_start(cfgs["placed"], flank)
    fig_run = _sim(cfgs["placed"], flank, "regulator", ds["placed"], z0=z4)
    png4, cap4, v4 = fig4(cfgs["placed"], flank, fig_run)
    png5, cap5, v5 = fig5(cfgs["placed"], fig_run)
    for vv in (v2, v3, v4, v5):
        verdicts.update(vv)
    files.update({"fig2_sinusoid_trajectories.png": png2, "fig3_fourier_seabed.png": png3,
                  "fig4_real_trajectory.png": png4, "fig5_time_evolution.png": png5})

    def ok(key: str) -> bool:
        return verdicts[key].ok

    real_names = list(real)
    placed_both = [k for k in real_names
                   if ok(f"{k}_placed_vs_simple") and ok(f"{k}_placed_vs_pid")]
    t2_wins = [k for k in real_names if ok(f"{k}_table2_vs_simple")]
    summary = (
        "Summary (each clause is computed from the table it names, with the rule stated "
        "there): Table 2: the design "
        + ("reproduces" if ok("table2_eigenvalues") else "does NOT reproduce")
        + " the design notes, item 2 eigenvalues. Sinusoid (Table 3): the regulator "
        + ("reproduces" if ok("sinusoid_regulator") else "does NOT reproduce")
        + " the paper's e_inf of 0.08 m and "
        + ("wins" if ok("sinusoid_wins") else "does NOT win")
        + " against the simple controller. Real transects (Table 3): `regulator (Table 2)` "
        + (f"wins against the simple controller on {', '.join(t2_wins)}" if t2_wins
           else "does NOT win against the simple controller on any of them")
        + f"; `{PLACED}` "
        + (f"wins against both the simple controller and the PID altitude hold on "
           f"{', '.join(placed_both)}" if placed_both else
           "does NOT win against both the simple controller and the PID on any of them")
        + (f", NOT on {', '.join(k for k in real_names if k not in placed_both)}"
           if placed_both and len(placed_both) < len(real_names) else "")
        + f". Table 3b: `{PLACED}` has the smallest e_inf on {t3b['wins'][PLACED]} of "
        f"{len(t3b['rows'])} random cuts. Table 4: "
        + ("every Monte Carlo trajectory converges" if ok("table4_converged")
           else "some Monte Carlo trajectories do NOT converge") + ".")

    def vs(*keys: str) -> str:
        return " ".join(_cap(str(verdicts[k])) + "." for k in keys if k in verdicts)

    wall = time.perf_counter() - t0
    report = "\n".join([
        "# Reproduction of the paper's results (`bottomfollow paper`)", "",
        "Paper: *Automatic Bottom-Following for Underwater Robotic Vehicles*, read with the "
        "design notes (docs/design-notes.md in the repository), cited as \"design notes, "
        "item N\". Configs (shipped examples of the package `bottomfollow.examples`; each "
        "table row names the one it ran): sinusoid " + describe_config(cfg_s)
        + "; real seabeds " + describe_config(cfgs["paper"]) + " and "
        + describe_config(cfgs["placed"]) + ". Real seabeds: the shipped Bering Strait and "
        "Portsmouth Harbour transects, the Monterey canyon-flank transect (`monterey_flank`) "
        f"and {survey_count} random Monterey cuts (the paper's own seabed, near the Azores, "
        "is not available). C simulation core, plant 1 ms / control 10 ms / altimeter "
        f"100 ms, t_f = {T_FINAL:g} s. Total wall time {wall:.1f} s.", "",
        summary, "",
        md2, "", md3, "", md3b, "", md4, "", md6, "", md7, "",
        "## Fig. 2: trajectories on the sinusoid", "",
        "![Fig. 2](fig2_sinusoid_trajectories.png)", "", cap2 + " Agreement with the "
        "paper's Fig. 2 (which shows every trajectory converging to the target line): "
        + vs("fig2_converged", "fig2_follows"), "",
        "## Fig. 3: real seabed and its Fourier approximations", "",
        "![Fig. 3](fig3_fourier_seabed.png)", "",
        f"Monterey flank transect, x in [0, 400] m, T_x = {cfgs['placed'].exo.T_x:g} m. "
        + cap3 + " Agreement with the paper's Fig. 3 (closed loop significantly better "
        "than the open-loop fits): "
        + vs(*[k for k in verdicts if k.startswith("fig3_") and k.endswith("_vs_open")])
        + " Between the observers: " + vs("fig3_observers") + " The output error does "
        "not show the harmonic estimates (xi_1, xi_2) that drive pi and alpha_q; they are "
        "not logged.", "",
        "## Fig. 4: trajectory on the real transect", "",
        "![Fig. 4](fig4_real_trajectory.png)", "", cap4 + " Agreement with the paper's "
        "Fig. 4 (the vehicle follows the unknown bottom with a fairly small error): "
        + vs("fig4_settles"), "",
        "## Fig. 5: time evolution, t in [600, 1000] s", "",
        "![Fig. 5](fig5_time_evolution.png)", "", cap5 + " " + vs("fig5_q_ref")
        + f" The paper's real-seabed e_inf is {PAPER_T3['real']['regulator'][1]:.2f} m on "
        f"its own seabed ({AZORES}); ours is {_f(fig_run.metrics['e_ss_inf'])} m on a "
        "different seabed, so only the kind of behaviour can be compared.", "",
    ])
    files["report.md"] = report
    files["tables.json"] = json.dumps({
        "table2": t2, "table3": t3, "table3b": t3b, "table4": t4, "table_6dof": t6,
        "table_sensor": t7,
        "fig2": info2, "fig3": info3,
        "paper_azores": {"table3": PAPER_T3["real"], "table4": PAPER_T4,
                         "note": "the paper's real seabed (Azores) is not available here"},
        "configs": {"sinusoid": label_s, "paper": labels["paper"], "placed": labels["placed"]},
        "verdicts": {k: {"ok": vv.ok, "text": vv.text} for k, vv in verdicts.items()},
        "wall_s": round(wall, 2)}, indent=2, default=float) + "\n"
    say("done")
    return files
