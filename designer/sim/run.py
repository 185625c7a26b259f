"""One closed-loop run: :func:`simulate`, the front door of the simulator."""

from __future__ import annotations

import math
import time
from typing import Any

from ..config import Config, ConfigError
from ..seabed import Seabed, resolve_seabed
from .controllers import ControllerSetup, make_controller
from .core import build_core, run_c
from .layout import LOG_COLUMNS, P
from .loop import run_python
from .metrics import SimResult, finish_metrics
from .runspec import RunSpec, build_spec, flown_sensors
from .scenario import BACKENDS, Plant, SimOptions, SimulationError

# ----------------------------------------------------------- front door


def _resolve(seabed: Seabed | str) -> Seabed:
    return seabed if isinstance(seabed, Seabed) else resolve_seabed(seabed)


def run_warnings(cfg: Config, sb: Seabed, spec: RunSpec) -> list[str]:
    """Warnings about a run that will not mean what the user may think (seabed too short,
    the sinusoid flown with a design that cannot follow it)."""
    out = []
    t_f = spec.P[P["n_ctrl"]] * spec.P[P["dt_plant"]] * spec.P[P["n_sub"]]
    reach = float(spec.P[P["x0"]]) + cfg.mission.V_d * t_f
    if sb.analytic is None and reach > sb.length:
        out.append(f"the run covers about {reach:.0f} m but seabed {sb.name!r} is "
                   f"{sb.length:.0f} m long: its last depth is held beyond the end")
    if sb.analytic == "sinusoid":
        ratio = cfg.exo.T_x * 0.2 / (2.0 * math.pi)
        if abs(ratio - round(ratio)) > 1e-6 or cfg.limits.theta_max_deg < 50.0:
            out.append(f"the sinusoid (0.2 rad/m, slopes up to 45 deg) is not a harmonic of "
                       f"T_x = {cfg.exo.T_x:g} m or needs more than the "
                       f"{cfg.limits.theta_max_deg:g} deg pitch envelope; use "
                       "examples/paper_sinusoid.toml (design notes, item 3)")
    return out


def simulate(cfg: Config, seabed: Seabed | str, controller: str = "regulator",
             options: SimOptions | None = None, *, design: Any = None,
             backend: str = "auto", setup: ControllerSetup | None = None) -> SimResult:
    """One closed-loop run; see the module docstring for the model and metrics.

    Parameters
    ----------
    cfg : Config
        Configuration (vehicle, mission, limits, sampling, autopilot).
    seabed : Seabed or str
        A seabed, or a specification for :func:`designer.seabed.resolve_seabed`.
    controller : str
        ``regulator``, ``simple`` or ``pid``.
    options : SimOptions
        Run options (default: 1000 s, nominal).
    design : Design, optional
        The design (needed for ``regulator``; computed from ``cfg`` if absent).
    backend : str
        ``c``, ``python``, or ``auto`` (C; Python if the C path is unavailable,
        with a warning).
    setup : ControllerSetup, optional
        A prepared controller (saves regenerating it across runs).

    Raises
    ------
    ConfigError, SeabedError
        Bad input. :class:`SimulationError`: the run cannot be done.
    """
    if backend not in BACKENDS:
        raise ConfigError("backend", f"unknown backend {backend!r}; choose one of "
                          + ", ".join(BACKENDS))
    o = options or SimOptions()
    plant = Plant.parse(o.plant)
    if plant is Plant.SIXDOF and backend == "python":
        raise ConfigError("--backend", "the 6-DOF plant runs on the C back end only; use "
                          "--backend c (or auto) with --plant 6dof")
    sb = _resolve(seabed)
    t0 = time.perf_counter()
    warnings: list[str] = []
    flown = flown_sensors(cfg, o)
    if setup is None and plant is Plant.SIXDOF:
        setup = make_controller(controller, cfg, design, need_c=True, sensor=flown)
    if setup is None:
        try:
            setup = make_controller(controller, cfg, design, need_c=backend != "python",
                                    sensor=flown)
        except SimulationError as exc:
            if backend != "auto":
                raise
            setup = make_controller(controller, cfg, design, need_c=False, sensor=flown)
            warnings.append(f"C back end unavailable ({exc}); using the Python loop")
            backend = "python"
    elif setup.name != controller:
        raise ConfigError("controller", f"setup is for {setup.name!r}, not {controller!r}")
    spec = build_spec(cfg, sb, controller, o, setup.params)
    warnings += run_warnings(cfg, sb, spec)
    used = backend
    if backend in ("auto", "c"):
        try:
            lib = build_core(setup.regulator_files)
            Mv, log = run_c(spec, lib)
            used = "c"
        except SimulationError as exc:
            if backend == "c" or plant is Plant.SIXDOF:
                raise
            warnings.append(f"C back end unavailable ({exc}); using the Python loop")
            used = "python"
    if used == "python":
        Mv, log = run_python(spec, setup.factory())
    tol = o.converge_tol if o.converge_tol is not None else 0.5 * cfg.mission.h_d
    metrics = finish_metrics(Mv, spec, tol)
    z0 = float(spec.P[P["z0"]])
    logd = {c: log[:, i].copy() for i, c in enumerate(LOG_COLUMNS)}
    return SimResult(metrics, logd, controller, used, sb.name, z0,
                     time.perf_counter() - t0, warnings, plant=str(plant), sensor=spec.sensor)
