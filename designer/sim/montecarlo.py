"""Monte Carlo studies with perturbed vehicle parameters (the paper's Table 4)."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import Config, ConfigError, Vehicle
from ..seabed import Seabed
from ..strictjson import clean
from .controllers import make_controller
from .core import _mc_worker, build_core
from .dask import _core_sha, _run_dask, check_dask_address
from .run import _resolve, run_warnings
from .runspec import build_spec, flown_sensors
from .scenario import SimOptions

# ------------------------------------------------------------ Monte Carlo

#: Vehicle parameters perturbed in the Monte Carlo (all of Table 1).
MC_PARAMETERS = ("mass", "X_udot", "Z_wdot", "Z_w", "Z_ww")


def perturbed_vehicles(base: Vehicle, runs: int, seed: int, spread: float = 0.2
                       ) -> list[Vehicle]:
    """``runs`` vehicles with every Table 1 parameter scaled by ``1 + U(-spread, spread)``.

    Drawn with ``numpy.random.default_rng(seed)`` as one ``(runs, 5)`` array in
    the order of :data:`MC_PARAMETERS`, so the draw does not depend on the
    number of workers.
    """
    rng = np.random.default_rng(seed)
    f = 1.0 + rng.uniform(-spread, spread, (runs, len(MC_PARAMETERS)))
    out = []
    for row in f:
        kw = {name: getattr(base, name) * float(row[i]) for i, name in enumerate(MC_PARAMETERS)}
        out.append(dataclasses.replace(base, **kw))
    return out


def _stats(values: Sequence[float]) -> dict[str, Any]:
    a = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if a.size == 0:
        return {"mean": None, "var": None, "min": None, "max": None, "n": 0}
    var = float(np.var(a, ddof=1)) if a.size > 1 else 0.0
    return {"mean": float(a.mean()), "var": var, "min": float(a.min()),
            "max": float(a.max()), "n": int(a.size)}



@dataclass
class MonteCarloResult:
    """Statistics of a Monte Carlo study (Table 4) and every run's metrics."""

    runs: int
    seed: int
    controller: str
    seabed: str
    spread: float
    workers: int
    wall_s: float
    per_run: list[dict[str, Any]]
    vehicles: list[Vehicle]
    backend: str = "processes"
    dask_address: str | None = None
    warnings: list[str] = field(default_factory=list)
    sensor: str = "ideal"

    def to_json(self) -> dict[str, Any]:
        """The ``montecarlo --json`` object."""
        conv = [bool(r["converged"]) for r in self.per_run]
        out = {
            "runs": self.runs,
            "converged_fraction": sum(conv) / max(len(conv), 1),
            "seed": self.seed,
            "e_ss_2": _stats([r["e_ss_2"] for r in self.per_run]),
            "e_ss_inf": _stats([r["e_ss_inf"] for r in self.per_run]),
            "q_ref_rms": _stats([r["q_ref_rms"] for r in self.per_run]),
            "theta_rms_deg": _stats([r["theta_rms_deg"] for r in self.per_run]),
            "sensor": self.sensor,
            "controller": self.controller,
            "seabed": self.seabed,
            "spread": self.spread,
            "parameters": list(MC_PARAMETERS),
            "variance": "sample variance (ddof = 1) over the runs with finite metrics",
            "altitude_min": _stats([r["altitude_min"] for r in self.per_run])["min"],
            "theta_max_deg": _stats([r["theta_max_deg"] for r in self.per_run])["max"],
            "not_converged": [i for i, c in enumerate(conv) if not c],
            "workers": self.workers,
            "backend": self.backend,
            "wall_s": round(self.wall_s, 3),
            "warnings": list(self.warnings),
        }
        if self.backend == "dask":
            out["dask_address"] = self.dask_address
        cleaned: dict[str, Any] = clean(out)
        return cleaned


