"""The runs of ``bottomfollow paper``: its configurations, rows and simulations.

The configurations are the shipped examples of the package
``bottomfollow.examples`` (:func:`example_config`; a missing one is a
:class:`~bottomfollow.designer.config.ConfigError`, never a silent default);
every table row names the configuration it ran (:func:`config_label`).
"""

from __future__ import annotations

import functools
import importlib.resources
import tomllib
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...config import (
    TABLE2_K,
    TABLE2_L1,
    TABLE2_L2,
    Config,
    ConfigError,
    GainMode,
    from_dict,
)
from ...design import Design
from ...seabed import (
    Seabed,
    bathymetry_dir,
    load_grid,
    random_transects,
)
from ...sim import SimOptions, SimResult, simulate

#: The shipped example configurations :func:`paper_files` uses (keys of ``configs``).
EXAMPLE_NAMES = ("paper_sinusoid", "paper_real", "real_seabed")

CONTROLLERS = ("regulator", "simple", "pid")
T_FINAL = 1000.0

#: Table 3b's random Monterey cuts: their length (m) and the seed they are drawn with,
#: a report seed (``REPORT_SEEDS[0]`` of ``benchmarks/seeds.py``, which no default was
#: chosen on; ``tests/test_seed_protocol.py`` checks it is one). Its 16 cuts are the
#: ones ``python -m benchmarks.sensor_table`` reports for that seed. Before, the
#: tuning seed 5, the draw the slope tracker's gains were chosen on.
SURVEY_LENGTH_M = 600.0
SURVEY_SEED = 1001

#: Rows of Tables 3 and 4: label -> (controller, design key). ``paper`` is
#: the ``paper_real`` configuration (Table 2 gains), ``placed`` the
#: ``real_seabed`` one (the same with the seabed observer poles placed at -1,
#: -1.1, -1.2 1/s). ``simple`` and ``pid`` use K and L1 only, which both share.
ROWS = {
    "regulator (L2 placed)": ("regulator", "placed"),
    "regulator (Table 2)": ("regulator", "paper"),
    "simple": ("simple", "paper"),
    "pid": ("pid", "paper"),
}
PLACED = "regulator (L2 placed)"
TABLE2_ROW = "regulator (Table 2)"


@functools.cache
def example_config(name: str) -> Config:
    """A shipped example configuration, read from the package ``bottomfollow.examples``.

    Parameters
    ----------
    name : str
        Example name without suffix, e.g. ``"paper_real"``.

    Returns
    -------
    Config
        The validated configuration.

    Raises
    ------
    ConfigError
        If the example is not shipped (there is no fallback) or is invalid.
    """
    try:
        res = importlib.resources.files("bottomfollow.examples") / f"{name}.toml"
        text = res.read_text(encoding="utf-8")
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError, OSError) as exc:
        raise ConfigError("config", f"shipped example {name}.toml not found in the package "
                          f"bottomfollow.examples ({exc}); reinstall bottomfollow") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", f"shipped example {name}.toml is not valid TOML: "
                          f"{exc}") from None
    return from_dict(data, name=name)


def config_label(cfg: Config) -> str:
    """The configuration file a row ran: ``"<name>.toml"`` if ``cfg`` is that shipped example.

    A configuration that differs from the shipped file of its name (or has no
    shipped file) is labelled ``"<name> (in memory, not a shipped file)"``.
    """
    if cfg.name in EXAMPLE_NAMES:
        try:
            if example_config(cfg.name) == cfg:
                return f"{cfg.name}.toml"
        except ConfigError:
            pass
    return f"{cfg.name} (in memory, not a shipped file)"


def describe_config(cfg: Config) -> str:
    """One line on what a configuration is: file, ``N``, ``T_x`` and where ``L2`` comes from."""
    g = cfg.gains
    if g.L2_poles:
        l2 = "seabed observer poles placed at " + ", ".join(f"{p:g}" for p in g.L2_poles) \
            + " 1/s"
    elif g.mode == GainMode.GIVEN and g.L2 == TABLE2_L2:
        l2 = "Table 2 L2"
    else:
        l2 = f"L2 from gains.mode = {g.mode}"
    kl = ("Table 2 K, L1" if g.mode == GainMode.GIVEN and g.K == TABLE2_K
          and g.L1 == TABLE2_L1 else f"K, L1 from gains.mode = {g.mode}")
    return f"`{config_label(cfg)}` (N = {cfg.exo.N}, T_x = {cfg.exo.T_x:.4g} m, {kl}, {l2})"


def _configs(configs: Mapping[str, Config] | None) -> dict[str, Config]:
    given = dict(configs or {})
    unknown = sorted(set(given) - set(EXAMPLE_NAMES))
    if unknown:
        raise ConfigError("configs", f"unknown key(s) {', '.join(unknown)}; known: "
                          f"{', '.join(EXAMPLE_NAMES)}")
    return {n: given[n] if n in given else example_config(n) for n in EXAMPLE_NAMES}


def _sim(cfg: Config, sb: Seabed, ctrl: str, d: Design, **kw: Any) -> SimResult:
    opts = SimOptions(t_final=kw.pop("t_final", T_FINAL), log_dt=0.1, **kw)
    return simulate(cfg, sb, ctrl, opts, design=d, backend="c")


def _survey(cfgs: dict[str, Config], ds: dict[str, Design], count: int, length_m: float,
            seed: int) -> list[dict[str, Any]]:
    grid = load_grid(bathymetry_dir() / "monterey_canyon_grid.npz")
    rows = []
    for sb in random_transects(grid, count, length_m, seed):
        z0 = float(sb.depth_at(0.0)) - cfgs["paper"].mission.h_d - 5.0
        row: dict[str, Any] = {"name": sb.name, "source": sb.source,
                               "relief_m": float(np.ptp(sb.depth))}
        for label, (ctrl, key) in ROWS.items():
            row[label] = _sim(cfgs[key], sb, ctrl, ds[key], z0=z0).metrics["e_ss_inf"]
        rows.append(row)
    return rows
