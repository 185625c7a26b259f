"""``monte_carlo(..., dask=ADDRESS)`` / ``bottomfollow montecarlo --dask``.

A two-worker ``distributed.LocalCluster`` on loopback stands in for a real
cluster; the dask results must equal the local ones exactly for the same seed.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import HAVE_CC

from bottomfollow.designer import sim as S
from bottomfollow.designer.cli import main
from bottomfollow.designer.config import ConfigError, default_config
from bottomfollow.designer.sim import dask as sim_dask

ROOT = Path(__file__).resolve().parents[1]
CFG = default_config()

distributed = pytest.importorskip(
    "distributed", reason="dask.distributed is not installed (pip install 'dask[distributed]')")
pytestmark = pytest.mark.skipif(not HAVE_CC, reason="no C compiler")

ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}

#: No dashboard; the scheduler's bare HTTP server on a free loopback port, not on 8787.
NO_8787 = {"dashboard_address": "127.0.0.1:0"}


@pytest.fixture(scope="module")
def worker_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The workers' own core cache, so they must compile the C themselves."""
    return tmp_path_factory.mktemp("worker_cache")


@pytest.fixture(scope="module")
def cluster(worker_cache: Path) -> Iterator[Any]:
    env = {"PYTHONPATH": ENV["PYTHONPATH"], "BOTTOMFOLLOW_CACHE": str(worker_cache)}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None, env=env,
                                  scheduler_kwargs=NO_8787) as c:
        yield c


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _cli(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bottomfollow", *args], capture_output=True,
                          text=True, check=False, cwd=ROOT, env=ENV, timeout=timeout)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["simple", "regulator"])
def test_dask_equals_local(cluster: Any, default_design: Any, controller: str,
                           worker_cache: Path) -> None:
    kw: dict[str, Any] = dict(runs=4, seed=3, controller=controller,
                              options=S.SimOptions(t_final=150.0), progress=False,
                              design=default_design if controller == "regulator" else None)
    local = S.monte_carlo(CFG, "sinusoid", workers=1, **kw)
    remote = S.monte_carlo(CFG, "sinusoid", dask=cluster.scheduler_address, **kw)
    assert len(remote.per_run) == 4
    np.testing.assert_equal(remote.per_run, local.per_run)  # exact (NaN == NaN)
    j, jl = remote.to_json(), local.to_json()
    assert j["backend"] == "dask" and j["dask_address"] == cluster.scheduler_address
    assert j["workers"] == 2
    assert jl["backend"] == "processes" and "dask_address" not in jl
    for key in ("e_ss_2", "e_ss_inf", "converged_fraction", "not_converged"):
        assert j[key] == jl[key]
    # the workers built the core from the shipped sources, not from a library path
    files = S.make_controller(controller, CFG, kw["design"], need_c=True).regulator_files
    local_lib = S.build_core(files)
    assert local_lib.parent != worker_cache and (worker_cache / local_lib.name).exists()


@pytest.mark.slow
def test_cli_dask_json(cluster: Any) -> None:
    r = _cli("montecarlo", "--seabed", "sinusoid", "--runs", "2", "--controller", "simple",
             "--t-final", "100", "--dask", cluster.scheduler_address, "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("runs", "converged_fraction", "seed", "e_ss_2", "e_ss_inf", "workers",
                "backend", "dask_address"):
        assert key in out
    assert out["runs"] == 2 and out["seed"] == 3 and out["workers"] == 2
    assert out["backend"] == "dask" and out["dask_address"] == cluster.scheduler_address
    assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_cli_unreachable_scheduler() -> None:
    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.perf_counter()
    r = _cli("montecarlo", "--seabed", "sinusoid", "--runs", "2", "--controller", "simple",
             "--t-final", "50", "--dask", address, timeout=60.0)
    elapsed = time.perf_counter() - t0
    assert r.returncode == 1, r.stderr
    assert r.stderr.count("\n") == 1 and address in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    # it gives up after its connect timeout, not at the test's 60 s guard: the bound
    # is the timeout plus the interpreter's start and imports under load (10-25 s
    # on a busy 2-core machine), not a speed target
    assert elapsed < sim_dask.DASK_TIMEOUT_S + 30.0, elapsed


@pytest.mark.parametrize("address", ["", "   ", "127.0.0.1:8786", "localhost", "tcp://",
                                     "tcp://:8786", "tcp://127.0.0.1:http", "tcp://host:0",
                                     "http://127.0.0.1:8786", "tcp://127.0.0.1:8786/x"])
def test_malformed_address(address: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["montecarlo", "--seabed", "sinusoid", "--runs", "2", "--controller",
                 "simple", "--t-final", "50", "--dask", address]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: dask: ") and err.count("\n") == 1
    with pytest.raises(ConfigError, match="^dask: "):
        S.monte_carlo(CFG, "sinusoid", runs=1, controller="simple", dask=address)


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tls://scheduler.example:8786",
                                     "tcp://[::1]:8786", " tcp://10.0.0.5:8786 "])
def test_wellformed_address(address: str) -> None:
    assert S.check_dask_address(address) == address.strip()


@pytest.mark.slow
def test_scheduler_without_workers(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(S, "DASK_TIMEOUT_S", 1.0)
    with distributed.LocalCluster(n_workers=0, processes=True, host="127.0.0.1",
                                  dashboard_address=None, scheduler_kwargs=NO_8787) as empty:
        with pytest.raises(S.SimulationError, match="has no workers"):
            S.monte_carlo(CFG, "sinusoid", runs=1, controller="simple",
                          options=S.SimOptions(t_final=20.0), dask=empty.scheduler_address)


def test_dask_not_installed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import -> ImportError
    with pytest.raises(S.SimulationError, match=r"pip install 'bottomfollow\[dask\]'"):
        S.monte_carlo(CFG, "sinusoid", runs=1, controller="simple",
                      options=S.SimOptions(t_final=20.0), dask="tcp://127.0.0.1:8786")


def test_worker_with_another_core_refuses() -> None:
    """A worker whose simulation core differs from the client's fails, not computes garbage."""
    with pytest.raises(S.SimulationError, match="another version"):
        sim_dask._mc_dask_worker((None, "0" * 64, [], 0.5))
