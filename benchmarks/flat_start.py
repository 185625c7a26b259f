"""``python -m benchmarks.flat_start``: issue 19's acceptance case, the paper's sinusoid
after a flat lead.

The seabed is ``family:sinusoid_flat_start`` (the paper's ``48 + 5 sin(0.2 s + pi/4)``
after a flat lead at its start value: a shelf edge that drops at 35 deg, bottoms out
after 4 m and rises at 45 deg), flown by ``paper_sinusoid`` with the ``imagenex852``
echo sounder and its AHRS through the generated C (``bf_step_range``), on a grid of
:data:`LEADS_M` x :data:`ALTITUDES_M` (the start above the seabed, level), for
:data:`T_FINAL_S` s, clean and with the echoes :data:`LATE_S` s later than the design
assumes (``--latency-error``). Each run is a ``bottomfollow simulate`` command line;
the noise seed is :data:`SEED` (a report seed is not needed: nothing is tuned here).

Prints, per case, the lowest altitude and e_ss_inf of every run and the counts:
contacts, runs below the design's ``clearance_m``, runs with e_ss_inf above
:data:`CONVERGED_M`. Writes ``benchmarks/results/flat_start.{md,json}``. Figures only:
the verdict of issue 19 (no contact, clearance at least ``clearance_m``) is computed
and printed, never asserted.
"""

from __future__ import annotations

import argparse
import itertools
import json
import shlex
from pathlib import Path
from typing import Any

from bottomfollow.designer.cli.sim import simulate_inputs
from bottomfollow.designer.design import run_design
from bottomfollow.designer.sim import simulate

#: Flat leads before the sinusoid (m).
LEADS_M = (0.0, 10.0, 20.0, 40.0)
#: Starts above the seabed (m).
ALTITUDES_M = (5.0, 15.0, 30.0, 45.0)
#: Length of each run (s).
T_FINAL_S = 300.0
#: The unknown latency of the late case (s): issue 19's 0.8 s.
LATE_S = 0.8
#: The noise seed of every run.
SEED = 1
#: e_ss_inf above this (m) counts as not converged (the sinusoid's acceptance is 0.08 m;
#: this is a coarse "learnt the seabed" line).
CONVERGED_M = 0.5
RESULTS_DIR = Path(__file__).resolve().parent / "results"


def command(lead: float, altitude: float, late: float) -> str:
    """The ``bottomfollow simulate`` arguments of one run."""
    cmd = (f"paper_sinusoid --seabed family:sinusoid_flat_start:depth=60,length=300,"
           f"spacing=0.25,lead={lead:g} --sensor imagenex852 --altitude0 {altitude:g} "
           f"--t-final {T_FINAL_S:g} --seed {SEED}")
    return cmd + (f" --latency-error {late:g}" if late else "")


def run(late: float) -> dict[str, Any]:
    """The grid for one latency error (s): every run's figures and the counts."""
    runs, design, clearance = [], None, 0.0
    for lead, alt in itertools.product(LEADS_M, ALTITUDES_M):
        cmd = command(lead, alt, late)
        cfg, sb, opts, _ = simulate_inputs(shlex.split(cmd), {})
        if design is None:
            design = run_design(cfg)
            clearance = float(design.clearance["clearance_m"])
        r = simulate(cfg, sb, "regulator", opts, design=design, backend="c")
        runs.append({"lead_m": lead, "altitude0_m": alt,
                     "altitude_min_m": float(r.metrics["altitude_min"]),
                     "e_ss_inf_m": float(r.metrics["e_ss_inf"]),
                     "contact": bool(r.metrics["contact"]),
                     "command": "bottomfollow simulate " + cmd})
    return {"latency_error_s": late, "clearance_m": clearance, "runs": runs,
            "contacts": sum(r["contact"] for r in runs),
            "below_clearance": sum(r["altitude_min_m"] < clearance for r in runs),
            "not_converged": sum(r["e_ss_inf_m"] > CONVERGED_M for r in runs)}


def markdown(cases: list[dict[str, Any]]) -> str:
    """The table and the verdict lines."""
    out = ["| latency error (s) | lead (m) | start (m) | lowest altitude (m) | e_ss_inf (m) |",
           "|---|---|---|---|---|"]
    for c in cases:
        out += [f"| {c['latency_error_s']:g} | {r['lead_m']:g} | {r['altitude0_m']:g} | "
                f"{r['altitude_min_m']:.2f}{' CONTACT' if r['contact'] else ''} | "
                f"{r['e_ss_inf_m']:.3f} |" for r in c["runs"]]
    out.append("")
    for c in cases:
        n = len(c["runs"])
        ok = c["contacts"] == 0 and c["below_clearance"] == 0
        out.append(f"- latency error {c['latency_error_s']:g} s: {c['contacts']} contacts of "
                   f"{n}, {c['below_clearance']} below clearance_m = {c['clearance_m']:g} m, "
                   f"{c['not_converged']} with e_ss_inf > {CONVERGED_M:g} m; issue 19 "
                   f"(no contact, clearance >= clearance_m): {'pass' if ok else 'FAIL'}")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.flat_start",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=RESULTS_DIR, help="output directory")
    args = ap.parse_args(argv)
    cases = [run(0.0), run(LATE_S)]
    text = markdown(cases)
    print(text, end="")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "flat_start.json").write_text(json.dumps(cases, indent=1) + "\n")
    (args.out / "flat_start.md").write_text(text)
    print(f"written: {args.out / 'flat_start.json'}, {args.out / 'flat_start.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
