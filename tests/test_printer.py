"""codegen.printer: one CasADi SX graph printed as C99 and as its Python twin.

The use case is the paper's reduced vertical-plane model ``f_p(x, q)`` with
``x = [z, w, theta]`` and its Jacobian ``df_p/dx``. The Python twin is checked
against CasADi's own evaluation; the C function is compiled with strict
warnings (double and ``-DBF_REAL_FLOAT``, gcc and clang when present), loaded
through ctypes and compared with the Python twin: bitwise in double, to
``1e-5 * max(1, |p|)`` in float (float-rounded inputs fed to both).
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from bottomfollow.codegen import printer, printer_python

V_D = 0.5
C_W = -3.0 / 34.0
C_WW = -12.4 / 34.0
C_Q = 32.2 / 34.0

STRICT = [
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wshadow",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Werror",
]
COMPILERS = [c for c in ("gcc", "clang") if shutil.which(c)]
needs_cc = pytest.mark.skipif(not COMPILERS, reason="no C compiler (gcc/clang) found")

PRELUDE = (Path(__file__).resolve().parent / "csrc" / "printer_prelude.h").read_text()


# ------------------------------------------------------------------ fixtures


def vertical_plane_model() -> ca.Function:
    """``f_p(x, q)`` of the reduced vertical-plane model and ``df_p/dx``."""
    x = ca.SX.sym("x", 3)
    q = ca.SX.sym("q")
    w, th = x[1], x[2]
    f_p = ca.vertcat(
        -V_D * ca.tan(th) + w / ca.cos(th),
        C_W * w + C_WW * w * ca.fabs(w) + C_Q * (V_D / ca.cos(th) - w * ca.tan(th)) * q,
        q,
    )
    return ca.Function("f_p", [x, q], [f_p, ca.jacobian(f_p, x)], ["x", "q"], ["f", "jac"])


def all_ops_model() -> ca.Function:
    """Every supported op at least once, plus an input that is never read."""
    a = ca.SX.sym("a")
    b = ca.SX.sym("b")
    v = ca.SX.sym("v", 2)
    unused = ca.SX.sym("unused", 2)
    expr = ca.vertcat(
        a + b,
        a - b,
        a * b,
        a / b,
        -a,
        1 / a,
        a**2,
        2 * a,
        ca.sign(a - b),
        ca.sin(a),
        ca.cos(b),
        ca.tan(a),
        ca.fabs(a - b),
        ca.sqrt(b),
        ca.exp(a),
        ca.log(b),
        ca.atan2(a, b),
        ca.fmin(a, b),
        ca.fmax(a, b),
        b**a,
        b**2.5,
        ca.SX(1e-300) * v[0] + ca.SX(12345678.0) * v[1],
        a < b,
        a <= v[0],
        a == b,
        a != v[1],
        ca.logic_not(a < 0),
        ca.logic_and(a < b, v[0] > 0),
        ca.logic_or(a > 1, v[1] < 0),
        ca.if_else(a > v[0], a * b, -b),
    )
    mat = ca.SX.zeros(2, 3)
    mat[0, 2] = a * v[1]
    mat[1, 0] = b
    return ca.Function(
        "all_ops", [a, b, v, unused], [expr, mat], ["a", "b", "v", "unused"], ["e", "m"]
    )


@pytest.fixture(scope="module")
def model() -> ca.Function:
    return vertical_plane_model()


def random_inputs(n: int, seed: int = 20240517) -> list[tuple[list[float], list[float]]]:
    rng = np.random.default_rng(seed)
    z = rng.uniform(-50.0, 0.0, n)
    w = rng.uniform(-1.0, 1.0, n)
    th = rng.uniform(-1.3, 1.3, n)
    q = rng.uniform(-0.5, 0.5, n)
    return [([float(z[k]), float(w[k]), float(th[k])], [float(q[k])]) for k in range(n)]


def casadi_eval(fn: ca.Function, args: Sequence[Sequence[float]]) -> list[list[float]]:
    """CasADi's numeric evaluation, each output flattened dense row-major."""
    res = fn.call([ca.DM(list(a)) for a in args])
    return [np.asarray(ca.DM(r).full()).reshape(-1).tolist() for r in res]


# ------------------------------------------------------------ C build helpers


def _c_unit(fn: ca.Function, name: str) -> str:
    """Prelude, the printed function, and an exported wrapper ``<name>_call``."""
    code = printer.print_c(fn, name)
    prog = printer.program(fn, name)
    params = ", ".join(
        [f"const bf_real *{p.ident}" for p in prog.inputs]
        + [f"bf_real *{p.ident}" for p in prog.outputs]
    )
    args = ", ".join(p.ident for p in (*prog.inputs, *prog.outputs))
    wrapper = (
        f"void {name}_call({params});\nvoid {name}_call({params})\n{{\n    {name}({args});\n}}\n"
    )
    return PRELUDE + "\n" + code + "\n" + wrapper


