"""The C simulation core: compiled from ``csrc/*.c`` on first use, cached, loaded with ctypes."""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ...codegen.render import render_observer_header
from ..controller.observer import fp_jac_source
from .layout import LOG_COLUMNS, M_FIELDS, SIM_ABI, P, layout_header
from .metrics import finish_metrics
from .runspec import RunSpec
from .scenario import SimulationError

#: The hand-written C of the core, compiled together (package data, ``csrc/``).
CORE_SOURCES = ("sim_core.c", "plants.c", "baselines.c", "sensors.c")
CORE_HEADERS = ("sim_common.h", "plants.h", "baselines.h", "sensors.h")

#: Flags of every core build: strict warnings, as errors; no fused multiply-adds
#: (``-ffp-contract=off``), so that the C back end rounds as the Python one does on any
#: compiler and target (tests compare the two bit for bit).
CFLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-shared",
          "-fPIC")


def core_files() -> dict[str, str]:
    """The C files of the core (name -> text): ``csrc/`` and the generated ``sim_layout.h``."""
    src = resources.files("bottomfollow.designer.sim") / "csrc"
    files = {name: (src / name).read_text(encoding="utf-8")
             for name in CORE_SOURCES + CORE_HEADERS}
    files["sim_layout.h"] = layout_header()
    files["sim_model.h"] = render_observer_header(fp_jac_source())
    return files


def core_source() -> str:
    """All of the core's C text, in a fixed order (its identity for caches and workers)."""
    files = core_files()
    return "".join(f"/* {name} */\n{files[name]}" for name in sorted(files))


def cache_dir() -> Path:
    """Where compiled cores are cached: ``$BOTTOMFOLLOW_CACHE``, else the user cache folder
    of ``platformdirs`` (``~/.cache/bottomfollow/sim`` on Linux), else the temp dir."""
    env = os.environ.get("BOTTOMFOLLOW_CACHE")
    if env:
        return Path(env)
    import platformdirs  # only when the cache is looked for (not at import)

    p = Path(platformdirs.user_cache_dir("bottomfollow")) / "sim"
    try:
        p.mkdir(parents=True, exist_ok=True)
        if os.access(p, os.W_OK):
            return p
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / f"bottomfollow-sim-{os.getuid()}"


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise SimulationError("no C compiler found (set CC, or use --backend python)")
    return cc


def build_core(regulator_files: dict[str, str] | None = None) -> Path:
    """Compile (or reuse from the cache) the core, optionally with ``bf_controller.c/.h``.

    The cache key is the SHA-256 of the core's C files, the controller sources
    and the flags; the library is written under a temporary name and renamed
    into place, so concurrent builds are safe.
    """
    files = core_files()
    defs = ["-DBF_HAVE_REGULATOR=1"] if regulator_files is not None else []
    key = hashlib.sha256()
    for name, text in sorted({**files, **(regulator_files or {})}.items()):
        key.update(name.encode())
        key.update(text.encode())
    key.update(" ".join(CFLAGS + tuple(defs)).encode())
    key.update(sys.platform.encode())
    digest = key.hexdigest()[:20]
    out_dir = cache_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / f"bf_sim_{digest}.so"
    if lib.exists():
        return lib
    cc = _compiler()
    with tempfile.TemporaryDirectory(prefix="bf_sim_build_", dir=out_dir) as tmp:
        t = Path(tmp)
        sources = []
        for name, text in {**files, **(regulator_files or {})}.items():
            (t / name).write_text(text, encoding="utf-8")
            if name.endswith(".c"):
                sources.append(str(t / name))
        tmp_lib = t / "lib.so"
        cmd = [cc, *CFLAGS, *defs, "-I", str(t), "-o", str(tmp_lib), *sources, "-lm"]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise SimulationError(f"C compiler failed to run: {exc}") from None
        if res.returncode != 0:
            msg = (res.stderr or res.stdout).strip().splitlines()
            raise SimulationError("compiling the simulation core failed: "
                                  + (" | ".join(msg[:5]) if msg else "unknown error"))
        os.replace(tmp_lib, lib)
    return lib


_LIBS: dict[str, Any] = {}


