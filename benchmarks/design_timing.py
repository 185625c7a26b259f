"""Design time per stage for N = 1, 2, 3 against the design-core targets.

Run ``python -m benchmarks.design_timing [--quick]``. Prints one table row per
``N`` and writes ``benchmarks/results/design_timing.json``. Targets on the
2-core reference machine: N = 1 under 2 s, N = 2 under 15 s (issue 13, item 5;
it was 30 s), N = 3 under 5 minutes (whole design). ``--quick`` runs N = 1 only
(for CI).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
from pathlib import Path
from typing import cast

from benchmarks.common import RESULTS_DIR
from bottomfollow.designer.config import Config, Exo, GainMode, default_config
from bottomfollow.designer.design import Design, run_design

TARGET_S = {1: 2.0, 2: 15.0, 3: 300.0}
#: Off-grid residual target for N = 2 (issue 13, item 5).
TARGET_RESIDUAL_N2 = 1e-5
STAGES = ("model", "gains", "collocation", "residuals", "stability")


def config_for(N: int) -> Config:
    """The benchmark configuration: the paper's for N = 1; T_x = 100 m, amplitude 8 m, LQR
    gains for N > 1."""
    cfg = default_config()
    if N != 1:
        cfg = dataclasses.replace(cfg, exo=Exo(N=N, T_x=100.0, amplitude=8.0),
                                  gains=dataclasses.replace(cfg.gains, mode=GainMode.LQR))
    return cfg


def measure(N: int) -> dict[str, object]:
    """Run one design with ``N`` harmonics (paper gains for N = 1, LQR otherwise)."""
    return measure_design(N)[0]


def measure_design(N: int) -> tuple[dict[str, object], Design]:
    """:func:`measure`, also returning the design (for the benchmarks that use it)."""
    d = run_design(config_for(N))
    total = d.timing["total"]
    return {
        "N": N,
        "method": d.table.method.value,
        "n_points": d.table.n_points,
        "timing_s": {k: d.timing[k] for k in (*STAGES, "total")},
        "residual_test": d.residuals["test"],
        "target_s": TARGET_S[N],
        "pass": total <= TARGET_S[N],
    }, d


def table_lines(rows: list[dict[str, object]]) -> list[str]:
    """The markdown table of :func:`measure` rows, one line per ``N``."""
    head = "| N | method | points | " + " | ".join(STAGES) + " | total (s) | target | |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        t = cast(dict[str, float], r["timing_s"])
        cells = " | ".join(f"{t[s]:.3f}" for s in STAGES)
        ok = "pass" if r["pass"] else "FAIL"
        lines.append(f"| {r['N']} | {r['method']} | {r['n_points']} | {cells} | "
                     f"{t['total']:.2f} | < {r['target_s']:g} s | {ok} |")
    return lines


def write_json(rows: list[dict[str, object]], out: Path = RESULTS_DIR) -> Path:
    """Write ``OUT/design_timing.json`` (default ``benchmarks/results``); return its path."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "design_timing.json"
    path.write_text(json.dumps(
        {"machine": platform.platform(), "python": sys.version.split()[0], "rows": rows},
        indent=2) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    """Print the table; exit 0 (figures are reported, not asserted)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="N = 1 only")
    args = ap.parse_args(argv)
    rows = [measure(N) for N in ((1,) if args.quick else (1, 2, 3))]
    print("\n".join(table_lines(rows)))
    write_json(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