def _run(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}"
    assert proc.stderr == "", proc.stderr  # warning-free, not merely error-free


def build_shared(cc: str, fn: ca.Function, name: str, tmp: Path, single: bool) -> ctypes.CDLL:
    src = tmp / f"{name}.c"
    src.write_text(_c_unit(fn, name))
    lib = tmp / f"lib{name}_{cc}_{'f' if single else 'd'}.so"
    flags = [*STRICT, "-O2", "-ffp-contract=off", "-shared", "-fPIC"]
    if single:
        flags.append("-DBF_REAL_FLOAT")
    _run([cc, *flags, str(src), "-o", str(lib), "-lm"])
    return ctypes.CDLL(str(lib))


def c_caller(
    lib: ctypes.CDLL, fn: ca.Function, name: str, single: bool
) -> Callable[..., list[list[float]]]:
    ctype = ctypes.c_float if single else ctypes.c_double
    func = getattr(lib, f"{name}_call")
    func.restype = None
    sizes_out = [fn.size1_out(i) * fn.size2_out(i) for i in range(fn.n_out())]

    def call(*args: Sequence[float]) -> list[list[float]]:
        ins = [(ctype * max(1, len(a)))(*a) for a in args]
        outs = [(ctype * max(1, n))() for n in sizes_out]
        func(*ins, *outs)
        return [list(o)[:n] for o, n in zip(outs, sizes_out, strict=True)]

    return call


def f32(values: Sequence[float]) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=np.float32)]


