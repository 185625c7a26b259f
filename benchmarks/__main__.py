"""``python -m benchmarks [--quick]``: every benchmark, one results table.

Runs, in order:

1. design time per stage for N = 1, 2, 3 (:mod:`benchmarks.design_timing`),
   targets N = 1 < 2 s, N = 2 < 15 s, N = 3 < 5 min; the regulator residuals
   (N = 2: off-grid <= 1e-5);
2. regulator residual against grid size, with a PNG plot
   (:mod:`benchmarks.design_grid`);
3. the generated C step for each design: instructions (callgrind) and time
   per ``bf_step``, double and float, sizes; the Python reference and a
   CasADi-generated baseline side by side (:mod:`benchmarks.c_step`);
4. closed-loop simulation speed and Monte Carlo throughput
   (:mod:`benchmarks.simulation`);
5. start-up of the command line, ``bottomfollow --version`` and ``bottomfollow
   design`` in fresh processes (:mod:`benchmarks.cli_timing`);
6. (full run only) the stability and echo-loop stages on one BLAS thread and
   on all cores, idle and beside busy processes (:mod:`benchmarks.blas_threads`),
   and ``bottomfollow tune`` on the Portsmouth survey (:mod:`benchmarks.tune_timing`);
7. the safety campaign of the echo-sounder path (:mod:`benchmarks.safety`;
   also ``benchmarks/results/safety.{json,md}``, ``safety_quick.*`` with ``--quick``,
   where its checks are reported without a target: 33 draws are no verdict).

Writes ``results.json`` (every figure, the raw data and the machine),
``results.md`` (the table) and ``design_timing.json`` (as ``python -m
benchmarks.design_timing``), all three in ``--out`` (default
``benchmarks/results``), and prints the table. ``--quick`` (CI, seconds):
N = 1 only, a coarse grid sweep, short C runs with gcc only, a 4-run
Monte Carlo extrapolated to 100 runs, 3 repeats of each CLI start-up and
the quick safety campaign (33 draws).
``--readme README.md`` runs nothing: it writes the last full run's table
(``OUT/results.md``, refused when it is a ``--quick`` run; paths relative to the
checkout) into the README between :data:`README_BEGIN` and :data:`README_END`, so that
no figure of the README's Benchmarks section is typed by hand.
A benchmark that raises becomes a ``CRASHED`` row (with the traceback on
stderr) and the others still run. Exit status 0 whatever the figures (they
are reported, not asserted) unless ``--strict`` is given, then 1 if a target
of the code fails (instruction counts, sizes, errors, residuals: ``FAIL``) or a
benchmark crashed (CI runs ``--quick --strict``); a missed wall-clock target is
``SLOW`` (the machine's load decides it), which fails only with
``--strict-timing``; 2 on bad usage.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks import (
    blas_threads,
    c_step,
    cli_timing,
    design_grid,
    design_timing,
    safety,
    simulation,
    tune_timing,
)
from benchmarks.common import (
    CRASH,
    FAIL,
    PASS,
    RESULTS_DIR,
    SLOW,
    Row,
    Section,
    fmt_s,
    machine_info,
    machine_line,
    markdown_table,
    timing_verdict,
    verdict,
)
from bottomfollow.designer.config import ConfigError

README_BEGIN = ("<!-- benchmarks:begin (python -m benchmarks, then "
                "python -m benchmarks --readme README.md) -->")
README_END = "<!-- benchmarks:end -->"


def update_readme(readme: Path, out_dir: Path) -> None:
    """Replace the README's block between :data:`README_BEGIN` and :data:`README_END` by
    the table of the full run in ``out_dir`` (``results.md`` without its title).

    Raises
    ------
    ConfigError
        The results are missing or from ``--quick``, or the README has no markers.
    """
    js, md = out_dir / "results.json", out_dir / "results.md"
    if not (js.is_file() and md.is_file()):
        raise ConfigError("--readme", f"{md} not found: run python -m benchmarks first")
    if json.loads(js.read_text(encoding="utf-8")).get("quick"):
        raise ConfigError("--readme", f"{js} is a --quick run")
    root = str(Path(__file__).resolve().parents[1]) + "/"
    body = md.read_text(encoding="utf-8").split("\n", 1)[1].strip("\n").replace(root, "")
    text = readme.read_text(encoding="utf-8")
    a, b = text.find(README_BEGIN), text.find(README_END)
    if a < 0 or b < a:
        raise ConfigError("--readme", f"{readme} has no {README_BEGIN!r} ... {README_END!r} block")
    readme.write_text(text[:a] + f"{README_BEGIN}\n{body}\n{README_END}"
                      + text[b + len(README_END):], encoding="utf-8")


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _guarded(name: str, fn: Callable[[], Section]) -> Section:
    """Run one benchmark; a crash becomes a ``CRASHED`` row (with the traceback on stderr)."""
    t0 = time.perf_counter()
    _say(f"[benchmarks] {name} ...")
    try:
        sec = fn()
    except Exception as exc:  # one broken part must not hide the others' figures
        traceback.print_exc()
        sec = Section(name)
        sec.crash(name, exc)
    _say(f"[benchmarks] {name} done in {time.perf_counter() - t0:.1f} s")
    return sec


def design_section(Ns: tuple[int, ...], designs: dict[int, Any], out: Path) -> Section:
    """Design time per stage; fills ``designs`` (N -> Design) for the later parts and
    writes ``OUT/design_timing.json``."""
    sec = Section("design")
    rows = []
    for N in Ns:
        try:
            row, d = design_timing.measure_design(N)
        except Exception as exc:  # e.g. RegulatorError: report, keep the other N
            traceback.print_exc()
            sec.crash(f"N={N} design", exc, f"< {design_timing.TARGET_S[N]:g} s")
            continue
        rows.append(row)
        designs[N] = d
        t = d.timing
        stages = ", ".join(f"{s} {t[s]:.2f}" for s in design_timing.STAGES)
        sec.add(f"N={N} design total ({row['method']}, {row['n_points']} points; {stages} s)",
                fmt_s(t["total"]), f"< {design_timing.TARGET_S[N]:g} s",
                timing_verdict(t["total"] <= design_timing.TARGET_S[N]))
        res = d.residuals
        tgt = design_timing.TARGET_RESIDUAL_N2 if N == 2 else None
        sec.add(f"N={N} regulator residual of eq. (10), at the collocation points / at "
                f"{res['n_test']} off-grid points",
                f"{res['collocation']:.1e} / {res['test']:.1e}",
                f"off-grid <= {tgt:g}" if tgt else "",
                verdict(res["test"] <= tgt) if tgt else "")
    sec.data = {"rows": rows}
    path = design_timing.write_json(rows, out)
    sec.notes.append(f"also written: {path}")
    return sec


def c_sections(designs: dict[int, Any], quick: bool, work_root: Path) -> list[Section]:
    """The C-step benchmark for each design."""
    from bottomfollow.designer.controller.emit import render_controller
    from bottomfollow.designer.controller.params import controller_params

    settings = c_step.Settings.quick() if quick else c_step.Settings()
    compilers = [c for c in c_step.available_compilers() if not quick or c == "gcc"]
    out = []
    for N, d in sorted(designs.items()):
        def one(N: int = N, d: Any = d) -> Section:
            return c_step.bench_design(f"N={N}", controller_params(d), render_controller(d),
                                       work_root / f"N{N}", settings, default=N == 1,
                                       compilers=compilers)
        out.append(_guarded(f"C step N={N}", one))
    return out


def write_results(sections: list[Section], machine: dict[str, Any], args: argparse.Namespace,
                  wall_s: float, out_dir: Path) -> tuple[Path, Path, str]:
    """``results.json`` and ``results.md``; returns their paths and the markdown text."""
    rows: list[Row] = [r for s in sections for r in s.rows]
    rows.append(Row("all", "benchmark wall time" + (" (--quick)" if args.quick else ""),
                    fmt_s(wall_s)))
    failed = [r for r in rows if r.status in (FAIL, CRASH)]
    crashed = [r for r in rows if r.status == CRASH]
    slow = [r for r in rows if r.status == SLOW]
    passed = [r for r in rows if r.status == PASS]
    notes = [n for s in sections for n in s.notes]
    head = [
        "# Benchmarks" + (" (quick mode)" if args.quick else ""),
        "",
        f"Machine: {machine_line(machine)}; load average at start "
        f"{machine['load_average_at_start']}.",
        "",
        f"Command: `python -m benchmarks{' --quick' if args.quick else ''}`; "
        f"{len(passed)} targets pass, {len(failed) - len(crashed)} fail, "
        f"{len(slow)} wall-clock targets missed (SLOW, at this load), "
        f"{len(crashed)} benchmark parts crashed.",
        "",
        "",
    ]
    md = "\n".join(head) + markdown_table(rows) + "\n"
    if notes:
        md += "\nNotes:\n\n" + "\n".join(f"- {n}" for n in notes) + "\n"
    out_dir.mkdir(parents=True, exist_ok=True)
    md_path = out_dir / "results.md"
    md_path.write_text(md, encoding="utf-8")
    payload = {
        "command": "python -m benchmarks" + (" --quick" if args.quick else ""),
        "quick": bool(args.quick),
        "machine": machine,
        "wall_s": wall_s,
        "failed": [f"{r.area}: {r.metric}" for r in failed],
        "slow": [f"{r.area}: {r.metric}" for r in slow],
        "sections": {s.name + ("" if i == 0 else f" #{i}"): s.to_json()
                     for s, i in _numbered(sections)},
    }
    js_path = out_dir / "results.json"
    js_path.write_text(json.dumps(payload, indent=2, default=_json_default) + "\n",
                       encoding="utf-8")
    return js_path, md_path, md


def _numbered(sections: list[Section]) -> list[tuple[Section, int]]:
    """Sections with a per-name counter (several ``C step`` sections)."""
    seen: dict[str, int] = {}
    out = []
    for s in sections:
        out.append((s, seen.get(s.name, 0)))
        seen[s.name] = seen.get(s.name, 0) + 1
    return out


def _json_default(obj: Any) -> Any:
    """numpy scalars and anything else JSON does not know."""
    if hasattr(obj, "item"):
        return obj.item()
    return str(obj)


def main(argv: list[str] | None = None) -> int:
    """Run every benchmark, write the results, print the table."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="CI mode: N = 1, short runs (seconds)")
    ap.add_argument("--strict", action="store_true",
                    help="exit 1 if a target of the code fails (FAIL) or a benchmark crashes")
    ap.add_argument("--strict-timing", action="store_true",
                    help="as --strict, and exit 1 on a missed wall-clock target (SLOW) too")
    ap.add_argument("--out", type=Path, default=RESULTS_DIR,
                    help=f"output directory (default: {RESULTS_DIR})")
    ap.add_argument("--readme", type=Path, metavar="README",
                    help="run nothing: write the last full run's table (in --out) into README")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    if args.readme is not None:
        try:
            update_readme(args.readme, args.out)
        except (ConfigError, OSError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(f"written: {args.readme}")
        return 0
    t0 = time.perf_counter()
    machine = machine_info()
    _say(f"[benchmarks] machine: {machine_line(machine)}")
    designs: dict[int, Any] = {}
    Ns = (1,) if args.quick else (1, 2, 3)
    sections = [_guarded("design", lambda: design_section(Ns, designs, args.out))]
    sections.append(_guarded("grid", lambda: design_grid.run(args.out, quick=args.quick)))
    with tempfile.TemporaryDirectory(prefix="bf_bench_") as tmp:
        sections += c_sections(designs, args.quick, Path(tmp))
    if 1 in designs:
        sections.append(_guarded("simulation",
                                 lambda: simulation.run(designs[1], quick=args.quick)))
    else:
        sec = Section("simulation")
        sec.crash("closed-loop simulation",
                  RuntimeError("no N=1 design (the design benchmark failed)"))
        sections.append(sec)
    sections.append(_guarded("cli", lambda: cli_timing.run_section(quick=args.quick)))
    if not args.quick:
        sections.append(_guarded("BLAS threads", blas_threads.run_section))
        sections.append(_guarded("tune", tune_timing.run_section))
    sections.append(_guarded("safety", lambda: safety.section(args.quick, args.out)))
    wall = time.perf_counter() - t0
    js, md_path, md = write_results(sections, machine, args, wall, args.out)
    print(md)
    print(f"written: {js}, {md_path}")
    bad = {FAIL, CRASH} | ({SLOW} if args.strict_timing else set())
    failed = any(r.status in bad for s in sections for r in s.rows)
    return 1 if ((args.strict or args.strict_timing) and failed) else 0


if __name__ == "__main__":
    sys.exit(main())
