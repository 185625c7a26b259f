"""The CHEBYSHEV tensor table as generated for N >= 2 (issue 13, item 5).

The table stores only ``pi_theta`` and ``alpha_q``; ``pi_w`` is eq. (10a) of
the interpolated pitch, so (10a) holds at every point. Both stored mappings
are odd, so they are kept in the even/odd basis of each axis, where half of
the coefficients are zero and are left out
(:func:`bottomfollow.designer.regulator.parity_coefficients`). The generated
C contracts that half only; in double it equals the Python reference bitwise.
"""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import n2_config

import c_harness as ch
from bottomfollow.codegen.render import render_params
from bottomfollow.designer import regulator
from bottomfollow.designer.config import CollocationMethod, Config, default_config
from bottomfollow.designer.controller.flags import FLAGS
from bottomfollow.designer.controller.params import controller_params
from bottomfollow.designer.controller.reference import ReferenceController, ReferenceTable
from bottomfollow.designer.design import Design, run_design
from bottomfollow.designer.regulator import cheb


def _small_n2(n: int) -> Config:
    cfg = n2_config()
    return dataclasses.replace(cfg, name=f"n2_small_{n}", collocation=dataclasses.replace(
        cfg.collocation, n_points=n))


@pytest.fixture(scope="module", params=[4, 5])
def small_n2(request: pytest.FixtureRequest) -> Design:
    """N = 2 on a coarse grid (even and odd n: the odd one has a centre node), ~1 s."""
    return run_design(_small_n2(int(request.param)))


