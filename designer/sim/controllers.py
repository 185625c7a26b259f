"""Controllers prepared for either back end (:class:`ControllerSetup`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Config, ConfigError
from ..controller import baselines as ctl
from ..controller.emit import render_controller
from ..controller.params import controller_params
from ..controller.reference import ReferenceController
from ..design import Design, run_design
from ..design.gains import design_gains
from ..instruments import Sensors, from_config, resolve
from ..model import build_model
from .scenario import CONTROLLERS

# -------------------------------------------------------- controllers


@dataclass
class ControllerSetup:
    """A controller ready for either back end.

    ``params`` is the flat C parameter vector (empty for the regulator, whose
    parameters are compiled into ``bf_controller.c``); ``factory`` makes a fresh
    Python controller object; ``regulator_files`` holds the generated C sources.
    """

    name: str
    params: np.ndarray
    factory: Callable[[], Any]
    regulator_files: dict[str, str] | None = None


def _gains(cfg: Config, design: Any) -> tuple[np.ndarray, np.ndarray]:
    if design is not None:
        return np.asarray(design.gains.K), np.asarray(design.gains.L1)
    g = design_gains(cfg, build_model(cfg))
    return np.asarray(g.K), np.asarray(g.L1)


def regulator_sources(design: Design) -> dict[str, str]:
    """``bf_controller.h/.c`` generated for ``design`` (:mod:`..controller.emit`)."""
    files = render_controller(design)
    return {n: files[n] for n in ("bf_controller.h", "bf_controller.c")}


def make_controller(name: str, cfg: Config, design: Any = None, *,
                    need_c: bool = True, pid_tuning: ctl.PIDTuning | None = None,
                    sensor: Sensors | str | None = None) -> ControllerSetup:
    """Prepare controller ``name`` (``regulator``, ``simple`` or ``pid``).

    ``design`` (a :class:`designer.design.Design`) is required for
    ``regulator``; for the baselines only its gains are used (computed from
    ``cfg`` if it is ``None``). ``sensor`` is the instrument the run flies
    (``None``: the configuration's ``[sensor]``): both baselines take its maximum
    range for their validity rule (:func:`..controller.baselines.range_valid`),
    ``pid`` its filter's noise, and, unless ``pid_tuning`` is given, its preset's
    tuned gains (:func:`..controller.baselines.tuned_pid`).

    Raises
    ------
    ConfigError
        Unknown controller name.
    """
    if name not in CONTROLLERS:
        raise ConfigError("controller", f"unknown controller {name!r}; choose one of "
                          + ", ".join(CONTROLLERS))
    if name == "simple":
        K, L1 = _gains(cfg, design)
        sp = ctl.simple_params(cfg, K, L1, from_config(cfg) if sensor is None
                               else resolve(sensor))
        return ControllerSetup(name, ctl.simple_param_vector(sp),
                               lambda: ctl.SimpleController(sp))
    if name == "pid":
        flown = from_config(cfg) if sensor is None else resolve(sensor)
        pp = ctl.pid_params(cfg, pid_tuning or ctl.tuned_pid(flown), flown)
        return ControllerSetup(name, ctl.pid_param_vector(pp), lambda: ctl.PIDController(pp))
    if design is None:
        design = run_design(cfg)
    files = regulator_sources(design) if need_c else None
    params = controller_params(design)

    def factory() -> Any:
        return ReferenceController(params)

    return ControllerSetup(name, np.zeros(0), factory, files)
