"""The report's verdict sentences are computed from the numbers they sit beside.

Unit tests of every ``verdict_*`` function (positive and negative numbers),
the shipped-config loader (no silent fallback), and one end-to-end run of
:func:`paper_files` with a deliberately broken design (the sinusoid flown with
the ``paper_real`` configuration, ``T_x = 100`` m, which cannot represent the
0.2 rad/m sinusoid), whose verdicts must turn negative.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np
import pytest

from bottomfollow.designer.config import ConfigError
from bottomfollow.designer.report import paper
from bottomfollow.designer.report.paper import (
    AZORES,
    Verdict,
    config_label,
    example_config,
    paper_files,
    settle_time,
    verdict_agreement,
    verdict_at_most,
    verdict_close,
    verdict_converged,
    verdict_eigenvalues,
    verdict_settles,
    verdict_smooth,
    verdict_wins,
)


def _neg(v: Verdict) -> None:
    assert not v.ok
    assert "NOT" in v.text
    assert "rule" in v.text


def _pos(v: Verdict) -> None:
    assert v.ok
    assert "NOT" not in v.text
    assert "rule" in v.text


# ------------------------------------------------------------ unit verdicts


def test_agreement_one_sided() -> None:
    v = verdict_agreement(0.029, 0.08, 0.02, subject="our regulator's", one_sided=True)
    _pos(v)
    assert "reproduces the paper's 0.08 m" in v.text and "0.1 m" in v.text
    _neg(verdict_agreement(2.998, 0.08, 0.02, one_sided=True))
    _neg(verdict_agreement(0.11, 0.08, 0.02, one_sided=True))
    assert not verdict_agreement(math.nan, 0.08, 0.02, one_sided=True).ok


def test_agreement_two_sided() -> None:
    v = verdict_agreement(1.891, 1.88, 0.188)
    _pos(v)
    assert "agrees" in v.text and "0.011 m" in v.text
    _neg(verdict_agreement(2.707, 1.88, 0.188))
    # two-sided: much smaller is not agreement either
    _neg(verdict_agreement(0.5, 1.88, 0.188))


def test_wins_win_tie_lose() -> None:
    v = verdict_wins(0.029, 1.891)
    _pos(v)
    assert "wins" in v.text and "factor 65" in v.text and ">= 1.1" in v.text
    tie = verdict_wins(1.0, 1.05)
    _neg(tie)
    assert "tie" in tie.text
    lose = verdict_wins(2.998, 2.707)
    _neg(lose)
    assert "better by a factor 1.11" in lose.text
    # "factor 1" can never be called a win
    assert not verdict_wins(1.0, 1.0).ok
    assert not verdict_wins(math.nan, 1.0).ok
    assert verdict_wins(0.1, math.inf).ok


def test_converged() -> None:
    v = verdict_converged({"a": 1.0, "b": True}, criterion="rule: max |e| <= 2.5 m")
    _pos(v)
    assert v.text.startswith("every trajectory converges")
    bad = verdict_converged({"a": 1.0, "b": 0.4, "c": False}, criterion="rule: x")
    _neg(bad)
    assert "2 of 3 rows do NOT converge" in bad.text and "b (0.40)" in bad.text
    assert "every trajectory converges" not in bad.text
    assert not verdict_converged({}).ok


def test_smooth() -> None:
    v = verdict_smooth(0.05, 0.5, 0.0, q_ref_rms=0.02)
    _pos(v)
    assert "unsaturated" in v.text and "smooth" in v.text
    # reaching the limit is never "unsaturated", even with a zero saturated share
    s = verdict_smooth(0.5, 0.5, 0.0)
    _neg(s)
    assert "reaches" in s.text
    _neg(verdict_smooth(0.3, 0.5, 0.001))
    spike = verdict_smooth(0.26, 0.5, 0.0, q_ref_rms=0.022, t_peak=978.7)
    _neg(spike)
    assert "NOT smooth" in spike.text and "978.7" in spike.text
    assert "is unsaturated" in spike.text
    assert not verdict_smooth(math.nan, 0.5, 0.0).ok


def test_close() -> None:
    _pos(verdict_close(0.037, 0.035))
    far = verdict_close(0.105, 0.029)
    _neg(far)
    assert "3.6" in far.text  # the ratio, not "several times"


def test_eigenvalues_and_targets() -> None:
    _pos(verdict_eigenvalues(1.7e-4, -0.00903))
    _neg(verdict_eigenvalues(5e-2, -0.00903))
    _neg(verdict_eigenvalues(1e-5, 0.01))
    assert verdict_at_most(2.4e-7, 1e-5, quantity="residual").ok
    v = verdict_at_most(3e-4, 1e-5, quantity="residual")
    assert not v.ok and "NOT" in v.text


def test_settles() -> None:
    t = np.arange(0.0, 100.0, 1.0)
    e = 10.0 * np.exp(-t / 5.0)
    ts = settle_time(t, e, 0.5)
    assert ts is not None and 14.0 <= ts <= 16.0
    _pos(verdict_settles(ts, 0.5, t_final=99.0))
    e2 = e.copy()
    e2[-1] = 1.0
    assert settle_time(t, e2, 0.5) is None
    _neg(verdict_settles(None, 0.5, t_final=99.0))


# ----------------------------------------------------------------- configs


def test_shipped_examples_no_fallback() -> None:
    for name in paper.EXAMPLE_NAMES:
        cfg = example_config(name)
        assert cfg.name == name
        assert config_label(cfg) == f"{name}.toml"
    assert example_config("paper_sinusoid").exo.T_x == pytest.approx(2 * math.pi / 0.2)
    with pytest.raises(ConfigError):
        example_config("no_such_example")
    with pytest.raises(ConfigError):
        paper.runs._configs({"paper_sinusiod": example_config("paper_real")})
    cfg = example_config("paper_real")
    changed = dataclasses.replace(cfg, exo=dataclasses.replace(cfg.exo, T_x=50.0))
    assert "not a shipped file" in config_label(changed)


# -------------------------------------------------------------- end to end


@pytest.fixture(scope="module")
def runs() -> dict[str, dict[str, Any]]:
    broken_cfg = example_config("paper_real")
    out = {}
    for key, cfgs in (("normal", None),
                      ("broken", {"paper_sinusoid": broken_cfg, "real_seabed": broken_cfg})):
        files = paper_files(runs=2, survey_count=2, configs=cfgs)
        out[key] = {"report": files["report.md"],
                    "tables": json.loads(str(files["tables.json"]))}
    return out


def _summary(report: str) -> str:
    return next(line for line in report.splitlines() if line.startswith("Summary"))


@pytest.mark.slow
def test_broken_design_turns_verdicts_negative(runs: dict[str, dict[str, Any]]) -> None:
    good, bad = runs["normal"], runs["broken"]
    vg, vb = good["tables"]["verdicts"], bad["tables"]["verdicts"]
    print("\n--- verdicts: normal run (before) -> broken run (after) ---")
    for key in vg:
        if key in vb and (vg[key]["ok"] != vb[key]["ok"] or key.startswith("sinusoid")):
            print(f"[{key}]\n  before: {vg[key]['text']}\n  after:  {vb[key]['text']}")
    print("--- summary before ---\n" + _summary(good["report"]))
    print("--- summary after ---\n" + _summary(bad["report"]))

    # the normal run's verdicts are positive where the design works
    for key in ("table2_eigenvalues", "sinusoid_regulator", "sinusoid_wins",
                "sinusoid_converged", "fig2_converged", "fig2_follows",
                "bering_placed_vs_simple", "fig4_settles", "table4_converged"):
        assert vg[key]["ok"], (key, vg[key]["text"])
    # the broken run: the sinusoid is flown with T_x = 100 m
    for key in ("sinusoid_regulator", "sinusoid_wins", "sinusoid_converged",
                "fig2_converged", "fig2_follows", "bering_placed_vs_simple",
                "monterey_flank_placed_vs_simple", "fig4_settles", "fig3_observers"):
        assert not vb[key]["ok"], (key, vb[key]["text"])
        assert "NOT" in vb[key]["text"], key
    report = bad["report"]
    assert "does NOT reproduce the paper's 0.08 m" in report
    assert "regulator does NOT win against the simple controller" in report
    assert "4 of 4 runs do NOT converge" in report
    assert "every trajectory converges" not in report
    assert "wins by a factor 1 " not in report and "follows closely" not in report
    assert "smooth, unsaturated" not in report
    summary = _summary(report)
    assert "does NOT reproduce" in summary and "does NOT win" in summary
    # rows name the config they ran: the sinusoid used paper_real.toml
    assert "| sinusoid | regulator | paper_real.toml |" in report
    assert bad["tables"]["table3"]["sinusoid"]["regulator"]["config"] == "paper_real.toml"
    assert "| sinusoid | regulator | paper_sinusoid.toml |" in good["report"]


@pytest.mark.slow
def test_paper_numbers_only_beside_paper_cases(runs: dict[str, dict[str, Any]]) -> None:
    for run in runs.values():
        report, t3 = run["report"], run["tables"]["table3"]
        for sb, rows in t3.items():
            for label, row in rows.items():
                assert row["config"].endswith(".toml"), (sb, label)
                if sb != "sinusoid":
                    assert row["paper"] is None, (sb, label)
        assert t3["sinusoid"]["regulator"]["paper"] == [0.14, 0.08]
        lines = report.splitlines()
        assert sum(line.startswith(f"| {AZORES} |") for line in lines) == 2 + 4
        for line in lines:
            if line.startswith(("| bering |", "| portsmouth |", "| monterey_flank |")):
                cells = [c.strip() for c in line.strip().strip("|").split("|")]
                paper_cells = {9: cells[6:8], 13: cells[8:12]}[len(cells)]
                assert set(paper_cells) == {"-"}, line
        assert "shared/paper" not in report and "NOTES.md" not in report
        assert "design notes (docs/design-notes.md in the repository)" in report
