"""The designs and runs of ``bottomfollow tune``: worker processes, the C core, dask."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..config import ConfigError
from ..sim.core import _mc_worker, build_core
from ..sim.dask import _core_sha, _run_dask
from ..sim.runspec import RunSpec
from ..strictjson import clean
from .configs import _parse_toml
from .options import METRIC_KEYS

_Designed = tuple[dict[str, str] | None, dict[str, Any], str]


def _design_worker(item: tuple[tuple[str, ...], str]) -> list[_Designed]:
    """Design the candidates of ``item``'s texts, which differ only in ``[seabed]`` (the
    slope process, and so the slope tracker, on and off) and ``sensor.mount_deg``, so that
    the regulator is designed once: for each ``(C sources or None, design figures,
    error or "")``."""
    from ..controller.emit import render_controller
    from ..design import run_design
    from ..design.clearance import clearance_params
    from ..regulator import RegulatorError

    texts, name = item
    try:
        cfgs = [_parse_toml(text, name) for text in texts]
        design = run_design(cfgs[0])
    except (ConfigError, RegulatorError, ArithmeticError, ValueError) as exc:
        return [(None, {}, " ".join(str(exc).split()))] * len(texts)
    j = design.to_json()
    reg = j["regulator"]
    summary = {k: reg.get(k) for k in ("method", "n_points", "residual_collocation",
                                       "residual_test", "solver")}
    summary["lambda_critical"] = j["stability"].get("lambda_critical")
    out: list[_Designed] = []
    for cfg in cfgs:
        # the clearance layer's look-ahead depends on the mount: each variant's own
        clr = clearance_params(cfg, cfg.sampling.dt_control)
        files = render_controller(dataclasses.replace(design, cfg=cfg, clearance=clr))
        out.append(({n: files[n] for n in ("bf_controller.h", "bf_controller.c")},
                    dict(summary), ""))
    return out


@dataclass(frozen=True)
class _Job:
    """Runs that share one controller build: ``files`` (None: no regulator) and specs."""

    files: dict[str, str] | None
    items: list[tuple[int, RunSpec]]


def _run_jobs(jobs: Sequence[_Job], tol: float, workers: int, dask: str | None,
              tick: Callable[[int], None]) -> dict[int, dict[str, Any]]:
    """Run every spec of ``jobs`` (C core), locally on ``workers`` processes or on dask."""
    total = sum(len(j.items) for j in jobs)

    def chunks(items: list[tuple[int, RunSpec]], n: int) -> list[list[tuple[int, RunSpec]]]:
        size = max(1, min(5, total // (4 * n) or 1))
        return [items[a:a + size] for a in range(0, len(items), size)]

    if dask is not None:
        sha = _core_sha()

        def make_tasks(n_workers: int) -> list[tuple[Any, ...]]:
            return [(j.files, sha, c, tol) for j in jobs for c in chunks(j.items, n_workers)]

        remote, _ = _run_dask(dask, make_tasks, total, tick)
        return remote
    libs = [str(build_core(j.files)) for j in jobs]
    tasks = [(lib, c, tol) for lib, j in zip(libs, jobs, strict=True)
             for c in chunks(j.items, workers)]
    results: dict[int, dict[str, Any]] = {}
    if not tasks:
        return results
    if workers <= 1:
        for t in tasks:
            got = _mc_worker(t)
            results.update(got)
            tick(len(got))
        return results
    with cf.ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as ex:
        for fut in cf.as_completed([ex.submit(_mc_worker, t) for t in tasks]):
            got = fut.result()
            results.update(got)
            tick(len(got))
    return results


def _keep(m: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = clean({k: m[k] for k in METRIC_KEYS})
    return out


def _feasibility(per_cut: Sequence[Mapping[str, Any]], min_alt: float, budget: float
                 ) -> tuple[bool, str]:
    why = []
    alts = [m["altitude_min"] for m in per_cut]
    if any(a is None or a < min_alt for a in alts):
        n = sum(1 for a in alts if a is None or a < min_alt)
        why.append(f"altitude below {min_alt:g} m on {n} of {len(alts)} training cuts")
    pitch = [m["theta_max_deg"] for m in per_cut]
    if any(p is None or p > budget for p in pitch):
        n = sum(1 for p in pitch if p is None or p > budget)
        why.append(f"pitch above the {budget:g} deg budget on {n} of {len(pitch)} training cuts")
    return not why, "; ".join(why)


