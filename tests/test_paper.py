"""``bottomfollow paper --runs 5``: every file, valid PNGs, the report's sections."""

from __future__ import annotations

import json
from pathlib import Path

from bottomfollow.designer.cli import main

FIGS = ("fig2_sinusoid_trajectories.png", "fig3_fourier_seabed.png",
        "fig4_real_trajectory.png", "fig5_time_evolution.png")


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
    # real seabeds: the placed seabed observer is the best controller on Bering
    bering = tables["table3"]["bering"]
    assert min(bering, key=lambda k: bering[k]["e_ss_inf"]) == "regulator (L2 placed)"
    six = tables["table_6dof"]["bering, real_seabed"]
    assert six["6dof-paper"]["converged"]
    assert abs(six["6dof-paper"]["e_ss_inf"] - six["vertical"]["e_ss_inf"]) < 0.01
