"""The simulator's plant held against the design model.

The simulator's vertical plant (:class:`designer.sim.plants._PyPlant` and its C
twin ``designer/sim/csrc/plants.c``) is written independently of the design
model (:mod:`designer.model.vertical`, CasADi) on purpose: it is the truth
model the controllers are tested against. Without disturbances the two must
still be the same equations:

* with the surge speed at the design model's ``u_r`` of eq. (4), the plant's
  ``[z', w', theta']`` equals the reduced plant ``f_p(x_p, q)`` of eq. (7)
  (and ``x' = V_d``: that is what eq. (4) is for);
* at any surge speed ``u`` it equals ``f_full(x_p, u, q)`` (eqs. 1b, 2b, 1c).

The plant takes its parameters from a :class:`RunSpec` (the packed vector both
back ends read), the model from the configuration; the nominal vehicle and
three of the Monte Carlo's perturbed vehicles (``SimOptions.vehicle``) are
checked, 500 seeded random states each. Measured: at most 8e-16 relative
(Python and C alike).
"""

from __future__ import annotations

import ctypes
import dataclasses
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import needs_cc

from bottomfollow.designer import sim as S
from bottomfollow.designer.config import Config, default_config
from bottomfollow.designer.model import Model, build_model
from bottomfollow.designer.seabed import resolve_seabed
from bottomfollow.designer.sim import core
from bottomfollow.designer.sim.layout import P
from bottomfollow.designer.sim.plants import _PyPlant

CFG = default_config()
TOL = 1e-12
N_STATES = 500
#: The packed plant parameters, in the order the C shim reads them.
PLANT_FIELDS = ("m_u", "m_w", "Z_w", "Z_ww", "lambda_u", "lambda_q")

#: A test hook around the C core's (static) vertical-plane right-hand side.
SHIM = Path(__file__).resolve().parent / "csrc" / "plant_rhs_shim.c"


def _cases() -> list[tuple[Config, S.RunSpec]]:
    """(configuration with the vehicle, run spec) for the nominal and 3 perturbed vehicles."""
    seabed = resolve_seabed("sinusoid")
    params = S.make_controller("simple", CFG).params
    out = []
    for veh in [CFG.vehicle, *S.perturbed_vehicles(CFG.vehicle, 3, seed=4)]:
        spec = S.build_spec(CFG, seabed, "simple", S.SimOptions(t_final=1.0, vehicle=veh),
                            params)
        out.append((dataclasses.replace(CFG, vehicle=veh), spec))
    return out


def _states(seed: int) -> np.ndarray:
    """Seeded ``[x, z, w, theta, u, q]`` over the loop's range (pitch within +/-80 deg)."""
    rng = np.random.default_rng(seed)
    n = N_STATES
    return np.column_stack([rng.uniform(0, 2000, n), rng.uniform(0, 100, n),
                            rng.uniform(-3, 3, n), rng.uniform(-1.39, 1.39, n),
                            rng.uniform(-1, 3, n), rng.uniform(-0.6, 0.6, n)])


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def _check(rhs: Any, cfg: Config, seed: int) -> None:
    """``rhs(s, u_ref, q_ref) -> ds`` (6 values) against the design model of ``cfg``."""
    m: Model = build_model(cfg)
    V_d = cfg.mission.V_d
    worst_p = worst_full = 0.0
    for s in _states(seed):
        x_p, q = s[1:4], float(s[5])
        # the references do not enter [x', z', w', theta'] (they drive u', q')
        ur_ref, qr_ref = float(s[4]) + 0.1, q - 0.05
        # surge at u_r of eq. (4): the reduced plant f_p of eq. (7), and x' = V_d
        u_r = float(m.u_r(x_p))
        ds = np.asarray(rhs(np.array([*s[:4], u_r, q]), ur_ref, qr_ref))
        worst_p = max(worst_p, _rel(ds[1:4], np.array(m.f_p(x_p, q)).ravel()))
        assert ds[0] == pytest.approx(V_d, rel=TOL, abs=TOL)
        # any surge speed: eqs. (1b), (2b), (1c) of f_full
        ds = np.asarray(rhs(s, ur_ref, qr_ref))
        worst_full = max(worst_full, _rel(ds[1:4], np.array(m.f_full(x_p, s[4], q)).ravel()))
    print(f"m = {cfg.vehicle.mass:.2f} kg: f_p {worst_p:.2g}, f_full {worst_full:.2g}")
    assert worst_p <= TOL, worst_p
    assert worst_full <= TOL, worst_full


def test_python_plant_equals_design_model() -> None:
    for i, (cfg, spec) in enumerate(_cases()):
        plant = _PyPlant(spec)
        assert not plant.has_dist
        d = plant.dist(0.0)
        assert d == [0.0, 0.0, 0.0]
        _check(lambda s, ur, qr, plant=plant, d=d: plant.rhs(d, list(s), ur, qr), cfg, i)


def _c_plant(tmp: Path) -> Any:
    """The core's ``plants.c`` (from :func:`core.core_files`) built with :data:`SHIM`."""
    for name, text in core.core_files().items():
        (tmp / name).write_text(text, encoding="utf-8")
    (tmp / "shim.c").write_text(SHIM.read_text(encoding="utf-8"), encoding="utf-8")
    lib = tmp / "plant_shim.so"
    res = subprocess.run([core._compiler(), *core.CFLAGS, "-I", str(tmp), "-o", str(lib),
                          str(tmp / "shim.c"), "-lm"], capture_output=True, text=True,
                         check=False)
    assert res.returncode == 0, res.stderr
    cdll = ctypes.CDLL(str(lib))
    dp = ctypes.POINTER(ctypes.c_double)
    cdll.test_plant_rhs.argtypes = [dp, dp, ctypes.c_double, ctypes.c_double, dp]
    cdll.test_plant_rhs.restype = None
    return cdll


@needs_cc
def test_c_plant_equals_design_model(tmp_path: Path) -> None:
    cdll = _c_plant(tmp_path)
    dp = ctypes.POINTER(ctypes.c_double)

    for i, (cfg, spec) in enumerate(_cases()):
        prm = np.array([spec.P[P[k]] for k in PLANT_FIELDS], dtype=float)
        assert spec.P[P["has_dist"]] == 0.0

        def rhs(s: np.ndarray, ur: float, qr: float, prm: np.ndarray = prm) -> np.ndarray:
            s = np.ascontiguousarray(s, dtype=float)
            ds = np.zeros(6)
            cdll.test_plant_rhs(prm.ctypes.data_as(dp), s.ctypes.data_as(dp), ur, qr,
                                ds.ctypes.data_as(dp))
            return ds

        _check(rhs, cfg, i)
