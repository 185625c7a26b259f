"""Generated C controller: determinism, compilation, hostile inputs, C vs Python.

The Python reference :class:`designer.reference.ReferenceController` and the
generated ``bf_controller.c`` run the same operations in the same order, so
the double build is compared with a tight tolerance. Everywhere below the
metric is ``|c - p| <= tol * max(1, |p|)`` element-wise: relative for large
values (depths), absolute below 1 (``u_ref``, ``q_ref`` are O(1) and cross
zero, where a pure relative error means nothing).

Tolerances and measurements (gcc 12 / clang 14, x86-64, glibc):

* double: ``1e-12``. Measured ``0.0`` everywhere, open and closed loop: the
  results are bitwise identical (same libm, left-to-right sums on both sides,
  no FMA contraction on x86-64). The tolerance leaves room for another libm
  or an FMA target.
* float (``-DBF_REAL_FLOAT``) against the double reference fed the same
  float-rounded inputs: ``1e-4``. Float epsilon is 6e-8; ``q_ref`` sees the
  rounding of the estimates through the gains (``K = [22.4, 87.3, -55.2]``),
  the Newton/observer updates add a few roundings per step, the table
  interpolation (barycentric sums over 14-40 nodes, ``atan2``, ``fmod``) a
  few 1e-7 relative, and the slow seabed-observer poles (-0.009 1/s)
  integrate their own rounding. Depths are held relative to a reference
  depth ``z_ref`` that follows the vehicle, so none of this grows with the
  depth (with absolute depths, one ulp of ``eta_z`` at 50 m alone gave 8e-5 in
  ``q_ref``). Measured, 10,000-step random sequence: commands 5.8e-6, states
  4.9e-5; closed loops, one step from the float controller's own state:
  3.2e-5 (Portsmouth), 6.6e-5 (sinusoid), 1.6e-6 (N = 2).
* Closed loops. Double C and Python, each in its own loop: 0.0. The float C
  loop is compared with the double loop directly only over a horizon where
  that is meaningful: on the paper's sinusoid the loop rides the pitch
  envelope and ``q_max`` and, at about +/-50 deg pitch, amplifies any
  perturbation transiently (e-folding ~0.5 s; measured growth 1.5e-4 ->
  2.5e-2 m in 2.5 s, decaying afterwards), so a float-sized difference
  becomes a 7e-2 m / 0.85 rad/s difference after 85 s although every single
  step agrees to 1e-4. Hence float is checked (i) step by step from its own
  state over the whole horizon, (ii) directly over the first 5 s (measured
  <= 3e-6) and (iii) by the trajectories (depth, heave, pitch) within 1e-3
  over 40 s on the sinusoid (measured 5e-5) and 100 s on Portsmouth
  (measured 1.8e-4 m, whole horizon).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

import c_harness as ch
from bottomfollow.codegen.render import OUTPUTS, build_id, render_params
from bottomfollow.designer import regulator
from bottomfollow.designer.controller.emit import render_controller, write_controller
from bottomfollow.designer.controller.flags import FLAGS
from bottomfollow.designer.controller.observer import fp_jac
from bottomfollow.designer.controller.params import canonical_json, controller_params, params_digest
from bottomfollow.designer.controller.reference import ReferenceController, ReferenceTable
from bottomfollow.designer.design import Design
from bottomfollow.designer.seabed import monterey_flank_transect, portsmouth_transect

ROOT = Path(__file__).resolve().parents[1]
CSRC = Path(__file__).resolve().parent / "csrc"
TOL_DOUBLE = 1e-12
TOL_FLOAT = 1e-4
REALS = ("double", "float")
#: Bits that depend only on the inputs (equal in float and double).
INPUT_BITS = FLAGS["ALT_STALE"] | FLAGS["ALT_INVALID"] | FLAGS["DEPTH_INVALID"] | FLAGS[
    "ALT_OUTAGE"]


# ------------------------------------------------------------------ fixtures


# The designs are the session's (tests/conftest.py); ``n2`` (N = 2, LQR gains,
# CHEBYSHEV tensor table, about 15 s) is used only by tests marked ``slow``.


@pytest.fixture(scope="module")
def paper(default_design: Design) -> Design:
    """The paper's design: N = 1, T_x = 100, Table 2 gains, ORBIT table."""
    return default_design


@pytest.fixture(scope="module")
def sinus(sinusoid_design: Design) -> Design:
    """``examples/paper_sinusoid.toml``: N = 1, T_x = 2 pi / 0.2 (design notes, item 3)."""
    return sinusoid_design


#: The designs the structural tests run on; N = 2 is slow to design.
DESIGNS = ["paper", pytest.param("n2", marks=pytest.mark.slow)]


