"""Cost of one control step: the generated C, the Python reference, a CasADi baseline.

For one design (``controller_params`` and the files of
``codegen.render.render_controller``) this measures, for ``bf_real`` double
and float and for every available compiler (gcc, clang; ``-O2``):

* instructions per ``bf_step`` with ``valgrind --tool=callgrind
  --toggle-collect=bf_step`` (inclusive: libm calls count), as the difference
  of a run of ``2M`` and one of ``M`` steps divided by ``M``, so start-up and
  first-call costs (lazy binding of ``sin``/``cos``) cancel;
* nanoseconds per step: a timing loop of ``M`` steps, the median of several
  repetitions (after a warm-up run);
* ``sizeof(bf_controller)``, the bytes of the static const arrays left in the
  object (``nm -S``: read-only data symbols) and the object's text, data and
  bss sizes (``size``).

The timed input is one deterministic pseudo-random measurement sequence
(:func:`measurement_sequence`): depth every step, a fresh altitude every 10th
step. The same sequence drives the Python reference
(:class:`designer.reference.ReferenceController`, timed per step) and the
baseline: the same control step written as one CasADi Function
(:mod:`benchmarks.casadi_step`), exported with CasADi's C code generator and
measured the same way. Before anything is timed, every build's outputs are
checked against the reference on a sequence with faults
(:func:`stress_sequence`: dropouts, outliers, an altimeter outage, a seabed
off the table, the altitude floor): the double build of ``bf_step`` to
1e-12, the CasADi Function and its compiled C to ``VERIFY_TOL``; a CasADi
baseline that disagrees is not timed.
"""

from __future__ import annotations

import re
import shutil
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import casadi_step
from benchmarks.common import CommandError, Section, run, timing_verdict, verdict
from benchmarks.seeds import INPUT_SEEDS
from bottomfollow.designer.controller.reference import ReferenceController

DRIVER = Path(__file__).resolve().parent / "bench_driver.c"
#: Outputs of the CasADi step and of the double C build must match the reference this well.
VERIFY_TOL = 1e-9
#: Acceptance targets (issue "Benchmarks").
TARGET_IR = 5000.0
#: bf_step_range with the clearance layer (issue 19, item 6): instructions per step, gcc
#: -O2 double, the default design.
TARGET_IR_RANGE = 8000.0
#: N = 2 targets (issue 13, item 5): instructions per step (gcc double) and the bytes of the
#: regulator table's static const arrays (``bf_tab*``) in the float build.
TARGET_IR_N2 = 20000.0
TARGET_TABLE_BYTES_N2 = 32 * 1024
REALS = ("double", "float")
#: CasADi sources above this size (bytes) are built with gcc only.
CASADI_SMALL_SOURCE = 300_000


@dataclass(frozen=True)
class Settings:
    """Sizes of the runs (steps) and repetitions.

    Timing: ``reps`` rounds in one driver process, each running every
    implementation of one compiler and precision (ours, CasADi) in turn for
    ``m_time`` steps (about a millisecond for N = 1), so that a change of
    machine load hits both alike; the figure is the median over the rounds.
    """

    m_callgrind: int = 5000
    m_time: int = 2000
    reps: int = 51
    py_steps: int = 500
    py_reps: int = 11
    verify_steps: int = 3000
    verify_py_steps: int = 1000

    @classmethod
    def quick(cls) -> Settings:
        """Smaller runs for CI (a few seconds)."""
        return cls(m_callgrind=1000, m_time=2000, reps=15, py_steps=300, py_reps=5,
                   verify_steps=3000, verify_py_steps=1000)


