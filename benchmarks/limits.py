"""``python -m benchmarks.limits [--write-readme]``: the controllers against the limit.

Per seabed family (issue 21, item 4), the nominal e_ss_rms of the regulator and of the
baselines ``simple`` and ``pid`` (as they are in the checkout), all flying the
configuration's echo sounder (``imagenex852`` by default: its noise included), beside
the two limits of ``bottomfollow bound`` on the same seabed and window: the
full-preview limit and the sensor-preview reference. Families:

* the shipped transects: the paper's sinusoid (``paper_sinusoid``), Bering, the
  Monterey flank and Portsmouth (``real_seabed``), on ``[600, 1000]`` s, with the
  bounds' wall time on one process;
* random cuts of the shipped Monterey grid, one per seed of
  :data:`benchmarks.seeds.REPORT_SEEDS` (``random_transects``, slopes <= 25 deg);
* synthetic families of :mod:`bottomfollow.designer.seabed.families` (sand waves,
  boulders, ramps, steps, seamounts), one member per report seed (``draw_family``
  with ``numpy.random.default_rng(seed)``);

the cuts and the synthetic seabeds on ``[T_SS, T_FINAL]``. Every run starts at the
target depth ``z_s(0) - h_d``. The acceptance ratios of the issue are computed and
printed as verdicts (not asserted): the regulator's e_ss_rms at most 1.5 x the
sensor-preview reference + 0.05 m on smooth families (ramps, seamounts, Bering, the
Monterey flank), 2 x + 0.05 m on rough ones (sand waves, boulders, Portsmouth); the
others are information. Also counted: the seabeds where the regulator is ahead of
``pid``.

Writes ``benchmarks/results/limits.{json,md}``; ``--write-readme`` rewrites the
README's block between ``<!-- limits:begin -->`` and ``<!-- limits:end -->`` from this
run (``--from-results``: from the last run's ``limits.json``, without running).
``--quick``: two families, one seed, a short window (seconds to minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import RESULTS_DIR, machine_info
from benchmarks.seeds import REPORT_SEEDS
from bottomfollow.designer.bound import BoundOptions, bound
from bottomfollow.designer.config import Config, load_config
from bottomfollow.designer.instruments import from_config
from bottomfollow.designer.seabed import Seabed, bathymetry_dir, load_grid, random_transects
from bottomfollow.designer.seabed import resolve_seabed as _resolve
from bottomfollow.designer.seabed.families import draw_family

README = Path(__file__).resolve().parents[1] / "README.md"
BEGIN, END = "<!-- limits:begin -->", "<!-- limits:end -->"

#: Window of the cuts and synthetic seabeds (s): 50 m of seabed after 30 m of lead.
T_FINAL, T_SS = 160.0, 60.0
#: Synthetic families flown, and the acceptance class of each family (issue 21).
SYNTHETIC = ("sandwaves", "boulders", "ramps", "steps", "seamounts")
CLASS = {"ramps": "smooth", "seamounts": "smooth", "bering": "smooth",
         "monterey_flank": "smooth", "sandwaves": "rough", "boulders": "rough",
         "portsmouth": "rough"}
#: Acceptance: regulator e_ss_rms <= factor x sensor-preview reference + offset (m).
ACCEPT = {"smooth": (1.5, 0.05), "rough": (2.0, 0.05)}
CONTROLLERS = ("regulator", "simple", "pid")
SHIPPED = (("sinusoid", "sinusoid", "paper_sinusoid"), ("bering", "bering", "real_seabed"),
           ("monterey_flank", "monterey_flank", "real_seabed"),
           ("portsmouth", "portsmouth", "real_seabed"))


@dataclass(frozen=True)
class Case:
    """One seabed of the benchmark: its family, how to rebuild it, config and window."""

    family: str
    seabed: str  # a --seabed specification, or cut:SEED
    config: str
    t_final: float
    t_ss: float


def cases(quick: bool = False, n_seeds: int = len(REPORT_SEEDS)) -> list[Case]:
    """Every seabed of the run (module doc): the first ``n_seeds`` report seeds."""
    seeds = REPORT_SEEDS[:1] if quick else REPORT_SEEDS[:n_seeds]
    tf, ts = (60.0, 30.0) if quick else (T_FINAL, T_SS)
    out: list[Case] = []
    if not quick:
        out += [Case(fam, spec, cfg, 1000.0, 600.0) for fam, spec, cfg in SHIPPED]
        out += [Case("random cuts", f"cut:{s}", "real_seabed", tf, ts) for s in seeds]
    for fam in (("sandwaves", "steps") if quick else SYNTHETIC):
        for s in seeds:
            spec = draw_family(fam, np.random.default_rng(s), length=1.2 * 0.5 * tf)
            out.append(Case(fam, spec, "real_seabed", tf, ts))
    return out


def resolve(spec: str, t_final: float) -> Seabed:
    """The seabed of a case (``cut:SEED``: the seed's random Monterey cut)."""
    if spec.startswith("cut:"):
        seed = int(spec.split(":")[1])
        grid = load_grid(bathymetry_dir() / "monterey_canyon_grid.npz")
        return random_transects(grid, 1, 1.2 * 0.5 * t_final, seed, prefix=f"cut{seed}_")[0]
    return _resolve(spec)


@lru_cache(maxsize=4)
def _design(name: str) -> tuple[Config, Any]:
    from bottomfollow.designer.design import run_design

    cfg = load_config(name)
    return cfg, run_design(cfg)


def run_case(case: Case) -> dict[str, Any]:
    """The controllers and the bounds on one case (one process)."""
    from bottomfollow.designer.sim import SimOptions, simulate

    cfg, design = _design(case.config)
    sb = resolve(case.seabed, case.t_final)
    opts = SimOptions(t_final=case.t_final, t_ss=case.t_ss,
                      z0=float(sb.depth_at(0.0)) - cfg.mission.h_d, sensor=from_config(cfg))
    row: dict[str, Any] = {**asdict(case), "name": sb.name, "sensor_preset": cfg.sensor.preset}
    for ctrl in CONTROLLERS:
        m = simulate(cfg, sb, ctrl, opts, design=design if ctrl == "regulator" else None).metrics
        row[ctrl] = m["e_ss_rms"]
        row[f"{ctrl}_converged"] = m["converged"]
    t0 = time.perf_counter()
    res = bound(cfg, sb, BoundOptions(t_final=case.t_final, t_ss=case.t_ss, workers=1))
    row["bound_wall_s"] = time.perf_counter() - t0
    ref = res.sensor
    if res.full is None or res.chase is None or res.mean is None or ref is None:
        raise RuntimeError(f"{sb.name}: bound computed no limit")
    row.update({"full": res.full.metrics["e_ss_rms"], "full_inf": res.full.metrics["e_ss_inf"],
                "full_status": res.full.metrics["solver_status"],
                "full_solve_s": res.full.metrics["solve_s"],
                "sensor": ref.metrics["e_ss_rms"], "sensor_strategy": ref.metrics["strategy"],
                "chase": res.chase.metrics["e_ss_rms"], "mean": res.mean.metrics["e_ss_rms"],
                "preview_m": res.preview_m})
    return row


def _limit(family: str, sensor: float) -> float | None:
    kind = CLASS.get(family)
    if kind is None:
        return None
    k, c = ACCEPT[kind]
    return k * sensor + c


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-family medians, the acceptance verdicts, the regulator against ``pid``."""
    families: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        families.setdefault(r["family"], []).append(r)
    fams = []
    for fam, rs in families.items():
        med = {k: statistics.median(r[k] for r in rs)
               for k in (*CONTROLLERS, "full", "sensor", "chase", "mean")}
        passed = [r["regulator"] <= lim for r in rs
                  if (lim := _limit(fam, r["sensor"])) is not None]
        fams.append({"family": fam, "n": len(rs), "class": CLASS.get(fam), **med,
                     "accept": ACCEPT.get(CLASS.get(fam, ""), None),
                     "passed": sum(passed) if passed else None,
                     "verdict": None if not passed else ("pass" if all(passed) else "FAIL")})
    behind = [{"name": r["name"], "family": r["family"], "regulator": r["regulator"],
               "pid": r["pid"]} for r in rows if not r["regulator"] < r["pid"]]
    order = [r["full"] <= min(r[c] for c in CONTROLLERS) + 1e-9 and r["full"] <= r["sensor"]
             + 1e-4 for r in rows]
    return {"families": fams, "ahead_of_pid": len(rows) - len(behind), "seabeds": len(rows),
            "behind_pid": behind, "full_lowest": sum(order)}


def _f(v: float | None) -> str:
    return "-" if v is None else f"{v:.3g}"


def _short_name(name: str) -> str:
    """A family member's own keys (``family:NAME:`` and depth, length, spacing dropped)."""
    if not name.startswith("family:"):
        return name
    keys = name.split(":", 2)[2].split(",")
    return ",".join(k for k in keys if k.split("=")[0] not in ("depth", "length", "spacing"))


def _ctrl(rows: list[dict[str, Any]], family: str, ctrl: str, value: float) -> str:
    """The median, marked when a run of the family did not converge (``simulate``'s flag:
    contact, divergence, or an error above ``h_d / 2`` at the end)."""
    bad = sum(not r[f"{ctrl}_converged"] for r in rows if r["family"] == family)
    return _f(value) + (f" ({bad} not converged)" if bad else "")


def markdown(rows: list[dict[str, Any]], summary: dict[str, Any], machine: dict[str, Any],
             command: str, wall_s: float) -> str:
    """The README block: the family table, the shipped transects' bounds, the verdicts."""
    took = f"{wall_s / 60:.0f} min" if wall_s == wall_s else "time not measured"
    lines = [f"Generated by `{command}` ({took} on {machine['cores']} cores, "
             f"load average {', '.join(f'{v:g}' for v in machine['load_average_at_start'])} "
             f"at the start; CasADi {machine['casadi']}). e_ss_rms in metres, nominal, "
             f"echo sounder `{rows[0]['sensor_preset']}`; median over the seabeds of a family. "
             "Limit: what the issue allows the regulator, k x sensor preview + 0.05 m.", "",
             "| family | seabeds | regulator | simple | pid | full preview | sensor preview "
             "(chase / mean) | limit | regulator within |",
             "|---|---|---|---|---|---|---|---|---|"]
    for f in summary["families"]:
        rs = [r for r in rows if r["family"] == f["family"]]
        lim = _limit(f["family"], f["sensor"])
        acc = "information" if f["verdict"] is None else (
            f"{f['passed']} of {f['n']}: **{f['verdict']}**")
        rule = "" if f["accept"] is None else f" ({f['accept'][0]:g} x + {f['accept'][1]:g})"
        c = {k: _ctrl(rows, f["family"], k, f[k]) for k in CONTROLLERS}
        lines.append(f"| {f['family']} | {len(rs)} | {c['regulator']} | {c['simple']} | "
                     f"{c['pid']} | {_f(f['full'])} | {_f(f['sensor'])} ({_f(f['chase'])}"
                     f" / {_f(f['mean'])}) | {_f(lim)}{rule} | {acc} |")
    lines += ["", f"The full-preview limit is at or below every controller and the sensor "
              f"preview on {summary['full_lowest']} of {summary['seabeds']} seabeds. The "
              f"regulator is ahead of `pid` on {summary['ahead_of_pid']} of "
              f"{summary['seabeds']} seabeds"
              + ("." if not summary["behind_pid"] else "; behind it on: " + ", ".join(
                  f"{b['family']} `{_short_name(b['name'])}` ({b['regulator']:.3g} vs "
                  f"{b['pid']:.3g} m)"
                  for b in summary["behind_pid"]) + "."), "",
              "The shipped transects on [600, 1000] s (`bottomfollow bound CONFIG --seabed S`, "
              "one process; full preview in windows of 80 + 20 s, the receding horizon "
              "re-planned at every ping over 6 s):", "",
              "| seabed | config | full preview (rms / inf) | IPOPT | sensor preview "
              "(chase / mean) | preview ahead | bound wall time |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["t_final"] == 1000.0:
            lines.append(f"| {r['family']} | `{r['config']}` | {_f(r['full'])} / "
                         f"{_f(r['full_inf'])} m | {r['full_status']} | {_f(r['sensor'])} "
                         f"({_f(r['chase'])} / {_f(r['mean'])}) | {r['preview_m']:.2f} m | "
                         f"{r['bound_wall_s']:.0f} s (full {r['full_solve_s']:.0f} s) |")
    return "\n".join(lines) + "\n"


def write_readme(block: str, readme: Path = README) -> None:
    """Replace the README's marked block by ``block`` (the markers must be there)."""
    text = readme.read_text(encoding="utf-8")
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise SystemExit(f"error: {readme}: needs one {BEGIN} ... {END} block")
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    readme.write_text(f"{head}{BEGIN}\n{block}{END}{tail}", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Run (or re-read), print, write the results and optionally the README block."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.limits", description=__doc__)
    p.add_argument("--quick", action="store_true", help="two families, one seed, 30 s window")
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--seeds", type=int, default=len(REPORT_SEEDS), metavar="N",
                   help=f"the first N report seeds (default all {len(REPORT_SEEDS)})")
    p.add_argument("--write-readme", action="store_true",
                   help="rewrite the README's limits block from the results")
    p.add_argument("--from-results", action="store_true",
                   help="do not run: use benchmarks/results/limits.json")
    p.add_argument("--partial", action="store_true", help="do not run: use the seabeds an "
                   "interrupted run finished (limits.partial.json), said so in the tables")
    a = p.parse_args(argv)
    path = RESULTS_DIR / "limits.json"
    if a.partial:
        part = RESULTS_DIR / "limits.partial.json"
        if not part.exists():
            print(f"error: --partial: {part} not found", file=sys.stderr)
            return 2
        saved = json.loads(part.read_text())
        rows = saved["rows"]
        data = {"machine": saved["started"], "wall_s": float("nan"), "rows": rows,
                "summary": summarise(rows),
                "command": f"python -m benchmarks.limits (interrupted: {len(rows)} of "
                f"{len(cases(False, a.seeds))} seabeds) && python -m benchmarks.limits --partial"}
        path.write_text(json.dumps(data, indent=1) + "\n")
        a.from_results = True
    elif a.from_results:
        if not path.exists():
            print(f"error: --from-results: {path} not found; run without it first",
                  file=sys.stderr)
            return 2
        data = json.loads(path.read_text())
    else:
        machine = machine_info()
        t0 = time.perf_counter()
        todo = cases(a.quick, a.seeds)
        workers = max(1, min(a.workers or os.cpu_count() or 1, len(todo)))
        print(f"[limits] {len(todo)} seabeds on {workers} processes ...", file=sys.stderr)
        # the long cases first, so that the processes end together
        todo_sorted = sorted(todo, key=lambda c: -(c.t_final - c.t_ss))
        rows: list[dict[str, Any]] = []
        RESULTS_DIR.mkdir(exist_ok=True)
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_case, c) for c in todo_sorted]
            for fut in as_completed(futures):
                rows.append(fut.result())
                r = rows[-1]
                print(f"[limits] {len(rows)}/{len(todo)} {r['family']}: regulator "
                      f"{r['regulator']:.3g}, full {r['full']:.3g}, sensor {r['sensor']:.3g} m "
                      f"({r['bound_wall_s']:.0f} s)", file=sys.stderr)
                (RESULTS_DIR / "limits.partial.json").write_text(json.dumps(
                    {"started": machine, "rows": rows}, indent=1))
        order = {c: i for i, c in enumerate(todo)}
        rows.sort(key=lambda r: order[Case(r["family"], r["seabed"], r["config"], r["t_final"],
                                               r["t_ss"])])
        command = "python -m benchmarks.limits" + (" --quick" if a.quick else "") + (
            f" --seeds {a.seeds}" if a.seeds != len(REPORT_SEEDS) and not a.quick else "")
        data = {"machine": machine, "command": command, "wall_s": time.perf_counter() - t0,
                "rows": rows, "summary": summarise(rows)}
        path.write_text(json.dumps(data, indent=1) + "\n")
    md = markdown(data["rows"], data["summary"], data["machine"], data["command"],
                  data["wall_s"])
    if not a.from_results:
        (RESULTS_DIR / "limits.md").write_text(md)
    print(md)
    for f in data["summary"]["families"]:
        if f["verdict"] is not None:
            print(f"verdict {f['family']}: regulator within {f['accept'][0]:g} x sensor preview "
                  f"+ {f['accept'][1]:g} m on {f['passed']} of {f['n']}: {f['verdict']}")
    if a.write_readme:
        write_readme(md)
        print(f"rewrote the limits block of {README}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