class Builds:
    """Render once per design, compile once per (design, compiler, real)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.src: dict[str, Path] = {}
        self.libs: dict[tuple[str, str, str], Path] = {}
        self.params: dict[str, dict[str, Any]] = {}

    def sources(self, design: Design) -> Path:
        key = design.cfg.name
        if key not in self.src:
            self.params[key] = controller_params(design)
            self.src[key] = ch.write_sources(render_params(self.params[key]),
                                             self.root / key / "src")
        return self.src[key]

    def controller(self, design: Design, real: str, cc: str = "gcc") -> ch.CController:
        src = self.sources(design)
        key = (design.cfg.name, cc, real)
        if key not in self.libs:
            path = ch.compiler(cc)
            if path is None:
                pytest.skip(f"{cc} not installed (CI installs it: apt-get install -y {cc})")
            self.libs[key] = ch.build_shared(src, path, self.root / design.cfg.name / "lib", real)
        return ch.CController(self.libs[key], real, self.params[design.cfg.name])


@pytest.fixture(scope="module")
def builds(tmp_path_factory: pytest.TempPathFactory) -> Builds:
    return Builds(tmp_path_factory.mktemp("bf_c"))


def _to_f32(v: float) -> float:
    with np.errstate(over="ignore"):
        return float(np.float32(v))


def _cast(real: str) -> Callable[[float], float]:
    """How a ``bf_real`` argument rounds the value (ctypes does the same)."""
    return _to_f32 if real == "float" else float


def _rel(c: np.ndarray, p: np.ndarray) -> float:
    """``max |c - p| / max(1, |p|)`` (0 for empty input)."""
    c = np.asarray(c, dtype=float)
    p = np.asarray(p, dtype=float)
    if c.size == 0:
        return 0.0
    return float(np.max(np.abs(c - p) / np.maximum(1.0, np.abs(p))))


# --------------------------------------------------------------- rendering


def test_render_is_deterministic_and_has_preamble(paper: Design, tmp_path: Path) -> None:
    a = render_controller(paper)
    b = render_controller(paper)
    assert list(a) == ["bf_controller.h", "bf_controller.c", "CMakeLists.txt"]
    assert a == b
    assert {k: v.encode() for k, v in a.items()} == {k: v.encode() for k, v in b.items()}
    digest = params_digest(controller_params(paper))
    for name, text in a.items():
        head = "\n".join(text.splitlines()[:8])
        assert "generated by bottomfollow, do not edit" in head
        assert OUTPUTS[name] in head
        assert digest in head
        assert '"paper_real"' in head and "N = 1" in head and "method orbit" in head
        assert not re.search(r"\b20\d\d-\d\d-\d\d\b|\d\d:\d\d:\d\d", text), "timestamp"
        assert text.endswith("\n")
    assert a["CMakeLists.txt"].startswith("# ")
    written = write_controller(paper, tmp_path / "out")
    assert [p.name for p in written] == list(a)
    for p in written:
        assert p.read_text(encoding="utf-8") == a[p.name]
    assert sorted(x.name for x in (tmp_path / "out").iterdir()) == sorted(a)


@pytest.mark.parametrize("which", DESIGNS)
def test_generated_c_follows_the_rules(which: str, request: pytest.FixtureRequest) -> None:
    design: Design = request.getfixturevalue(which)
    files = render_controller(design)
    h, c = files["bf_controller.h"], files["bf_controller.c"]
    for text in (h, c):
        incs = set(re.findall(r"#include\s+([<\"][^>\"]+[>\"])", text))
        assert incs <= {"<math.h>", "<stdint.h>", "<stddef.h>", '"bf_controller.h"'}
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        for bad in ("malloc", "calloc", "free(", "printf", "stdio", "FILE", "time("):
            assert bad not in code
    # file-scope statics are const tables or functions: no mutable globals
    for line in c.splitlines():
        if line.startswith("static "):
            assert " const " in line or re.match(r"static \w+ \*?bf_\w+\(", line), line
    assert "typedef double bf_real;" in h and "typedef float bf_real;" in h
    assert "typedef struct bf_controller {" in h and "} bf_controller;" in h
    assert re.search(r"#define BF_DT BF_R\(0\.01\)", h)
    assert "void bf_init(bf_controller *c, bf_real depth, bf_real altitude);" in h
    assert re.search(r"int bf_step\(bf_controller \*c, bf_real depth, bf_real altitude,\s+"
                     r"int altitude_fresh, bf_real \*u_ref, bf_real \*q_ref\);", h)
    assert f"#define BF_N_HARMONICS {design.cfg.exo.N}" in h
    for name, bit in FLAGS.items():
        assert re.search(rf"#define BF_FLAG_{name} 0x{bit:04X}u\b", h)
    # every floating literal is wrapped in BF_R() (float builds need it)
    for text in (h, c):
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        code = re.sub(r"\"[^\"]*\"", "", code)
        code = re.sub(r"BF_R\([^()]*\)", "", code)
        bare = re.findall(r"\b\d+\.\d*(?:[eE][-+]?\d+)?|\b\d+[eE][-+]?\d+", code)
        assert not bare, bare[:5]


def test_params_digest_hashes_the_numbers_and_build_id_everything(paper: Design) -> None:
    """BF_PARAMS_SHA256 is the same for the same numbers (name, version, docs aside) and
    changes with any number; BF_BUILD_ID changes with the name and the docs too."""
    p = controller_params(paper)
    renamed = {**p, "name": "other", "version": "9.9.9",
               "flag_docs": {k: "changed" for k in p["flag_docs"]}}
    assert params_digest(renamed) == params_digest(p)
    assert build_id(renamed) != build_id(p)
    assert build_id({**p, "flag_docs": renamed["flag_docs"]}) != build_id(p)
    nudged = {**p, "h_d": math.nextafter(p["h_d"], math.inf)}
    assert params_digest(nudged) != params_digest(p)
    table = {**p, "table": {**p["table"], "n_s": p["table"]["n_s"] + 1}}
    assert params_digest(table) != params_digest(p)
    h = render_params(p)["bf_controller.h"]
    assert f'#define BF_PARAMS_SHA256 "{params_digest(p)}"' in h
    assert f'#define BF_BUILD_ID "{build_id(p)}"' in h


def test_params_are_plain_data_and_observer_matrices_are_backward_euler(paper: Design) -> None:
    p = controller_params(paper)
    assert json.loads(canonical_json(p)) == p
    assert params_digest(p) == params_digest(controller_params(paper))
    n = p["n_xi"]
    dt = p["dt"]
    S, F = paper.model.S, paper.model.F
    l2 = np.array(p["l2"])
    M2, m2, dtM2S = np.array(p["M2"]), np.array(p["m2"]), np.array(p["dtM2S"])
    E = np.eye(n) - dt * S - dt * np.outer(l2, F)
    assert np.allclose(E @ M2, np.eye(n), atol=1e-14)
    assert np.allclose(m2, -dt * M2 @ l2, atol=1e-16)
    assert np.array_equal(np.array(p["l1"]), paper.gains.L1[:, 0])
    rng = np.random.default_rng(5)
    for _ in range(20):
        eta2 = rng.normal(0, 10, n) + np.array([40.0] + [0.0] * (n - 1))
        z_s = 40 + rng.normal()
        new = eta2 + dtM2S @ eta2 + m2 * (z_s - F @ eta2)  # the form the C uses
        assert np.allclose(new, M2 @ eta2 + m2 * z_s, rtol=1e-13, atol=1e-12)
        # backward Euler of (11b): eta2+ = eta2 + dt (S eta2+ - l2 (z_s - F eta2+))
        assert np.allclose(new, eta2 + dt * (S @ new - l2 * (z_s - F @ new)), atol=1e-12)


def test_fp_and_jacobian_match_casadi(paper: Design) -> None:
    p = controller_params(paper)
    X = ca.SX.sym("x", 3)
    Q = ca.SX.sym("q")
    jac = ca.Function("jac_fp_x", [X, Q], [ca.jacobian(paper.model.f_p(X, Q), X)])
    rng = np.random.default_rng(11)
    for _ in range(300):
        x = np.array([rng.uniform(-50, 50), rng.uniform(-3, 3), rng.uniform(-1.39, 1.39)])
        q = float(rng.uniform(-0.6, 0.6))
        f_ref = np.array(paper.model.f_p(x, q)).ravel()
        J_ref = np.array(jac(x, q))
        f, jac_flat = fp_jac(x, q, p["fp_p"])
        assert _rel(np.array(f), f_ref) <= 1e-12
        assert _rel(np.array(jac_flat).reshape(3, 3), J_ref) <= 1e-12


# ------------------------------------------------------------- compilation


@pytest.mark.parametrize("which", DESIGNS)
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_compiles_warning_free_and_links_only_libm(cc: str, which: str, tmp_path: Path,
                                                   request: pytest.FixtureRequest) -> None:
    """``-std=c99 -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wdouble-promotion
    -Werror``, double and float, -O0/-O2/-Os; ``nm``: only ``T/t/R/r/U`` symbols,
    the undefined ones libm, the exported ones the API."""
    path = ch.compiler(cc)
    if path is None:
        pytest.skip(f"{cc} not installed (CI installs it: apt-get install -y {cc})")
    api = {"bf_init", "bf_step", "bf_init_range", "bf_step_range", "bf_get_state",
           "bf_seabed_estimate", "bf_version"}
    design: Design = request.getfixturevalue(which)
    src = ch.write_sources(render_controller(design), tmp_path / design.cfg.name)
    for real in REALS:
        for opt in ("-O0", "-O2", "-Os"):
            obj = ch.compile_object(src, path, tmp_path / f"{design.cfg.name}{real}{opt}.o",
                                    real, opt)
            syms = ch.nm_symbols(obj)
            types = {t for t, _ in syms}
            assert types <= {"T", "t", "R", "r", "U", "N", "n"}, (real, opt, syms)
            assert not types & {"D", "d", "B", "b", "C", "G", "g", "S", "s"}
            undefined = {n for t, n in syms if t == "U"}
            assert undefined <= ch.LIBM, undefined - ch.LIBM
            if real == "float":
                assert all(u.endswith("f") for u in undefined), undefined
            assert {n for t, n in syms if t == "T"} == api


def test_ubsan_hostile_program(paper: Design, tmp_path: Path) -> None:
    """A C program feeding NaN/Inf/huge/denormal inputs, built with UBSan (no recover)."""
    src = ch.write_sources(render_controller(paper), tmp_path)
    prog = tmp_path / "hostile.c"
    prog.write_bytes((CSRC / "hostile.c").read_bytes())
    for cc in ("gcc", "clang"):
        path = ch.compiler(cc)
        if path is None:
            continue
        for real in REALS:
            exe = tmp_path / f"hostile_{cc}_{real}"
            defs = ["-DBF_REAL_FLOAT"] if real == "float" else []
            subprocess.run(
                [path, *ch.STRICT_FLAGS, "-O1", "-g", *defs,
                 "-fsanitize=undefined,float-divide-by-zero,float-cast-overflow",
                 "-fno-sanitize-recover=all", "-I", str(src), str(src / "bf_controller.c"),
                 str(prog), "-o", str(exe), "-lm"], check=True)
            run = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
            assert run.returncode == 0 and "runtime error" not in run.stderr, run.stderr


def test_cmake_add_subdirectory(paper: Design, tmp_path: Path) -> None:
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("cmake not installed")
    write_controller(paper, tmp_path / "bf")
    shutil.copy(CSRC / "cmake_main.c", tmp_path / "main.c")
    (tmp_path / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.10)\nproject(parent C)\n"
        "add_subdirectory(bf)\nadd_executable(app main.c)\n"
        "target_link_libraries(app PRIVATE bf_controller)\n", encoding="utf-8")
    build = tmp_path / "build"
    flags = " ".join(ch.STRICT_FLAGS[1:])
    subprocess.run([cmake, "-S", str(tmp_path), "-B", str(build), f"-DCMAKE_C_FLAGS={flags}",
                    "-DBF_REAL_FLOAT=ON"], check=True, capture_output=True)
    subprocess.run([cmake, "--build", str(build)], check=True, capture_output=True)
    assert list(build.rglob("libbf_controller.a"))
    assert subprocess.run([str(build / "app")], check=False).returncode == 0


# ---------------------------------------------------------- hostile inputs

HOSTILE = [math.nan, math.inf, -math.inf, 1e30, -1e30, 1e300, 5e-324, 1e-310, -1e-310, 0.0,
           -0.0, -5.0, 30.0, 5.0, 1e4, 1.0001e4, 100.0, 100.0001, 3.4e38, 1e-40]


@pytest.mark.parametrize("real", REALS)
def test_hostile_inputs_give_finite_limited_outputs(real: str, paper: Design,
                                                    builds: Builds) -> None:
    c = builds.controller(paper, real)
    r = ReferenceController(controller_params(paper))
    cast = _cast(real)
    p = controller_params(paper)
    u_max = cast(p["u_max"])
    q_max = cast(p["q_max"])
    worst = 0.0
    hostile_steps = [(d, a, f) for d in HOSTILE for a in HOSTILE for f in (True, False)]
    runs = [((d0, a0), [(30.0, 18.0, True), (d0, a0, True), (a0, d0, False)])
            for d0 in HOSTILE for a0 in HOSTILE]  # every init, then a few steps
    runs.append(((30.0, 18.0), hostile_steps))     # every step combination
    for (d0, a0), steps in runs:
        c.init(d0, a0)
        r.init(cast(d0), cast(a0))
        assert np.all(np.isfinite(c.state()))
        for args in steps:
            uc, qc, fc = c.step(*args)
            up, qp, fp = r.step(cast(args[0]), cast(args[1]), args[2])
            for v, lim in ((uc, u_max), (qc, q_max), (up, u_max), (qp, q_max)):
                assert math.isfinite(v) and -lim <= v <= lim, (args, v)
            assert np.all(np.isfinite(c.state()))
            if real == "double":
                assert fc == fp
                worst = max(worst, _rel(np.array([uc, qc]), np.array([up, qp])),
                            _rel(c.state(), r.state))
            else:
                assert fc & INPUT_BITS == fp & INPUT_BITS
    if real == "double":
        assert worst <= TOL_DOUBLE, worst
    # NULL arguments
    assert c.lib.bf_step(None, 1.0, 1.0, 1, None, None) == FLAGS["BAD_ARGUMENT"]
    c.lib.bf_step(c.ptr, 1.0, 1.0, 1, None, None)
    c.lib.bf_init(None, 1.0, 1.0)


def test_flags_and_reinit(paper: Design, builds: Builds) -> None:
    c = builds.controller(paper, "double")
    r = ReferenceController(controller_params(paper))
    for ctl in (c, r):
        ctl.init(30.0, 18.0)
    assert c.version().startswith("bottomfollow ") and params_digest(
        controller_params(paper))[:16] in c.version()
    _, _, f = c.step(30.0, 18.0, 1)
    assert f & (INPUT_BITS | FLAGS["REINIT"]) == 0
    assert c.step(math.nan, 18.0, 1)[2] & FLAGS["DEPTH_INVALID"]
    assert c.step(30.0, math.nan, 1)[2] & FLAGS["ALT_INVALID"]
    assert c.step(30.0, 101.0, 1)[2] & FLAGS["ALT_INVALID"]
    assert c.step(30.0, 18.0, 0)[2] & FLAGS["ALT_STALE"]
    assert not c.step(30.0, 18.0, 1)[2] & FLAGS["ALT_STALE"]
    for _ in range(500):
        assert not c.step(30.0, 18.0, 0)[2] & FLAGS["ALT_OUTAGE"]
    assert c.step(30.0, 18.0, 0)[2] & FLAGS["ALT_OUTAGE"]  # 501 periods > 5.0 s
    assert not c.step(30.0, 18.0, 1)[2] & FLAGS["ALT_OUTAGE"]
    # re-initialisation after a corrupted state, identical in C and Python
    for ctl in (c, r):
        ctl.init(30.0, 18.0)
    for k in range(50):
        a, b = c.step(30.0 + 0.01 * k, 18.0, k % 10 == 0), r.step(30.0 + 0.01 * k, 18.0,
                                                                 k % 10 == 0)
        assert a == b
    c.poke(1, math.nan)
    r.eta1[1] = math.nan
    a, b = c.step(30.5, 18.0, 1), r.step(30.5, 18.0, 1)
    assert a == b and a[2] & FLAGS["REINIT"]
    assert np.array_equal(c.state(), r.state)
    assert c.state()[0] == 30.5 + paper.cfg.mission.h_d
    # init without a valid altitude: seabed assumed h_d below, outage reported
    c.init(30.0, math.nan)
    assert c.state()[3] == 30.0 + paper.cfg.mission.h_d
    assert c.step(30.0, math.nan, 0)[2] & FLAGS["ALT_OUTAGE"]


# --------------------------------------------------------- C vs Python


def measurement_sequence(n: int, seed: int, jump: float = 15.0
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded depth/altitude/fresh sequence with dropouts, stale samples, bad values.

    Depth: 30 m +/- 8 m slow swing, a random walk, noise, a ``jump`` (m) up
    and 3 s later down again;
    1 % NaN, 0.3 % 2e4 m, a few +/-Inf. Altitude: seabed 48 m +/- 12 m minus
    depth plus noise, fresh every 10th step (100 ms altimeter), 5 % NaN, 2 %
    150 m (> altitude_max), 1 % negative, 2 % outliers of +/-10 m (the
    innovation gate), an 8 s outage.
    """
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    t = 0.01 * k
    depth = (30.0 + 8.0 * np.sin(2 * np.pi * t / 150.0) + np.cumsum(rng.normal(0, 0.01, n))
             + rng.normal(0, 0.05, n))
    depth[n // 3: n // 3 + 300] += jump
    seabed = 48.0 + 12.0 * np.sin(2 * np.pi * t / 200.0 + 1.0) + 3.0 * np.sin(2 * np.pi * t / 37)
    alt = seabed - depth + rng.normal(0, 0.1, n)
    fresh = k % 10 == 0
    u = rng.random(n)
    depth[u < 0.01] = np.nan
    depth[(u > 0.01) & (u < 0.013)] = 2e4
    depth[(u > 0.013) & (u < 0.0135)] = np.inf
    depth[(u > 0.0135) & (u < 0.014)] = -np.inf
    u2 = rng.random(n)
    alt[u2 < 0.05] = np.nan
    alt[(u2 > 0.05) & (u2 < 0.07)] = 150.0
    alt[(u2 > 0.07) & (u2 < 0.08)] = -1.0
    outlier = (u2 > 0.08) & (u2 < 0.1)
    alt[outlier] += np.where(rng.random(int(outlier.sum())) < 0.5, -10.0, 10.0)
    fresh[n // 2: n // 2 + 800] = False
    return depth, alt, fresh


def _run_sequence(ctl: Any, seq: tuple[np.ndarray, ...], cast: Callable[[float], float]
                  ) -> tuple[np.ndarray, np.ndarray]:
    depth, alt, fresh = seq
    ctl.init(cast(depth[0]) if math.isfinite(depth[0]) else 30.0, cast(alt[0]))
    out = np.empty((len(depth), 3))
    states = []
    for k in range(len(depth)):
        out[k] = ctl.step(cast(depth[k]), cast(alt[k]), bool(fresh[k]))
        states.append(np.asarray(ctl.state, dtype=float) if isinstance(ctl, ReferenceController)
                      else ctl.state())
    return out, np.array(states)


def _compare_sequence(design: Design, builds: Builds, n: int, seed: int, jump: float = 15.0,
                      exclude: frozenset[str] = frozenset(),
                      compilers: tuple[str, ...] = ("gcc", "clang")) -> dict[str, float]:
    """C (each compiler, double and float) vs Python on :func:`measurement_sequence`;
    every flag but ``REINIT``, ``BAD_ARGUMENT`` and ``exclude`` must occur."""
    seq = measurement_sequence(n, seed, jump)
    params = controller_params(design)
    ref = {real: _run_sequence(ReferenceController(params), seq, _cast(real)) for real in REALS}
    seen = 0
    for real in REALS:
        seen |= int(np.bitwise_or.reduce(ref[real][0][:, 2].astype(int)))
    # MODEL_RESET is bf_step_range's (the seabed model test; tests/test_range.py)
    expected = set(FLAGS) - {"REINIT", "BAD_ARGUMENT", "OUTPUT_GUARD", "MODEL_RESET"} - exclude
    assert {n for n in expected if seen & FLAGS[n]} == expected, hex(seen)
    errs: dict[str, float] = {}
    for cc in compilers:
        if ch.compiler(cc) is None:
            continue
        for real in REALS:
            out_p, st_p = ref[real]
            out_c, st_c = _run_sequence(builds.controller(design, real, cc), seq, _cast(real))
            cmd = _rel(out_c[:, :2], out_p[:, :2])
            st = _rel(st_c, st_p)
            fc, fp = out_c[:, 2].astype(int), out_p[:, 2].astype(int)
            assert np.array_equal(fc & INPUT_BITS, fp & INPUT_BITS)
            if real == "double":
                assert np.array_equal(fc, fp)
                assert cmd <= TOL_DOUBLE and st <= TOL_DOUBLE, (cc, cmd, st)
            else:
                # Over a long open-loop sequence the float states drift from
                # the double ones by ~1e-5 (rounding integrated by the
                # observers), and K (up to 87 (rad/s) per (m/s)) amplifies
                # that in q_ref. So the float commands are checked one step
                # at a time from the C controller's own state (the rounding
                # of one step), and the trajectories by the state drift.
                assert np.mean(fc != fp) < 0.01
                cmd = _one_step_float(design, builds, cc, seq, params)
                assert cmd <= TOL_FLOAT, (cc, cmd)
                assert st <= 10 * TOL_FLOAT, (cc, st)  # states in m, measured ~1e-4
            errs[f"{cc}/{real}/cmd"] = cmd
            errs[f"{cc}/{real}/state"] = st
    return errs


def _one_step_float(design: Design, builds: Builds, cc: str, seq: tuple[np.ndarray, ...],
                    params: dict[str, Any]) -> float:
    """Max relative command difference of single float steps, Python started
    from the C controller's state before each step."""
    depth, alt, fresh = seq
    cast = _cast("float")
    c = builds.controller(design, "float", cc)
    r = ReferenceController(params)
    c.init(cast(depth[0]) if math.isfinite(depth[0]) else 30.0, cast(alt[0]))
    worst = 0.0
    for k in range(len(depth)):
        r.restore(c.snapshot())
        oc = c.step(cast(depth[k]), cast(alt[k]), bool(fresh[k]))
        op = r.step(cast(depth[k]), cast(alt[k]), bool(fresh[k]))
        for i in (0, 1):
            worst = max(worst, abs(oc[i] - op[i]) / max(1.0, abs(op[i])))
    return worst


def test_random_sequences_c_matches_python(paper: Design, builds: Builds) -> None:
    """10,000 steps (100 s) of hostile-but-plausible measurements; see module docstring."""
    errs = _compare_sequence(paper, builds, 10_000, seed=1, exclude=frozenset({"TABLE_CLAMPED"}))
    print("C vs Python, random sequence (paper):", errs)


def test_table_clamp_flag_c_and_python(paper: Design, builds: Builds) -> None:
    """An exo-state estimate far outside the table is clamped, flagged, and the
    commands stay finite, identically in C and Python."""
    params = controller_params(paper)
    for real in REALS:
        c = builds.controller(paper, real)
        r = ReferenceController(params)
        for ctl in (c, r):
            ctl.init(40.0, 5.0)
        c.poke(4, 80.0)
        snap = c.snapshot()
        r.restore(snap)
        oc, orf = c.step(40.0, 5.0, True), r.step(40.0, 5.0, True)
        assert oc[2] & FLAGS["TABLE_CLAMPED"] and orf[2] & FLAGS["TABLE_CLAMPED"]
        assert oc[2] == orf[2]
        tol = TOL_DOUBLE if real == "double" else TOL_FLOAT
        assert abs(oc[0] - orf[0]) <= tol and abs(oc[1] - orf[1]) <= tol


def _plant(design: Design) -> Callable[..., list[float]]:
    """Eqs. (1b), (1c), (2b) + ``x' = u cos th + w sin th``; ideal autopilots."""
    v = design.cfg.vehicle
    cw, cww, cq = v.Z_w / v.m_w, v.Z_ww / v.m_w, v.m_u / v.m_w

    def rhs(X: list[float], u: float, q: float) -> list[float]:
        _, _, w, th = X
        s, c = math.sin(th), math.cos(th)
        return [u * c + w * s, -u * s + w * c, cq * u * q + cw * w + cww * w * abs(w), q]

    return rhs


def closed_loop(design: Design, ctl: Any, seabed: Callable[[float], float], z0: float,
                T: float, cast: Callable[[float], float],
                snaps: list[dict[str, Any]] | None = None) -> dict[str, np.ndarray]:
    """RK4 plant at 1 ms, controller every 10 ms, altimeter every 100 ms.

    Returns the commands ``(u, q, flags)``, the measurements the controller
    saw ``(depth, altitude, fresh)`` (already cast) and the plant states
    ``[x, z, w, theta]`` at each control step. With ``snaps``, the
    controller's complete state before each step is appended to it.
    """
    rhs = _plant(design)
    h = 0.001
    n = int(round(T / 0.01))
    X = [0.0, z0, 0.0, 0.0]
    ctl.init(cast(z0), cast(seabed(0.0) - z0))
    out = np.empty((n, 3))
    meas = np.empty((n, 3))
    traj = np.empty((n, 4))
    for k in range(n):
        fresh = k % 10 == 0
        d = cast(X[1])
        a = cast(seabed(X[0]) - X[1]) if fresh else math.nan
        if snaps is not None:
            snaps.append(ctl.snapshot())
        u, q, f = ctl.step(d, a, fresh)
        out[k] = (u, q, f)
        meas[k] = (d, a, fresh)
        traj[k] = X
        for _ in range(10):
            k1 = rhs(X, u, q)
            k2 = rhs([X[i] + 0.5 * h * k1[i] for i in range(4)], u, q)
            k3 = rhs([X[i] + 0.5 * h * k2[i] for i in range(4)], u, q)
            k4 = rhs([X[i] + h * k3[i] for i in range(4)], u, q)
            X = [X[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(4)]
    return {"out": out, "meas": meas, "traj": traj}


def _one_step(params: dict[str, Any], snaps: list[dict[str, Any]], meas: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """The reference's step from each recorded state: commands and next states."""
    r = ReferenceController(params)
    out, nxt = [], []
    for snap, (d, a, f) in zip(snaps, meas, strict=True):
        r.restore(snap)
        out.append(r.step(d, a, bool(f)))
        nxt.append(r.state)
    return np.array(out), np.array(nxt)


def _closed_loop_checks(design: Design, builds: Builds, seabed: Callable[[float], float],
                        z0: float, T: float, t_traj: float) -> dict[str, float]:
    """Double: C and Python loops step by step. Float: one-step consistency over
    the whole horizon, commands over the first 5 s and trajectories over the
    first ``t_traj`` seconds (see the module docstring)."""
    params = controller_params(design)
    py = closed_loop(design, ReferenceController(params), seabed, z0, T, float)
    cd = closed_loop(design, builds.controller(design, "double"), seabed, z0, T, float)
    f32 = _to_f32
    snaps: list[dict[str, Any]] = []
    cfc = builds.controller(design, "float")
    cf = closed_loop(design, cfc, seabed, z0, T, f32, snaps)
    e_double = _rel(cd["out"][:, :2], py["out"][:, :2])
    assert e_double <= TOL_DOUBLE, e_double
    assert np.array_equal(cd["out"][:, 2], py["out"][:, 2])
    # float, step by step: the reference's step from the float controller's own state
    one_out, one_next = _one_step(params, snaps, cf["meas"])
    e_step = _rel(cf["out"][:, :2], one_out[:, :2])
    c_next = np.array([np.concatenate([[s["eta1"][0] + s["z_ref"]], s["eta1"][1:],
                                       [s["eta2"][0] + s["z_ref"]],
                                       s["eta2"][1:int(params["n_xi"])]])
                       for s in snaps[1:]])
    e_step_state = _rel(c_next, one_next[:-1])
    assert e_step <= TOL_FLOAT, e_step
    assert e_step_state <= TOL_FLOAT, e_step_state
    # float loop vs double loop: commands over the first 5 s, trajectories over t_traj
    n_traj = int(round(t_traj / 0.01))
    dtraj = np.abs(cf["traj"][:, 1:] - py["traj"][:, 1:])
    e_traj = float(np.max(dtraj[:n_traj]))
    assert e_traj <= 1e-3, e_traj
    e_short = _rel(cf["out"][:500, :2], py["out"][:500, :2])
    assert e_short <= TOL_FLOAT, e_short
    e_long = _rel(cf["out"][:, :2], py["out"][:, :2])
    e_traj_all = float(np.max(dtraj))
    alt = np.array([seabed(x) for x in py["traj"][:, 0]]) - py["traj"][:, 1]
    assert alt.min() > 0.0  # never hits the seabed
    return {"double": e_double, "float_one_step": e_step, "float_one_step_state": e_step_state,
            "float_first_5s": e_short, "float_traj_m": e_traj,
            "float_whole_loop_cmd": e_long, "float_whole_loop_traj_m": e_traj_all,
            "altitude_min": float(alt.min()),
            "altitude_err_last_10s": float(np.max(np.abs(alt[-1000:] - design.cfg.mission.h_d)))}


@pytest.mark.slow
def test_closed_loop_sinusoid(sinus: Design, builds: Builds) -> None:
    """Paper's sinusoid ``48 + 5 sin(0.2 x + pi/4)``, ``z(0) = 30``, 100 s."""

    def seabed(x: float) -> float:
        return 48.0 + 5.0 * math.sin(0.2 * x + math.pi / 4.0)

    res = _closed_loop_checks(sinus, builds, seabed, 30.0, 100.0, t_traj=40.0)
    print("closed loop, sinusoid:", res)
    # tracking error max |altitude - h_d| over the last 10 s: measured 0.083 m
    assert res["altitude_err_last_10s"] <= 0.12, res


@pytest.mark.slow
def test_closed_loop_portsmouth(paper: Design, builds: Builds) -> None:
    """Measured Portsmouth transect, start 9 m above the seabed, 100 s."""
    sb = portsmouth_transect()

    def seabed(x: float) -> float:
        return float(sb.depth_at(x))

    res = _closed_loop_checks(paper, builds, seabed, float(sb.depth_at(0.0)) - 9.0, 100.0,
                              t_traj=100.0)
    print("closed loop, Portsmouth:", res)
    # tracking error max |altitude - h_d| over the last 10 s: measured 0.046 m
    assert res["altitude_err_last_10s"] <= 0.07, res


@pytest.mark.slow
def test_closed_loop_placed_seabed_observer(real_seabed_design: Design, builds: Builds
                                            ) -> None:
    """``examples/real_seabed.toml`` on the Monterey flank, 100 s: its placed seabed
    observer has gains of order 1e3 (``(pole / Omega_1)^2``), the float build
    must still follow the double reference step by step."""
    design = real_seabed_design
    assert float(np.max(np.abs(design.gains.L2))) > 1e3
    sb = monterey_flank_transect()

    def seabed(x: float) -> float:
        return float(sb.depth_at(x))

    res = _closed_loop_checks(design, builds, seabed, float(sb.depth_at(0.0)) - 9.0, 100.0,
                              t_traj=100.0)
    print("closed loop, placed L2, Monterey flank:", res)
    # tracking error max |altitude - h_d| over the last 10 s: measured 0.0025 m
    assert res["altitude_err_last_10s"] <= 0.01, res


# ------------------------------------------------------------------ N = 2


@pytest.mark.slow
def test_n2_design_generates_compiles_and_matches(n2: Design, builds: Builds) -> None:
    """N = 2 (LQR gains, 7^4 tensor table): random sequence and a closed loop."""
    assert controller_params(n2)["table"]["kind"] == "chebyshev"
    # no 15 m depth jump here: with the (weaker) LQR observer gains it drives the
    # open-loop controller's pitch estimate to its 80 deg clamp and the estimates
    # run away (bounded only by state_max), where float and double part ways; without
    # it the altitude stays near h_d: neither the floor nor the clearance layer acts
    errs = _compare_sequence(n2, builds, 3000, seed=2, jump=0.0,
                             exclude=frozenset({"TABLE_CLAMPED", "U_SATURATED", "ALT_FLOOR",
                                                "CLEARANCE"}))
    sb = portsmouth_transect()

    def seabed(x: float) -> float:
        return float(sb.depth_at(x))

    res = _closed_loop_checks(n2, builds, seabed, float(sb.depth_at(0.0)) - 9.0, 30.0,
                              t_traj=30.0)
    print("N = 2:", errs, res)
    # tracking error max |altitude - h_d| over the last 10 s of only 30 s (still
    # converging from 9 m above the seabed, 4 m above h_d): measured 0.24 m
    assert res["altitude_err_last_10s"] <= 0.35, res


# ------------------------------------------------------------------ tables


@pytest.mark.parametrize("which", ["paper", "sinus", pytest.param("n2", marks=pytest.mark.slow)])
def test_reference_table_equals_regulator_table(which: str, request: pytest.FixtureRequest
                                                ) -> None:
    design: Design = request.getfixturevalue(which)
    table = design.table
    tab = ReferenceTable(controller_params(design)["table"])
    rng = np.random.default_rng(3)
    dim = 2 * design.cfg.exo.N
    hw = table.half_width * regulator.box_shape(design.cfg.exo.N)
    pts = np.vstack([
        rng.uniform(-hw, hw, size=(400, dim)),            # inside the box
        rng.uniform(-2.0 * hw, 2.0 * hw, size=(200, dim)),  # partly outside: clamped
        table.collocation_points()[:100],                 # on nodes (cardinal branch)
        np.zeros((1, dim)),
    ])
    vals, _ = table.evaluate(table.clamp(pts))
    mine = tab.evaluate(pts)
    assert float(np.max(np.abs(mine - vals))) <= 1e-13


def test_table_interpolation_error(paper: Design) -> None:
    """Size and accuracy of the default table.

    The paper's design has an ORBIT table of 8 radii x 22 phases (176
    points, 528 values). Its eq. (10) residual at 1000 seeded off-grid
    points (``residual_test``) is 2.4e-7; against a finer collocated solution
    (20 radii x 32 phases) its values differ by at most ~1e-6 (m/s, rad,
    rad/s) at 1000 random points of the box: the interpolation error.
    """
    d = paper.table.data
    assert (len(d["r_nodes"]), len(d["s_nodes"])) == (8, 22)
    assert paper.residuals["test"] <= 1e-5
    fine_cfg = dataclasses.replace(
        paper.cfg, collocation=dataclasses.replace(paper.cfg.collocation, n_points=32,
                                                   n_radial=20))
    fine = regulator.solve(fine_cfg, paper.model)
    pts = regulator.test_points(paper.cfg, paper.table, 1000, 7)
    coarse_v, _ = paper.table.evaluate(pts)
    fine_v, _ = fine.evaluate(pts)
    err = float(np.max(np.abs(coarse_v - fine_v)))
    print(f"table 8x22: residual_test {paper.residuals['test']:.3g}, "
          f"interpolation error vs 20x32: {err:.3g}")
    assert err <= 1e-5