def measurement_sequence(params: dict[str, Any], steps: int,
                         seed: int = INPUT_SEEDS["measurement_sequence"]) -> np.ndarray:
    """``(steps, 3)`` array of ``[depth, altitude, altitude_fresh]``, deterministic.

    The vehicle rides ``h_d`` above a seabed ``45 + 4 sin(2 pi V_d t / 100)``
    (m) with a slow depth wander of 0.3 m and seeded Gaussian noise (0.02 m on
    depth, 0.05 m on altitude); a fresh altitude sample every 10th step, the
    last one repeated in between.
    """
    rng = np.random.default_rng(seed)
    dt = float(params["dt"])
    k = np.arange(steps)
    t = k * dt
    z_s = 45.0 + 4.0 * np.sin(2.0 * np.pi * float(params["V_d"]) * t / 100.0)
    depth = z_s - float(params["h_d"]) + 0.3 * np.sin(0.05 * t) + 0.02 * rng.standard_normal(steps)
    alt_true = z_s - depth + 0.05 * rng.standard_normal(steps)
    fresh = (k % 10 == 0)
    sample_idx = np.maximum.accumulate(np.where(fresh, k, 0))
    altitude = alt_true[sample_idx]
    return np.stack([depth, altitude, fresh.astype(float)], axis=1)


