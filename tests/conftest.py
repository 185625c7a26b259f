"""Shared fixtures: the designs several test modules use, built once per session.

A :class:`~bottomfollow.designer.design.Design` is immutable in practice
(frozen dataclasses holding numpy arrays and CasADi functions): tests read
them and must not modify them (no in-place writes to ``design.gains.K``,
``design.table.data`` ...), since every module sees the same object.

Long tests carry ``@pytest.mark.slow`` (registered in ``pyproject.toml``):
``python3 -m pytest`` runs everything, ``python3 -m pytest -m "not slow"`` is
the quick suite. Both run on every core (pytest-xdist, ``addopts`` in
``pyproject.toml``): "once per session" is once per worker process, so a test
writes only below ``tmp_path`` (or a cache that renames its files into place);
``-n 0`` runs in this one process.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from bottomfollow.designer.config import Config, Exo, GainMode, default_config, load_config
from bottomfollow.designer.design import Design, run_design
from bottomfollow.designer.seabed import Seabed, load_csv

#: A C compiler for the simulation core (it uses ``$CC``, else ``cc``, else ``gcc``).
HAVE_CC = shutil.which("cc") is not None or shutil.which("gcc") is not None
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler")


def pytest_configure(config: pytest.Config) -> None:
    """Run with ``python3 -P`` (the safe path: no script folder or current folder on
    ``sys.path``), the test workers get it too: pytest-xdist starts them as
    ``python -c ...``, which would put the current folder first, and from a checkout's
    root that finds the checkout's ``bottomfollow/`` before the package under test."""
    if sys.flags.safe_path:
        os.environ["PYTHONSAFEPATH"] = "1"


def n2_config() -> Config:
    """N = 2, T_x = 100 m, amplitude 8 m, LQR gains (CHEBYSHEV tensor table)."""
    cfg = default_config()
    return dataclasses.replace(cfg, name="n2_lqr", exo=Exo(N=2, T_x=100.0, amplitude=8.0),
                               gains=dataclasses.replace(cfg.gains, mode=GainMode.LQR))


@pytest.fixture(scope="session")
def default_design() -> Design:
    """The paper's design, ``run_design(default_config())`` (= ``examples/paper_real.toml``):
    N = 1, T_x = 100, Table 2 gains, ORBIT table."""
    return run_design(default_config())


@pytest.fixture(scope="session")
def sinusoid_design() -> Design:
    """``examples/paper_sinusoid.toml``: N = 1, T_x = 2 pi / 0.2."""
    return run_design(load_config("paper_sinusoid"))


@pytest.fixture(scope="session")
def real_seabed_design() -> Design:
    """``examples/real_seabed.toml``: the paper's design with the placed seabed observer."""
    return run_design(load_config("real_seabed"))


@pytest.fixture(scope="session")
def n2() -> Design:
    """:func:`n2_config` designed (about 15 s: mark the tests that need it ``slow``)."""
    return run_design(n2_config())


def write_transect_csv(path: Path, x: np.ndarray, depth: np.ndarray) -> Path:
    """A transect file ``x_m,depth_m`` (the format ``load_csv`` reads); returns ``path``."""
    lines = ["x_m,depth_m"] + [f"{a:.6f},{b:.9f}" for a, b in zip(x, depth, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="session")
def flat(tmp_path_factory: pytest.TempPathFactory) -> Seabed:
    """A flat seabed 40 m deep, 300 m long (1 m spacing)."""
    x = np.arange(0.0, 301.0)
    return load_csv(write_transect_csv(tmp_path_factory.mktemp("sb") / "flat.csv", x,
                                       np.full_like(x, 40.0)))


@pytest.fixture(scope="session")
def ramp(tmp_path_factory: pytest.TempPathFactory) -> Seabed:
    """``z_s = 20 + 0.1 x``: deeper ahead, the slope faces the vehicle from behind."""
    x = np.arange(0.0, 301.0)
    return load_csv(write_transect_csv(tmp_path_factory.mktemp("sb") / "ramp.csv", x,
                                       20.0 + 0.1 * x))