def _load(lib_path: str | Path) -> Any:
    key = str(lib_path)
    if key not in _LIBS:
        lib = ctypes.CDLL(key)
        dp = ctypes.POINTER(ctypes.c_double)
        lib.sim_run.argtypes = [dp, dp, dp, ctypes.c_long, dp, dp, dp, dp, dp, dp, dp,
                                ctypes.c_long]
        lib.sim_run.restype = ctypes.c_int
        lib.sim_abi_version.restype = ctypes.c_int
        lib.sim_has_regulator.restype = ctypes.c_int
        if lib.sim_abi_version() != SIM_ABI:
            raise SimulationError(f"{key}: stale simulation core (ABI mismatch)")
        _LIBS[key] = lib
    return _LIBS[key]


def _ptr(a: np.ndarray) -> Any:
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def sixdof_rhs_c(lib_path: str | Path, sp: np.ndarray, s: np.ndarray, u_ref: float,
                 q_ref: float, d: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """The C core's 6-DOF right-hand side (``sim_sixdof_rhs``), for tests against
    :func:`designer.sixdof.rhs`; ``sp`` from :func:`designer.sixdof.pack`."""
    lib = _load(lib_path)
    fn = lib.sim_sixdof_rhs
    dp = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [dp, dp, ctypes.c_double, ctypes.c_double, dp, dp]
    fn.restype = None
    arrs = [np.ascontiguousarray(a, dtype=float) for a in (sp, s, d)]
    out = np.zeros(15)
    fn(_ptr(arrs[0]), _ptr(arrs[1]), ctypes.c_double(u_ref), ctypes.c_double(q_ref),
       _ptr(arrs[2]), _ptr(out))
    return out


def sounder_cast_c(lib_path: str | Path, spec: RunSpec, x: float, z: float,
                   theta: float) -> float:
    """The C core's echo-sounder ray caster (``sim_sounder_cast``) on ``spec``'s seabed
    and sensor, for tests against :func:`designer.sim.sensors.cast` (``inf``: no return)."""
    lib = _load(lib_path)
    fn = lib.sim_sounder_cast
    dp = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [dp, dp, ctypes.c_long, ctypes.c_double, ctypes.c_double, ctypes.c_double]
    fn.restype = ctypes.c_double
    Pv = np.ascontiguousarray(spec.P, dtype=float)
    sb = np.ascontiguousarray(spec.seabed, dtype=float)
    return float(fn(_ptr(Pv), _ptr(sb), ctypes.c_long(sb.shape[0]), ctypes.c_double(x),
                    ctypes.c_double(z), ctypes.c_double(theta)))


def run_c(spec: RunSpec, lib_path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Run ``spec`` in the compiled core; returns the accumulators and the log."""
    lib = _load(lib_path)
    Pv = spec.P
    n_ctrl = int(Pv[P["n_ctrl"]])
    log_every = int(Pv[P["log_every"]])
    rows = (n_ctrl + log_every - 1) // log_every if log_every > 0 else 0
    log = np.zeros((max(rows, 1), len(LOG_COLUMNS)))
    Mv = np.zeros(len(M_FIELDS))
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (Pv, spec.dist, spec.seabed, spec.noise_depth, spec.alt_add, spec.ctrl_params,
               spec.ping, spec.pitch_add)]
    if spec.ctrl_params.size == 0:
        arrays[5] = np.zeros(1)
    n_pings = (n_ctrl + int(Pv[P["n_alt"]]) - 1) // int(Pv[P["n_alt"]])
    if arrays[6].shape != (n_pings, 4) or (Pv[P["sn_ahrs"]] != 0.0
                                           and arrays[7].shape[0] < n_ctrl):
        raise SimulationError("run spec: sensor arrays do not match the run")
    got = lib.sim_run(_ptr(arrays[0]), _ptr(arrays[1]), _ptr(arrays[2]),
                      ctypes.c_long(arrays[2].shape[0]), _ptr(arrays[3]), _ptr(arrays[4]),
                      _ptr(arrays[5]), _ptr(arrays[6]), _ptr(arrays[7]), _ptr(Mv),
                      _ptr(log), ctypes.c_long(rows))
    if got < 0:
        raise SimulationError(f"simulation core cannot run controller {spec.controller!r}")
    return Mv, log[:got]



def _mc_worker(task: tuple[Any, ...]) -> list[tuple[int, dict[str, Any]]]:
    lib_path, items, tol = task
    out = []
    for index, spec in items:
        Mv, _ = run_c(spec, lib_path)
        out.append((index, finish_metrics(Mv, spec, tol)))
    return out