def stress_sequence(params: dict[str, Any], steps: int,
                    seed: int = INPUT_SEEDS["stress_sequence"]) -> np.ndarray:
    """:func:`measurement_sequence` with faults, to check the branches of an implementation.

    Seeded: 3 % of the fresh altitude samples NaN and 3 % offset by +6 m (the
    innovation gate), 0.5 % of the depths NaN; from step ``steps / 5`` an
    altimeter outage of ``alt_outage_steps + 200`` steps (climb, hold depth),
    after which the seabed reads 4 m deeper; at ``steps / 2`` the seabed
    drops 15 m (off the regulator table) and at ``3 steps / 4`` rises to 2 m
    below the vehicle (the altitude floor).
    """
    meas = measurement_sequence(params, steps, seed)
    rng = np.random.default_rng(seed + 1)
    fresh = meas[:, 2] != 0.0
    u = rng.random(steps)
    a = steps // 5
    b = min(steps, a + int(params.get("alt_outage_steps", 500)) + 200)
    meas[b:, 1] += 4.0
    meas[steps // 2:, 1] += 15.0
    meas[3 * steps // 4:, 1] = 2.0 + 0.05 * rng.standard_normal(steps - 3 * steps // 4)
    meas[fresh & (u < 0.03), 1] = np.nan
    meas[fresh & (u > 0.97), 1] += 6.0
    meas[rng.random(steps) < 0.005, 0] = np.nan
    meas[a:b, 1] = np.nan
    return meas


def flags_seen(params: dict[str, Any], meas: np.ndarray) -> list[str]:
    """Names of the reference's status flags raised over ``meas``."""
    ref = ReferenceController(params)
    ref.init(float(meas[0, 0]), float(meas[0, 1]))
    seen = 0
    for d, a, f in meas:
        seen |= ref.step(float(d), float(a), int(f))[2]
    return [name for name, bit in params["flags"].items() if seen & bit]


def write_measurements(path: Path, meas: np.ndarray) -> Path:
    """Write the sequence as little-endian doubles, three per step."""
    np.ascontiguousarray(meas, dtype="<f8").tofile(path)
    return path


def reference_outputs(params: dict[str, Any], meas: np.ndarray) -> np.ndarray:
    """``(k, 2)`` outputs ``(u_ref, q_ref)`` of the Python reference on ``meas``."""
    ref = ReferenceController(params)
    ref.init(float(meas[0, 0]), float(meas[0, 1]))
    out = np.empty((len(meas), 2))
    for k, (d, a, f) in enumerate(meas):
        u, q, _ = ref.step(float(d), float(a), int(f))
        out[k] = (u, q)
    return out


def python_ns_per_step(params: dict[str, Any], meas: np.ndarray, reps: int) -> float:
    """Median over ``reps`` of the time (ns) of ``ReferenceController.step`` per call."""
    times = []
    for _ in range(reps):
        ref = ReferenceController(params)
        ref.init(float(meas[0, 0]), float(meas[0, 1]))
        step = ref.step
        rows = [(float(d), float(a), int(f)) for d, a, f in meas]
        t0 = time.perf_counter()
        for d, a, f in rows:
            step(d, a, f)
        times.append((time.perf_counter() - t0) / len(rows) * 1e9)
    return statistics.median(times)


# ------------------------------------------------------------------ builds


@dataclass(frozen=True)
class Build:
    """One implementation inside a compiled driver, and its object file."""

    impl: str       # "ours" or "casadi" (the driver's IMPL argument)
    cc: str
    real: str
    exe: Path
    obj: Path
    entry: str      # function whose inclusive cost is one step
    compile_s: float


def _defs(real: str) -> list[str]:
    return ["-DBF_REAL_FLOAT", "-Dcasadi_real=float"] if real == "float" else []


def compile_ours(src: Path, cc: str, real: str, work: Path) -> tuple[Path, float]:
    """``bf_controller.c`` -> object (``-O2 -std=c99``); returns it and the compile time."""
    obj = work / f"ours_{Path(cc).name}_{real}.o"
    t0 = time.perf_counter()
    run([cc, "-O2", "-std=c99", *_defs(real), "-I", src, "-c", src / "bf_controller.c",
         "-o", obj])
    return obj, time.perf_counter() - t0


def compile_casadi(src: Path, cc: str, real: str, work: Path) -> tuple[Path, float]:
    """CasADi's ``bf_casadi_step.c`` -> object (``-O2``); returns it and the compile time."""
    obj = work / f"casadi_{Path(cc).name}_{real}.o"
    t0 = time.perf_counter()
    run([cc, "-O2", *_defs(real), "-I", src, "-c", src / "bf_casadi_step.c", "-o", obj],
        timeout=1800)
    return obj, time.perf_counter() - t0


def link_driver(src: Path, cc: str, real: str, work: Path, ours: Path,
                casadi: Path | None, n_state: int) -> Path:
    """The driver with ``bf_step`` and, if ``casadi`` is given, the CasADi step."""
    exe = work / f"driver_{Path(cc).name}_{real}{'_both' if casadi else ''}"
    defs = [*_defs(real), "-DBENCH_OURS"]
    objs = [ours]
    if casadi is not None:
        defs += ["-DBENCH_CASADI", f"-DBENCH_NS={n_state}"]
        objs.append(casadi)
    run([cc, "-O2", "-std=c99", *defs, "-I", src, DRIVER, *objs, "-lm", "-o", exe])
    return exe


# ------------------------------------------------------------ measurements


def callgrind_total(exe: Path, impl: str, entry: str, meas_path: Path, steps: int,
                    work: Path) -> tuple[int, dict[str, int]]:
    """Instructions executed inside ``entry`` (inclusive) over ``steps`` steps.

    Returns the total and its split by function (self cost, from
    ``callgrind_annotate``; empty if that script is missing).
    """
    out = work / f"callgrind.{exe.name}.{impl}.{steps}.out"
    run(["valgrind", "--tool=callgrind", f"--toggle-collect={entry}",
         f"--callgrind-out-file={out}", exe, "run", impl, meas_path, str(steps)], timeout=1800)
    text = out.read_text(encoding="utf-8", errors="replace")
    found = re.search(r"^(?:summary|totals):\s*(\d+)", text, re.MULTILINE)
    if found is None:
        raise CommandError(f"no totals in {out}")
    split: dict[str, int] = {}
    if shutil.which("callgrind_annotate"):
        ann = run(["callgrind_annotate", "--threshold=100", out]).stdout
        for line in ann.splitlines():
            hit = re.match(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(\S.*)$", line)
            if hit is None or "PROGRAM TOTALS" in line:
                continue
            where = hit.group(2)
            name = where.split(" [", 1)[0].rsplit(":", 1)[-1]
            key = f"libm:{name}" if ("libm" in where or "sysdeps" in where) else name
            split[key] = split.get(key, 0) + int(hit.group(1).replace(",", ""))
    out.unlink()
    return int(found.group(1)), split


def ir_per_step(b: Build, meas_path: Path, m: int, work: Path
                ) -> tuple[float, dict[str, float]]:
    """``(Ir(2M) - Ir(M)) / M`` inside the step function, and its split by function."""
    big, split_big = callgrind_total(b.exe, b.impl, b.entry, meas_path, 2 * m, work)
    small, split_small = callgrind_total(b.exe, b.impl, b.entry, meas_path, m, work)
    split = {k: (v - split_small.get(k, 0)) / m for k, v in split_big.items()}
    split = {k: v for k, v in split.items() if abs(v) >= 0.5}  # start-up costs cancel to 0
    return (big - small) / m, dict(sorted(split.items(), key=lambda kv: -kv[1]))


def ns_interleaved(builds: list[Build], meas_path: Path, m: int, reps: int
                   ) -> dict[str, list[float]]:
    """ns per step of every run: ``reps`` rounds, each running every build in turn.

    All builds must be in the same driver (one compiler and precision).
    """
    exe = builds[0].exe
    proc = run([exe, "time", meas_path, str(m), str(reps), *(b.impl for b in builds)])
    out: dict[str, list[float]] = {b.impl: [] for b in builds}
    for line in proc.stdout.splitlines():
        name, val = line.split()
        out[name].append(float(val))
    return out


def dump_outputs(b: Build, meas_path: Path, k: int) -> np.ndarray:
    """``(k, 2)`` outputs of the compiled step."""
    proc = run([b.exe, "dump", b.impl, meas_path, str(k)])
    return np.array([[float(v) for v in ln.split()] for ln in proc.stdout.splitlines()])


def state_bytes(b: Build) -> int:
    """``sizeof(bf_controller)`` (ours) or the CasADi state and work arrays."""
    return int(run([b.exe, "sizeof", b.impl]).stdout.strip())


def object_sizes(obj: Path) -> dict[str, int]:
    """``size`` (Berkeley) text, data and bss of an object file."""
    lines = run(["size", obj]).stdout.strip().splitlines()
    text, data, bss = (int(v) for v in lines[-1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def const_arrays(obj: Path) -> dict[str, int]:
    """Read-only data symbols (static const arrays) of an object and their bytes (``nm -S``)."""
    out: dict[str, int] = {}
    for line in run(["nm", "-S", "--defined-only", obj]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in ("r", "R"):
            out[parts[3]] = int(parts[1], 16)
    return out


# ------------------------------------------------------------------- bench


def _fmt_int(v: float) -> str:
    return f"{v:,.0f}"


def _fmt_ns(v: float) -> str:
    return f"{v:,.0f} ns" if v >= 100 else f"{v:.1f} ns"


def available_compilers() -> list[str]:
    """gcc and clang, those installed (gcc first: it is the reference compiler)."""
    return [c for c in ("gcc", "clang") if shutil.which(c)]


def measure_build(b: Build, s: Settings, meas_path: Path, work: Path,
                  have_valgrind: bool) -> dict[str, Any]:
    """Instructions and sizes of one build (time: :func:`ns_interleaved`)."""
    rec: dict[str, Any] = {"impl": b.impl, "cc": b.cc, "real": b.real,
                           "compile_s": round(b.compile_s, 3)}
    if have_valgrind:
        rec["ir_per_step"], rec["ir_split_per_step"] = ir_per_step(b, meas_path,
                                                                   s.m_callgrind, work)
    rec["state_bytes"] = state_bytes(b)
    rec["object"] = object_sizes(b.obj)
    consts = const_arrays(b.obj)
    rec["const_arrays"] = consts
    rec["const_bytes"] = sum(consts.values())
    return rec


def bench_design(label: str, params: dict[str, Any], files: dict[str, str], work: Path,
                 s: Settings, default: bool, compilers: list[str] | None = None) -> Section:
    """Every C-step figure for one design.

    Parameters
    ----------
    label : str
        Row prefix, e.g. ``"N=1"``.
    params : dict
        :func:`designer.reference.controller_params` of the design.
    files : dict
        ``codegen.render.render_controller`` output for the same design.
    work : Path
        Scratch directory for sources, objects, drivers and callgrind files.
    s : Settings
        Run sizes.
    default : bool
        The default design: the instruction target applies.
    compilers : list of str, optional
        Compilers to use (default: :func:`available_compilers`). The CasADi
        baseline is built with the others than gcc only if its source is
        under :data:`CASADI_SMALL_SOURCE` bytes (large tables take gcc
        minutes).
    """
    sec = Section("C step")
    work.mkdir(parents=True, exist_ok=True)
    n_meas = max(2 * s.m_callgrind, s.m_time, s.py_steps)
    meas = measurement_sequence(params, n_meas)
    meas_path = write_measurements(work / "meas.bin", meas)
    stress = stress_sequence(params, s.verify_steps)
    stress_path = write_measurements(work / "stress.bin", stress)
    data: dict[str, Any] = {"label": label, "N": params["N"], "method": params["method"],
                            "settings": s.__dict__, "builds": []}
    sec.data = data
    compilers = available_compilers() if compilers is None else compilers
    have_valgrind = shutil.which("valgrind") is not None
    if not have_valgrind:
        sec.skip(f"{label}: instructions per step", "valgrind not installed: not counted",
                 f"<= {TARGET_IR:g} (double)" if default else "")
    if not shutil.which("clang"):
        sec.skip(f"{label}: clang builds", "clang not installed: gcc builds only")
    # Python reference: outputs for verification, and its time per step
    ref_out = reference_outputs(params, stress)
    data["verify_flags_exercised"] = flags_seen(params, stress)
    py_ns = python_ns_per_step(params, meas[: s.py_steps], s.py_reps)
    data["python_ns_per_step"] = py_ns
    if not compilers:
        sec.skip(f"{label}: generated C", "no C compiler (gcc/clang) found")
        sec.add(f"{label}: Python reference step", _fmt_ns(py_ns))
        return sec

    src = work / "src"
    src.mkdir(exist_ok=True)
    for name, text in files.items():
        (src / name).write_text(text, encoding="utf-8")
    # the CasADi baseline: check the Function first, then generate it
    t0 = time.perf_counter()
    cas_err_py = casadi_step.verify(params, stress_sequence(params, s.verify_py_steps),
                                    s.verify_py_steps)
    casadi_step.generate_c(params, src)
    data["casadi_generate_s"] = time.perf_counter() - t0
    data["casadi_verify_function"] = cas_err_py
    n_state = casadi_step.state_size(params)
    cas_size = (src / "bf_casadi_step.c").stat().st_size
    data["casadi_source_bytes"] = cas_size

    recs: dict[tuple[str, str, str], dict[str, Any]] = {}
    for cc in compilers:
        ccn = Path(cc).name
        with_casadi = cas_err_py <= VERIFY_TOL
        if not with_casadi:
            sec.notes.append(f"{label}: CasADi Function differs from the reference by "
                             f"{cas_err_py:.2e}: baseline not built")
        elif ccn != "gcc" and cas_size > CASADI_SMALL_SOURCE:
            sec.notes.append(f"{label}: CasADi baseline not built with {ccn} "
                             f"(source {cas_size:,} B; gcc only)")
            with_casadi = False
        for real in REALS:
            o_obj, o_s = compile_ours(src, cc, real, work)
            c_obj: Path | None = None
            c_s = 0.0
            if with_casadi:
                try:
                    c_obj, c_s = compile_casadi(src, cc, real, work)
                except CommandError as exc:
                    sec.skip(f"{label}: CasADi step, {ccn} {real}",
                             f"does not compile: {str(exc).splitlines()[0]}")
            exe = link_driver(src, cc, real, work, o_obj, c_obj, n_state)
            builds = [Build("ours", ccn, real, exe, o_obj, "bf_step", o_s)]
            if c_obj is not None:
                builds.append(Build("casadi", ccn, real, exe, c_obj, casadi_step.FUNCTION_NAME,
                                    c_s))
            timed = []
            for b in builds:
                err = float(np.max(np.abs(dump_outputs(b, stress_path, s.verify_steps)
                                          - ref_out)))
                if b.impl == "casadi" and real == "double" and not err <= VERIFY_TOL:
                    sec.skip(f"{label}: CasADi step, {ccn} {real}",
                             f"compiled CasADi step differs from the reference by {err:.2e}: "
                             "not measured", f"<= {VERIFY_TOL:g}")
                    continue
                rec = measure_build(b, s, meas_path, work, have_valgrind)
                rec["max_abs_diff_vs_reference"] = err
                recs[(b.impl, ccn, real)] = rec
                data["builds"].append(rec)
                timed.append(b)
            if have_valgrind and real == "double":  # the echo-sounder path beside bf_step
                rb = Build("range", ccn, real, exe, o_obj, "bf_step_range", o_s)
                ir_r, _ = ir_per_step(rb, meas_path, s.m_callgrind, work)
                data.setdefault("range_ir_per_step", {})[ccn] = ir_r
            ns = ns_interleaved(timed, meas_path, s.m_time, s.reps)
            for b in timed:
                rec = recs[(b.impl, ccn, real)]
                rec["ns_reps"] = ns[b.impl]
                rec["ns_per_step"] = statistics.median(ns[b.impl])
    _rows(sec, label, recs, py_ns, cas_err_py, default, s)
    for ccn, ir_r in data.get("range_ir_per_step", {}).items():
        base = recs.get(("ours", ccn, "double"), {}).get("ir_per_step")
        ratio = f", {ir_r / base:.2f} x bf_step" if base else ""
        gated = default and ccn == "gcc"
        sec.add(f"{label}: bf_step_range (echo sounder), {ccn} double",
                f"{_fmt_int(ir_r)} instr{ratio}: Kalman prediction of xi and P every period, "
                "the echo's placement and update at each ping",
                f"<= {TARGET_IR_RANGE:g} instr" if gated else "",
                verdict(ir_r <= TARGET_IR_RANGE) if gated else "")
    return sec


def _rows(sec: Section, label: str, recs: dict[tuple[str, str, str], dict[str, Any]],
          py_ns: float, cas_err_py: float, default: bool, s: Settings) -> None:
    """Table rows: verification, per build instructions and time, ratios, sizes."""
    cas_ok = cas_err_py <= VERIFY_TOL
    ours_err = {k[1]: r["max_abs_diff_vs_reference"] for k, r in recs.items()
                if k[0] == "ours" and k[2] == "double"}
    cas_err = {k[1]: r["max_abs_diff_vs_reference"] for k, r in recs.items()
               if k[0] == "casadi" and k[2] == "double"}
    ours_txt = ", ".join(f"{cc} {e:.1e}" for cc, e in ours_err.items())
    sec.add(f"{label}: bf_step (double) vs Python reference, max abs diff of (u, q) over "
            f"{s.verify_steps} steps with faults", ours_txt, "<= 1e-12",
            verdict(all(e <= 1e-12 for e in ours_err.values())))
    cas_txt = f"Function {cas_err_py:.1e}" + "".join(f", {cc} C {e:.1e}"
                                                     for cc, e in cas_err.items())
    sec.add(f"{label}: CasADi step (double) vs Python reference, max abs diff of (u, q) over "
            f"{s.verify_py_steps} (Function) / {s.verify_steps} (C) steps with faults", cas_txt,
            f"<= {VERIFY_TOL:g}",
            verdict(cas_ok and all(e <= VERIFY_TOL for e in cas_err.values())))
    combos = list(dict.fromkeys((k[1], k[2]) for k in recs))
    for cc, real in combos:
        for impl in ("ours", "casadi"):
            r = recs.get((impl, cc, real))
            if r is None:
                continue
            who = "bf_step" if impl == "ours" else "CasADi step"
            target, status = "", ""
            parts = []
            if "ir_per_step" in r:
                parts.append(f"{_fmt_int(r['ir_per_step'])} instr")
                if impl == "ours" and real == "double" and cc == "gcc" and default:
                    target = f"<= {TARGET_IR:g} instr"
                    status = verdict(r["ir_per_step"] <= TARGET_IR)
                elif impl == "ours" and real == "double" and cc == "gcc" and label == "N=2":
                    target = f"<= {TARGET_IR_N2:,.0f} instr"
                    status = verdict(r["ir_per_step"] <= TARGET_IR_N2)
            parts.append(_fmt_ns(r["ns_per_step"]))
            what = "instructions, time" if "ir_per_step" in r else "time"
            sec.add(f"{label}: {who} ({cc} -O2 {real}): {what} per step (median "
                    f"of {len(r['ns_reps'])})", " / ".join(parts), target, status)
            split = r.get("ir_split_per_step") or {}
            if impl == "ours" and real == "double" and cc == "gcc" and split:
                libm = sum(v for k, v in split.items() if k.startswith("libm:"))
                own = ", ".join(f"{k} {v:,.0f}" for k, v in split.items()
                                if not k.startswith("libm:") and v >= 1)
                sec.add(f"{label}: where bf_step's instructions go ({cc} double, self cost "
                        "per step)", f"{own}, libm {libm:,.0f}")
        o = recs.get(("ours", cc, real))
        c = recs.get(("casadi", cc, real))
        if o is None:
            continue
        if c is None:
            if cc == "gcc" or not cas_ok:  # elsewhere left out on purpose (see the notes)
                sec.skip(f"{label}: ratio ours/CasADi step ({cc} -O2 {real})",
                         "no verified CasADi build: not timed", "time <= 1")
            continue
        t_ratio = o["ns_per_step"] / c["ns_per_step"]
        ir_txt = ""
        if "ir_per_step" in o and "ir_per_step" in c:
            ir_txt = f"; instructions {o['ir_per_step'] / c['ir_per_step']:.2f}"
        sec.add(f"{label}: ratio ours/CasADi step ({cc} -O2 {real})",
                f"time {t_ratio:.2f}{ir_txt}", "time <= 1", timing_verdict(t_ratio <= 1.0))
    sec.add(f"{label}: Python ReferenceController.step, time per step", _fmt_ns(py_ns))
    for cc in dict.fromkeys(k[1] for k in recs):
        ours = recs.get(("ours", cc, "double"))
        if ours is None:
            continue
        ratio = py_ns / ours["ns_per_step"]
        # information only: the reference is plain scalar Python, so the ratio measures
        # the interpreter, not the controller (the earlier 1000x target is withdrawn)
        sec.add(f"{label}: speed-up of bf_step ({cc} -O2 double) over the Python reference",
                f"{ratio:,.0f}x")
    for impl in ("ours", "casadi"):
        cells = []
        for real in REALS:
            r = recs.get((impl, "gcc", real))
            if r is None:
                continue
            ob = r["object"]
            cells.append(f"{real}: {r['state_bytes']} B, {r['const_bytes']:,} B, "
                         f"{ob['text']:,}/{ob['data']}/{ob['bss']} B")
        if not cells:
            continue
        who = "sizeof(bf_controller)" if impl == "ours" else "CasADi state x2 + work arrays"
        sec.add(f"{label}: {'bf_controller' if impl == 'ours' else 'CasADi step'} (gcc -O2) "
                f"sizes: {who}, static const arrays (nm -S), object text/data/bss (size)",
                "; ".join(cells))
    tab = {real: sum(v for k, v in r["const_arrays"].items() if k.startswith("bf_tab"))
           for (impl, cc, real), r in recs.items() if impl == "ours" and cc == "gcc"}
    if tab:
        big = label == "N=2" and "float" in tab
        sec.add(f"{label}: regulator table, static const bf_tab* arrays (gcc)",
                ", ".join(f"{real} {b:,} B" for real, b in tab.items()),
                f"<= {TARGET_TABLE_BYTES_N2:,} B (float)" if big else "",
                verdict(tab["float"] <= TARGET_TABLE_BYTES_N2) if big else "")