def monte_carlo(cfg: Config, seabed: Seabed | str, runs: int = 100, seed: int = 3,
                controller: str = "regulator", options: SimOptions | None = None, *,
                design: Any = None, workers: int | None = None, spread: float = 0.2,
                progress: bool | None = None, dask: str | None = None) -> MonteCarloResult:
    """``runs`` C-core runs with perturbed vehicle parameters (paper, Table 4).

    The controller is designed once for the nominal vehicle; each run's plant
    uses :func:`perturbed_vehicles` and its own noise seed (from
    ``SeedSequence(seed)``). Runs are spread over ``workers`` processes
    (default: all cores). ``progress``: a bar on stderr (default: when stderr
    is a terminal).

    ``dask``: the address of a dask.distributed scheduler (e.g.
    ``tcp://127.0.0.1:8786``). The same chunks of runs are then submitted to
    that cluster instead (``workers`` is ignored; the result's ``workers`` is
    the cluster's worker count). Each worker compiles the C core from the
    controller's sources, so the results equal the local ones for the same
    seed.

    Raises
    ------
    ConfigError
        Bad ``runs``, ``workers``, ``spread`` or ``dask`` address.
    SimulationError
        dask not installed, the scheduler unreachable (after
        :data:`DASK_TIMEOUT_S`), or a run failed.
    """
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ConfigError("runs", f"must be an integer >= 1, got {runs!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ConfigError("workers", f"must be an integer >= 1, got {workers!r}")
    if not (isinstance(spread, int | float) and 0.0 <= spread < 1.0):
        raise ConfigError("spread", f"must be in [0, 1), got {spread!r}")
    address = check_dask_address(dask) if dask is not None else None
    o = options or SimOptions()
    o = dataclasses.replace(o, log_dt=None)
    sb = _resolve(seabed)
    t0 = time.perf_counter()
    setup = make_controller(controller, cfg, design, need_c=True,
                            sensor=flown_sensors(cfg, o))
    # with dask the workers compile the core themselves (they may be elsewhere)
    lib = str(build_core(setup.regulator_files)) if address is None else ""
    vehicles = perturbed_vehicles(cfg.vehicle, runs, seed, spread)
    seeds = np.random.SeedSequence(seed).generate_state(runs)
    specs = [build_spec(cfg, sb, controller,
                        dataclasses.replace(o, vehicle=v, seed=int(seeds[i])), setup.params)
             for i, v in enumerate(vehicles)]
    warnings = run_warnings(cfg, sb, specs[0])
    tol = o.converge_tol if o.converge_tol is not None else 0.5 * cfg.mission.h_d
    from tqdm import tqdm  # only for a campaign (not at import)

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=runs, desc="montecarlo", unit="run", disable=not show, file=sys.stderr,
               leave=True)
    results: dict[int, dict[str, Any]] = {}

    def make_tasks(head: tuple[Any, ...], n_workers: int) -> list[tuple[Any, ...]]:
        chunk = max(1, min(5, runs // (4 * n_workers) or 1))
        return [(*head, [(i, specs[i]) for i in range(a, min(a + chunk, runs))], tol)
                for a in range(0, runs, chunk)]

    if address is not None:
        head = (setup.regulator_files, _core_sha())
        with bar:
            results, n_workers = _run_dask(address, lambda n: make_tasks(head, n), runs,
                                           bar.update)
        per_run = [results[i] for i in range(runs)]
        return MonteCarloResult(runs, seed, controller, sb.name, spread, n_workers,
                                time.perf_counter() - t0, per_run, vehicles,
                                backend="dask", dask_address=address, warnings=warnings,
                                sensor=specs[0].sensor)
    n_workers = min(workers or os.cpu_count() or 1, runs)
    tasks = make_tasks((lib,), n_workers)
    if n_workers == 1:
        for task in tasks:
            for i, m in _mc_worker(task):
                results[i] = m
            bar.update(len(results) - bar.n)
    else:
        with cf.ProcessPoolExecutor(max_workers=n_workers) as ex:
            futures = [ex.submit(_mc_worker, task) for task in tasks]
            for fut in cf.as_completed(futures):
                for i, m in fut.result():
                    results[i] = m
                bar.update(len(results) - bar.n)
    bar.close()
    per_run = [results[i] for i in range(runs)]
    return MonteCarloResult(runs, seed, controller, sb.name, spread, n_workers,
                            time.perf_counter() - t0, per_run, vehicles, warnings=warnings,
                            sensor=specs[0].sensor)
