"""``bottomfollow paper --runs 5``: every file, valid PNGs, the report's sections."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bottomfollow.designer.cli import main

FIGS = ("fig2_sinusoid_trajectories.png", "fig3_fourier_seabed.png",
        "fig4_real_trajectory.png", "fig5_time_evolution.png")


@pytest.mark.slow
def test_paper_command(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    assert main(["paper", "--runs", "5", "--out", str(out)]) == 0
    for name in (*FIGS, "report.md", "tables.json"):
        assert (out / name).is_file(), name
    for name in FIGS:
        assert (out / name).read_bytes().startswith(b"\x89PNG"), name
    report = (out / "report.md").read_text(encoding="utf-8")
    for section in ("Table 2", "Table 3", "Table 3b", "Table 4", "6-DOF plant", "Fig. 2",
                    "Fig. 3", "Fig. 4", "Fig. 5"):
        assert section in report, section
    for name in FIGS:
        assert name in report
    tables = json.loads((out / "tables.json").read_text(encoding="utf-8"))
    reg = tables["table3"]["sinusoid"]["regulator"]
    assert reg["e_ss_inf"] <= 0.08
    assert tables["table4"]["runs"] == 5
    assert "| sinusoid | regulator |" in report
    # the shipped examples were used (no silent fallback to the default config)
    assert reg["config"] == "paper_sinusoid.toml"
    assert "| sinusoid | regulator | paper_sinusoid.toml |" in report
    assert "| bering | regulator (L2 placed) | real_seabed.toml |" in report
    assert "| bering | regulator (Table 2) | paper_real.toml |" in report
    assert tables["configs"] == {"sinusoid": "paper_sinusoid.toml", "paper": "paper_real.toml",
                                 "placed": "real_seabed.toml"}
    # real seabeds: the placed seabed observer is the best controller on Bering
    bering = tables["table3"]["bering"]
    assert min(bering, key=lambda k: bering[k]["e_ss_inf"]) == "regulator (L2 placed)"
    six = tables["table_6dof"]["bering, real_seabed"]
    assert six["6dof-paper"]["converged"]
    assert abs(six["6dof-paper"]["e_ss_inf"] - six["vertical"]["e_ss_inf"]) < 0.01
    # the verdicts are computed: positive where the numbers say so, each with its rule
    verdicts = tables["verdicts"]
    for key in ("table2_eigenvalues", "sinusoid_regulator", "sinusoid_wins",
                "bering_placed_vs_simple", "fig2_converged"):
        assert verdicts[key]["ok"], verdicts[key]["text"]
        assert verdicts[key]["text"][1:] in report  # (first letter capitalised there)
    assert all("rule" in v["text"] or "target" in v["text"] for v in verdicts.values())
    assert "wins by a factor 1 " not in report and "smooth, unsaturated" not in report
    assert "shared/paper" not in report and "NOTES.md" not in report
