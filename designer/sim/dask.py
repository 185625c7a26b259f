"""Monte Carlo on a dask.distributed cluster (``--dask ADDRESS``)."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from typing import Any

from ..config import ConfigError
from .core import _mc_worker, build_core, core_source
from .scenario import SimulationError


def _mc_dask_worker(task: tuple[Any, ...]) -> list[tuple[int, dict[str, Any]]]:
    """:func:`_mc_worker` for a dask worker, which may be on another machine.

    ``task`` carries the C sources of the controller (``regulator_files``, or
    ``None``) instead of a library path; the worker compiles the core itself
    (cached per source hash under its own :func:`cache_dir`, so every chunk
    after the first reuses it). It also carries the hash of the client's
    :func:`core_source`: a worker with another version of this package would
    read the run specs with another layout.
    """
    files, core_sha, items, tol = task
    if _core_sha() != core_sha:
        raise SimulationError("this dask worker has another version of bottomfollow (its "
                              "simulation core differs); install the same one on every worker")
    return _mc_worker((str(build_core(files)), items, tol))


def _core_sha() -> str:
    return hashlib.sha256(core_source().encode()).hexdigest()



#: The message when dask.distributed is missing.
DASK_MISSING = ("needs dask.distributed, a missing extra: "
                "pip install 'bottomfollow[dask]'")
#: Seconds to wait for the dask scheduler, and then for at least one worker.
DASK_TIMEOUT_S = 10.0


def check_dask_address(address: Any) -> str:
    """``address`` stripped, if distributed's own parser accepts it as ``SCHEME://HOST:PORT``.

    The scheme must be one of distributed's communication back ends
    (``distributed.comm.registry.backends``); for network schemes the host
    and port are parsed by ``distributed.comm.addressing.parse_host_port``.

    Raises
    ------
    ConfigError
        (field ``dask``) an empty address, or one without a known scheme, a
        host or a valid port.
        (field ``--dask``) dask.distributed is not installed (a missing extra: exit 2).
    """
    try:
        from distributed.comm.addressing import parse_address, parse_host_port
        from distributed.comm.registry import backends
    except ImportError:
        raise ConfigError("--dask", DASK_MISSING) from None
    if not isinstance(address, str) or not address.strip():
        raise ConfigError("dask", f"needs a scheduler address such as tcp://127.0.0.1:8786, "
                          f"got {address!r}")
    addr = address.strip()
    hint = "expected SCHEME://HOST:PORT such as tcp://127.0.0.1:8786"
    try:
        scheme, loc = parse_address(addr, strict=True)
    except ValueError:
        raise ConfigError("dask", f"{addr!r} has no scheme; {hint}") from None
    if scheme not in backends:
        raise ConfigError("dask", f"{addr!r}: unknown scheme {scheme!r} (one of "
                          + ", ".join(sorted(backends)) + ")")
    if scheme == "inproc":
        if not loc:
            raise ConfigError("dask", f"{addr!r}: no host; {hint}")
        return addr
    try:
        host, port = parse_host_port(loc)
    except ValueError:
        raise ConfigError("dask", f"{addr!r}: bad host or port; {hint}") from None
    if not host or not port:
        raise ConfigError("dask", f"{addr!r}: no host or port; {hint}")
    return addr


def _run_dask(address: str, make_tasks: Callable[[int], list[tuple[Any, ...]]], runs: int,
              tick: Callable[[int], None],
              worker: Callable[[tuple[Any, ...]], list[tuple[int, dict[str, Any]]]]
              = _mc_dask_worker) -> tuple[dict[int, dict[str, Any]], int]:
    """Run the Monte Carlo on the dask scheduler at ``address``.

    ``make_tasks(n_workers)`` gives the ``worker`` tasks (default
    :func:`_mc_dask_worker`; the safety campaign's is
    :func:`.campaign.campaign_worker`), chunked for the cluster's worker count.
    Returns the metrics by run index and the number of dask workers.
    """
    import importlib.util

    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SimulationError("--dask " + DASK_MISSING) from None
    try:
        client = Client(address, timeout=DASK_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SimulationError(f"cannot reach the dask scheduler at {address}: {why}") from None
    results: dict[int, dict[str, Any]] = {}
    try:
        try:
            client.wait_for_workers(1, timeout=DASK_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise SimulationError(f"the dask scheduler at {address} has no workers "
                                  f"(waited {DASK_TIMEOUT_S:g} s)") from exc
        n_workers = max(1, len(client.nthreads()))
        # a worker that cannot import ``bottomfollow.designer`` dies on its first task and
        # the campaign would hang: ask first, with a stdlib function
        found = client.run(importlib.util.find_spec, "bottomfollow.designer")
        cannot = [w for w, spec in found.items() if spec is None]
        if cannot:
            raise SimulationError(f"{len(cannot)} of the dask workers at {address} cannot import "
                                  f"the designer package (e.g. {cannot[0]}); install bottomfollow "
                                  "on every worker")
        futures = [client.submit(worker, task, pure=False)
                   for task in make_tasks(n_workers)]
        done = as_completed(futures, loop=client.loop)
        checked = no_workers_since = time.monotonic()
        while not done.is_empty():
            batch = done.next_batch(block=False)
            if not batch:
                time.sleep(0.02)
                now = time.monotonic()
                if now - checked > 1.0:  # every worker gone (crashed): fail, do not hang
                    checked = now
                    if client.nthreads():
                        no_workers_since = now
                    elif now - no_workers_since > DASK_TIMEOUT_S:
                        raise SimulationError(
                            f"all workers left the dask scheduler at {address} for more than "
                            f"{DASK_TIMEOUT_S:g} s with {runs - len(results)} runs to go (did "
                            "they crash? see the worker logs)")
                continue
            for fut in batch:
                try:
                    got = fut.result()
                except (SimulationError, KeyboardInterrupt):
                    raise
                except Exception as exc:  # a worker-side failure: one line, no traceback
                    msg = str(exc).splitlines()[0] if str(exc) else ""
                    raise SimulationError(f"a dask task failed on the cluster at {address}: "
                                          f"{type(exc).__name__}: {msg}") from None
                for i, m in got:
                    results[i] = m
                tick(len(got))
    finally:
        client.close()
    return results, n_workers