def same_bits(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a.hex() == b.hex()


# --------------------------------------------------------------------- tests


def test_python_twin_matches_casadi(model: ca.Function) -> None:
    twin = printer_python.compile_python(model, "bf_fp")
    worst = 0.0
    for x, q in random_inputs(500):
        got = twin(x, q)
        want = casadi_eval(model, [x, q])
        assert isinstance(got, tuple) and len(got) == 2
        assert [len(g) for g in got] == [3, 9]
        for g, r in zip(got, want, strict=True):
            for gv, rv in zip(g, r, strict=True):
                assert isinstance(gv, float)
                worst = max(worst, abs(gv - rv))
                assert abs(gv - rv) <= 1e-14 * max(1.0, abs(rv))
    assert worst <= 1e-14


def test_python_twin_values(model: ca.Function) -> None:
    """Spot check against the closed-form model, independent of CasADi's evaluation."""
    twin = printer_python.compile_python(model, "bf_fp")
    w, th, q = 0.3, 0.2, -0.1
    f, jac = twin([7.0, w, th], [q])
    assert f[0] == pytest.approx(-V_D * math.tan(th) + w / math.cos(th), rel=1e-15)
    assert f[2] == q
    assert jac[3 * 0 + 1] == pytest.approx(1.0 / math.cos(th), rel=1e-15)
    dwdw = C_W + 2.0 * C_WW * abs(w) - C_Q * math.tan(th) * q
    assert jac[3 * 1 + 1] == pytest.approx(dwdw, rel=1e-14)


@needs_cc
@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("single", [False, True], ids=["double", "float"])
def test_c_compiles_strict(cc: str, single: bool, tmp_path: Path) -> None:
    for fn, name in ((vertical_plane_model(), "bf_fp"), (all_ops_model(), "bf_all")):
        src = tmp_path / f"{name}.c"
        src.write_text(_c_unit(fn, name))
        flags = [*STRICT, "-c"] + (["-DBF_REAL_FLOAT"] if single else [])
        _run([cc, *flags, str(src), "-o", str(tmp_path / f"{name}.o")])


@needs_cc
@pytest.mark.parametrize("cc", COMPILERS)
def test_c_double_bitwise_equals_python(cc: str, model: ca.Function, tmp_path: Path) -> None:
    c_fn = c_caller(build_shared(cc, model, "bf_fp", tmp_path, False), model, "bf_fp", False)
    twin = printer_python.compile_python(model, "bf_fp")
    for x, q in random_inputs(1000):
        c_res = c_fn(x, q)
        p_res = twin(x, q)
        for c_out, p_out in zip(c_res, p_res, strict=True):
            assert c_out == p_out
            assert all(same_bits(c, p) for c, p in zip(c_out, p_out, strict=True))


@needs_cc
@pytest.mark.parametrize("cc", COMPILERS)
def test_c_float_close_to_python(cc: str, model: ca.Function, tmp_path: Path) -> None:
    c_fn = c_caller(build_shared(cc, model, "bf_fp", tmp_path, True), model, "bf_fp", True)
    twin = printer_python.compile_python(model, "bf_fp")
    worst = 0.0
    for x, q in random_inputs(1000):
        x32, q32 = f32(x), f32(q)
        for c_out, p_out in zip(c_fn(x32, q32), twin(x32, q32), strict=True):
            for c, p in zip(c_out, p_out, strict=True):
                worst = max(worst, abs(c - p) / max(1.0, abs(p)))
    assert worst <= 1e-5, worst


@needs_cc
@pytest.mark.parametrize("cc", COMPILERS)
def test_all_ops_c_python_casadi(cc: str, tmp_path: Path) -> None:
    fn = all_ops_model()
    c_fn = c_caller(build_shared(cc, fn, "bf_all", tmp_path, False), fn, "bf_all", False)
    twin = printer_python.compile_python(fn, "bf_all")
    rng = np.random.default_rng(7)
    for _ in range(300):
        a = float(rng.uniform(-2.0, 2.0))
        b = float(rng.uniform(0.1, 3.0))
        v = [float(t) for t in rng.uniform(-1.0, 1.0, 2)]
        args = ([a], [b], v, [0.0, 0.0])
        p_res = twin(*args)
        for c_out, p_out in zip(c_fn(*args), p_res, strict=True):
            assert all(same_bits(c, p) for c, p in zip(c_out, p_out, strict=True))
        for p_out, r_out in zip(p_res, casadi_eval(fn, args), strict=True):
            for p, r in zip(p_out, r_out, strict=True):
                assert abs(p - r) <= 1e-14 * max(1.0, abs(r)), (p, r)


def minmax_model() -> ca.Function:
    a = ca.SX.sym("a")
    b = ca.SX.sym("b")
    return ca.Function("minmax", [a, b], [ca.vertcat(ca.fmin(a, b), ca.fmax(a, b), ca.sign(a))])


@needs_cc
@pytest.mark.parametrize("cc", COMPILERS)
def test_fmin_fmax_sign_special_values(cc: str, tmp_path: Path) -> None:
    """NaN, signed zeros, infinities: C (glibc) and the Python twin agree bit for bit.

    Except ``fmin``/``fmax`` of zeros of opposite sign, whose sign C99 leaves
    unspecified (gcc swaps the operands of the libm call, clang inlines ``minsd``).
    """
    fn = minmax_model()
    c_fn = c_caller(build_shared(cc, fn, "bf_mm", tmp_path, False), fn, "bf_mm", False)
    twin = printer_python.compile_python(fn, "bf_mm")
    special = [0.0, -0.0, math.nan, math.inf, -math.inf, 1.0, -2.0]
    for a in special:
        for b in special:
            (c_out,) = c_fn([a], [b])
            (p_out,) = twin([a], [b])
            if a == b == 0.0 and math.copysign(1.0, a) != math.copysign(1.0, b):
                assert c_out[:2] == p_out[:2] == [0.0, 0.0]  # == ignores the sign
                c_out, p_out = c_out[2:], p_out[2:]
            assert all(same_bits(c, p) for c, p in zip(c_out, p_out, strict=True)), (a, b)


def logic_model() -> ca.Function:
    a = ca.SX.sym("a")
    b = ca.SX.sym("b")
    return ca.Function("logic", [a, b], [ca.vertcat(
        a < b, a <= b, a == b, a != b, ca.logic_not(a), ca.logic_and(a, b), ca.logic_or(a, b),
        ca.if_else(a, b, 2.0), ca.if_else(a < b, a, b))])


@needs_cc
@pytest.mark.parametrize("cc", COMPILERS)
def test_logic_special_values(cc: str, tmp_path: Path) -> None:
    """Comparisons, logic and if-else on NaN, signed zeros and infinities.

    C, the Python twin and CasADi's own evaluation give the same results, bit for
    bit (the twin and the C) and by value (CasADi; NaN where CasADi gives NaN).
    """
    fn = logic_model()
    c_fn = c_caller(build_shared(cc, fn, "bf_logic", tmp_path, False), fn, "bf_logic", False)
    twin = printer_python.compile_python(fn, "bf_logic")
    special = [0.0, -0.0, math.nan, math.inf, -math.inf, 1.0, -2.0]
    for a in special:
        for b in special:
            (c_out,) = c_fn([a], [b])
            (p_out,) = twin([a], [b])
            assert all(same_bits(c, p) for c, p in zip(c_out, p_out, strict=True)), (a, b)
            (r_out,) = casadi_eval(fn, ([a], [b]))
            for p, r in zip(p_out, r_out, strict=True):
                assert (math.isnan(p) and math.isnan(r)) or p == r, (a, b, p_out, r_out)


def test_all_ops_are_exercised() -> None:
    prog = printer.program(all_ops_model())
    assert set(prog.used_ops()) == set(printer.SUPPORTED_OPS) - {"assign"}
    assert prog.inputs_read() == {0, 1, 2}


def test_unused_input_is_voided() -> None:
    code = printer.print_c(all_ops_model(), "bf_all")
    assert "    (void)unused;\n" in code
    assert "(void)a;" not in code


def test_deterministic(model: ca.Function) -> None:
    c1, p1 = printer.print_c(model, "bf_fp"), printer_python.print_python(model, "bf_fp")
    assert printer.print_c(model, "bf_fp") == c1
    assert printer_python.print_python(model, "bf_fp") == p1
    fresh = vertical_plane_model()  # new symbols, new graph, same text
    assert printer.print_c(fresh, "bf_fp") == c1
    assert printer_python.print_python(fresh, "bf_fp") == p1
    assert printer.statements(fresh) == printer.statements(model)


def test_structural_zeros_written(model: ca.Function) -> None:
    zeros = [0, 3, 6, 7, 8]  # d/dz everywhere, and the whole q row
    code = printer.print_c(model, "bf_fp")
    for j in zeros:
        assert f"    jac[{j}] = BF_R(0.0);\n" in code
    assert code.count("= BF_R(0.0);") == len(zeros)
    for j in (1, 2, 4, 5):
        assert f"    jac[{j}] = w" in code
    zero_stmts = [s for s in printer.statements(model) if s.op == "zero"]
    assert [(s.port, s.offset) for s in zero_stmts] == [(1, j) for j in zeros]
    _, jac = printer_python.compile_python(model, "bf_fp")([1.0, 0.3, 0.2], [0.1])
    assert [jac[j] for j in zeros] == [0.0] * len(zeros)
    assert all(jac[j] != 0.0 for j in (1, 2, 4, 5))


def test_c_text_shape(model: ca.Function) -> None:
    code = printer.print_c(model, "bf_fp")
    assert "static void bf_fp(const bf_real *x, const bf_real *q, bf_real *f, bf_real *jac)" in code
    decls = [ln for ln in code.splitlines() if ln.startswith("    bf_real ")]
    assert decls and all(ln.count(",") <= 7 for ln in decls)
    assert "BF_TAN(" in code and "BF_FABS(" in code and "tan(" not in code.replace("BF_TAN(", "")
    assert "BF_R(-0.088235294117647065)" in code  # 17 significant digits
    custom = printer.print_c(model, "fp32", real="float", math_prefix="M_", literal="F")
    assert "const float *x" in custom and "M_COS(" in custom and "F(0.0)" in custom


def test_literals_are_floating() -> None:
    a = ca.SX.sym("a")
    fn = ca.Function("lits", [a], [ca.vertcat(3 * a, 1e22 * a, 1e-7 * a, a + math.inf)])
    code = printer.print_c(fn, "lits")
    assert "BF_R(3.0)" in code and "BF_R(1e+22)" in code and "BF_R(INFINITY)" in code
    assert "BF_R(9.9999999999999995e-08)" in code
    twin = printer_python.compile_python(fn, "lits")
    assert twin([2.0]) == ([6.0, 2e22, 2e-7, math.inf],)


def test_unsupported_op_raises() -> None:
    a = ca.SX.sym("a")
    with pytest.raises(printer.PrintError, match="OP_ERF"):
        printer.print_c(ca.Function("g", [a], [ca.erf(a)]), "g")
    with pytest.raises(printer.PrintError, match="OP_ERF"):
        printer_python.compile_python(ca.Function("g", [a], [ca.erf(a)]), "g")
    assert issubclass(printer.PrintError, ValueError)


def test_rejects_mx_and_bad_names() -> None:
    x = ca.MX.sym("x")
    mx = ca.Function("h", [x], [ca.sin(x)])
    with pytest.raises(printer.PrintError, match="SXFunction"):
        printer.print_c(mx, "h")
    assert "BF_SIN(" in printer.print_c(mx.expand(), "h")
    a = ca.SX.sym("a")
    fn = ca.Function("k", [a], [a])
    for bad in ("2x", "static", "lambda", "a-b"):
        with pytest.raises(printer.PrintError):
            printer.print_c(fn, bad)


def test_names_sanitised() -> None:
    a = ca.SX.sym("a")
    b = ca.SX.sym("b")
    fn = ca.Function("n", [a, b], [a * b, a + b], ["x:in", "w0"], ["lambda", "out[1]"])
    code = printer.print_c(fn, "n")
    assert "static void n(const bf_real *x_in, const bf_real *w0_, bf_real *lambda_," in code
    assert "bf_real *out_1_)" in code
    twin = printer_python.compile_python(fn, "n")
    assert twin([2.0], [3.0]) == ([6.0], [5.0])