@pytest.mark.parametrize(("n", "d"), [(4, 2), (5, 2), (4, 4), (5, 4), (3, 6)])
def test_parity_coefficients_reproduce_the_interpolant(n: int, d: int) -> None:
    """An odd grid function in the even/odd basis, zero half dropped, interpolates
    exactly like its Lagrange tensor interpolant; it keeps floor(n^d / 2) numbers."""
    rng = np.random.default_rng(n * 10 + d)
    raw = rng.normal(size=(2,) + (n,) * d)
    flat = raw.reshape(2, -1)
    V = ((flat - flat[:, ::-1]) / 2.0).reshape(raw.shape)  # odd: V[mirror] = -V
    coef, prefix_odd = regulator.parity_coefficients(V, n)
    assert coef.shape == (2, n**d // 2)
    assert prefix_odd.shape == (n ** (d - 1),)
    nodes = cheb.lobatto(n, -1.0, 1.0)
    wts = cheb.lobatto_weights(n)
    hw = [1.0] * d
    table = {"kind": "chebyshev", "dim": d, "n_axis": n, "n_even": (n + 1) // 2,
             "axis_half_width": hw, "nodes": nodes.tolist(), "weights": wts.tolist(),
             "tol": 1e-14, "omega": [0.0] * (d // 2), "V_d": 0.5,
             "prefix_odd": prefix_odd.tolist(), "values": coef.tolist()}
    ref = ReferenceTable(table)
    x = rng.uniform(-1.0, 1.0, size=(50, d))
    letters = "abcdefgh"[:d]
    spec = "z" + letters + "," + ",".join("y" + c for c in letters) + "->yz"
    ells = [cheb.basis(x[:, j], nodes, wts)[0] for j in range(d)]
    want = np.einsum(spec, V, *ells)  # (50, 2)
    got = ref.evaluate(x)[:, 1:]
    np.testing.assert_allclose(got, want, atol=1e-13)


def test_tensor_table_satisfies_10a_everywhere_and_is_odd(small_n2: Design) -> None:
    """(10a) holds off the grid to rounding (pi_w is computed from it); the mappings
    are odd; the collocation residual is at rounding."""
    d = small_n2
    assert d.table.method is CollocationMethod.CHEBYSHEV
    x = regulator.test_points(d.cfg, d.table, 500, 4)
    vals, _ = d.table.evaluate(x)
    neg, _ = d.table.evaluate(-x)
    np.testing.assert_allclose(vals, -neg, atol=1e-13)
    pw, th = vals[:, 0], vals[:, 1]
    V_d = d.cfg.mission.V_d
    fsx = x @ d.model.S[1:, 1:].T @ d.model.F[1:]
    r_a = fsx - (-V_d * np.tan(th) + pw / np.cos(th))
    assert float(np.max(np.abs(r_a))) <= 1e-14
    assert d.residuals["collocation"] <= 1e-10


@pytest.mark.slow  # 20,000 Python reference steps per precision
def test_c_tensor_table_equals_reference_bitwise(small_n2: Design, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The generated bf_step (strict flags) equals the Python reference bitwise in
    double and to 1e-4 in float, over a run that moves the exo-state through the table."""
    gcc = ch.compiler("gcc")
    if gcc is None:
        pytest.skip("gcc not installed")
    params = controller_params(small_n2)
    t = params["table"]
    assert t["kind"] == "chebyshev" and t["n_coef"] == t["size"] // 2
    src = ch.write_sources(render_params(params), tmp_path / "src")
    steps = 20000
    k = np.arange(steps)
    x = 0.5 * 0.01 * k
    seabed = (40.0 + 4.0 * np.sin(2 * np.pi * x / 100.0 + 0.3)
              + 2.0 * np.sin(4 * np.pi * x / 100.0 + 1.1))
    depth = 30.0 + 2.0 * np.sin(2 * np.pi * x / 37.0)
    for real in ("double", "float"):
        lib = ch.build_shared(src, gcc, tmp_path / real, real)
        c = ch.CController(lib, real, params)
        ref = ReferenceController(params)
        cast = float if real == "double" else (lambda v: float(np.float32(v)))
        c.init(cast(depth[0]), cast(seabed[0] - depth[0]))
        ref.init(cast(depth[0]), cast(seabed[0] - depth[0]))
        worst = 0.0
        inside = 0
        for i in range(steps):
            dep, alt, fresh = cast(depth[i]), cast(seabed[i] - depth[i]), i % 10 == 0
            oc = c.step(dep, alt, fresh)
            orf = ref.step(dep, alt, fresh)
            inside += int(not orf[2] & FLAGS["TABLE_CLAMPED"]
                          and max(abs(v) for v in ref.eta2[1:]) > 1.0)
            if real == "double":
                assert oc[:2] == orf[:2] and oc[2] == orf[2], (i, oc, orf)
            else:
                worst = max(worst, max(abs(a - b) / max(1.0, abs(b))
                                       for a, b in zip(oc[:2], orf[:2], strict=True)))
        if real == "float":
            assert worst <= 1e-4, worst
        # the run really used the table (exo-state well inside it), not only the fallback
        assert inside >= steps // 4, inside


@pytest.mark.parametrize("real", ["double", "float"])
def test_tensor_table_builds_for_cortex_m4f(small_n2: Design, real: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The N = 2 controller for a Cortex-M4F under the strict flags; in float it
    uses only the single-precision FPU (sinf/cosf, no __aeabi_d* helpers)."""
    cc, nm = shutil.which("arm-none-eabi-gcc"), shutil.which("arm-none-eabi-nm")
    if cc is None or nm is None:
        pytest.skip("arm-none-eabi-gcc not installed")
    src = ch.write_sources(render_params(controller_params(small_n2)), tmp_path / "src")
    obj = tmp_path / "bf_controller.o"
    flags = ["-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-mthumb",
             *ch.STRICT_FLAGS, "-O2"] + (["-DBF_REAL_FLOAT"] if real == "float" else [])
    proc = subprocess.run([cc, *flags, "-c", str(src / "bf_controller.c"), "-o", str(obj)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and not proc.stderr.strip(), proc.stderr
    undefined = set(re.findall(r"\s+U (\w+)", subprocess.run(
        [nm, str(obj)], capture_output=True, text=True, check=True).stdout))
    soft_double = {u for u in undefined if u.startswith("__aeabi_d") or u.endswith("2d")}
    assert undefined - soft_double <= ch.LIBM
    if real == "float":
        assert not soft_double, soft_double


@pytest.mark.slow
def test_n2_default_design_figures(n2: Design) -> None:
    """The session's N = 2 design (7^4 nodes): table and residual figures.

    Measured: residual_test 3.2e-4 (the kink of w|w|, design notes, items 6 and 14,
    limits it; it was 3.4e-4 with all three mappings tabulated), 1200 coefficients
    per mapping, 9,600 B of coefficients in float.
    """
    p = controller_params(n2)["table"]
    assert p["n_axis"] == 7 and p["n_coef"] == 1200
    float_bytes = 4 * (2 * p["n_coef"] + 2 * p["n_axis"] + p["dim"] + p["dim"] // 2) \
        + p["tmp_size"]
    assert float_bytes <= 32 * 1024
    assert n2.residuals["collocation"] <= 1e-10
    assert n2.residuals["test"] <= 4e-4
    assert n2.table.info["solver"] == "newton"


def test_default_n1_design_keeps_the_orbit_table() -> None:
    """N = 1 stays on the ORBIT table (its generated code is unchanged)."""
    cfg = default_config()
    assert cfg.method is CollocationMethod.ORBIT
    assert math.isclose(cfg.half_width, 10.0)
