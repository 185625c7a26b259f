"""The driver of ``bottomfollow paper``: :func:`paper_files` runs every stage in order.

Designs, Table 2, the Table 3 runs, the Table 3b survey, the Table 4 Monte
Carlo studies, the 6-DOF and sensor checks, the figures, then ``report.md``
(:mod:`.markdown`) and ``tables.json``. Nothing is written here.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Mapping
from typing import Any

from ...config import (
    DEFAULT_SENSOR,
    Config,
    GainMode,
)
from ...design import run_design
from ...seabed import (
    bering_transect,
    monterey_flank_transect,
    portsmouth_transect,
    sinusoid,
)
from ...sim import SimOptions, SimResult, monte_carlo
from .figures import fig2, fig3, fig4, fig4_start, fig5
from .markdown import report_md, summary_md
from .runs import (
    CONTROLLERS,
    PLACED,
    ROWS,
    SURVEY_LENGTH_M,
    SURVEY_SEED,
    T_FINAL,
    TABLE2_ROW,
    _configs,
    _sim,
    _survey,
    config_label,
    describe_config,
)
from .tables import survey_table, table2, table3, table4, table_6dof, table_sensor
from .verdicts import PAPER_T3, PAPER_T4, Verdict


def paper_files(runs: int = 100, seed: int = 3,
                progress: Callable[[str], None] | None = None,
                survey_count: int = 16,
                configs: Mapping[str, Config] | None = None,
                bars: bool = False) -> dict[str, str | bytes]:
    """Every output file of ``bottomfollow paper`` (nothing is written).

    Parameters
    ----------
    runs : int
        Monte Carlo runs per row of Table 4 (seed ``seed``).
    seed : int
        Monte Carlo seed.
    progress : callable, optional
        Called with one progress line per stage, and one per Monte Carlo row of
        Table 4 (starting with two spaces: the CLI shows those with ``-v``).
    survey_count : int
        Random Monterey transects in Table 3b.
    configs : mapping, optional
        Override of the shipped examples, keys ``"paper_sinusoid"``,
        ``"paper_real"``, ``"real_seabed"`` (a missing key uses the shipped
        file). Every table row names the configuration it used.
    bars : bool
        A progress bar per Monte Carlo row of Table 4 on stderr.

    Returns
    -------
    dict
        ``report.md``, ``tables.json`` and the four PNG figures.

    Raises
    ------
    ConfigError
        If a shipped example is missing or invalid, or ``configs`` has an
        unknown key.
    """
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if progress:
            item = "  " if msg.startswith("  ") else ""
            progress(f"{item}[{time.perf_counter() - t0:6.1f} s] {msg.strip()}")

    c = _configs(configs)
    cfg_s = c["paper_sinusoid"]
    cfgs = {"paper": c["paper_real"], "placed": c["real_seabed"]}
    labels = {k: config_label(v) for k, v in cfgs.items()}
    label_s = config_label(cfg_s)
    cfg_r = cfgs["paper"]
    cfg_l = dataclasses.replace(cfg_r, gains=dataclasses.replace(cfg_r.gains,
                                                                 mode=GainMode.LQR))
    say("designs")
    d_s, d_l = run_design(cfg_s), run_design(cfg_l)
    ds = {k: run_design(cc) for k, cc in cfgs.items()}
    sb_sin = sinusoid()
    real = {"bering": bering_transect(), "portsmouth": portsmouth_transect(),
            "monterey_flank": monterey_flank_transect()}
    files: dict[str, str | bytes] = {}
    verdicts: dict[str, Verdict] = {}
    t2, md2, v = table2(cfg_r, ds["paper"], d_l)
    verdicts.update(v)
    slow = min(ds["paper"].to_json()["eig_A_L"], key=lambda p: abs(p[0]))

    say("Table 3")
    sims: dict[str, dict[str, SimResult]] = {
        "sinusoid": {ctrl: _sim(cfg_s, sb_sin, ctrl, d_s) for ctrl in CONTROLLERS}}
    row_cfg: dict[str, dict[str, str]] = {"sinusoid": {ctrl: label_s for ctrl in CONTROLLERS}}
    for name, sb in real.items():
        sims[name] = {label: _sim(cfgs[key], sb, ctrl, ds[key])
                      for label, (ctrl, key) in ROWS.items()}
        row_cfg[name] = {label: labels[key] for label, (_, key) in ROWS.items()}
    t3, md3, v = table3(sims, row_cfg,
                        {PLACED: describe_config(cfgs["placed"]),
                         TABLE2_ROW: describe_config(cfgs["paper"])},
                        slow_tau_s=1.0 / abs(slow[0]) if slow[0] else None)
    verdicts.update(v)
    say(f"Table 3b ({survey_count} Monterey transects)")
    t3b, md3b, v = survey_table(_survey(cfgs, ds, survey_count, SURVEY_LENGTH_M, SURVEY_SEED),
                                SURVEY_LENGTH_M, SURVEY_SEED,
                                {label: labels[key] for label, (_, key) in ROWS.items()})
    verdicts.update(v)

    say(f"Table 4 ({runs} runs x 6)")
    mcs: dict[str, dict[str, dict[str, Any]]] = {}
    for name in ("bering", "monterey_flank"):
        mcs[name] = {}
        for label in (PLACED, TABLE2_ROW, "simple"):
            ctrl, key = ROWS[label]
            say(f"  Table 4: {name}, {label}, {runs} runs")
            mc = monte_carlo(cfgs[key], real[name], runs, seed, ctrl,
                             SimOptions(t_final=T_FINAL), design=ds[key],
                             progress=bars).to_json()
            mc["config"] = labels[key]
            mcs[name][label] = mc
    t4, md4, v = table4(mcs, runs, seed)
    verdicts.update(v)

    say("6-DOF check")
    t6, md6, v = table_6dof({
        "sinusoid": (cfg_s, d_s, sb_sin),
        f"bering, {cfgs['placed'].name}": (cfgs["placed"], ds["placed"], real["bering"]),
        f"monterey_flank, {cfgs['placed'].name}": (cfgs["placed"], ds["placed"],
                                                   real["monterey_flank"])})
    verdicts.update(v)

    say(f"echo sounder ({DEFAULT_SENSOR})")
    t7, md7, v = table_sensor({"sinusoid": (cfg_s, sb_sin),
                               "bering": (cfgs["placed"], real["bering"]),
                               "monterey_flank": (cfgs["placed"], real["monterey_flank"])},
                              DEFAULT_SENSOR)
    verdicts.update(v)

    say("figures")
    flank = real["monterey_flank"]
    png2, info2, cap2, v2 = fig2(cfg_s, d_s, sb_sin)
    png3, info3, cap3, v3 = fig3(cfgs["placed"], flank,
                                 {"L2 placed": sims["monterey_flank"][PLACED],
                                  "Table 2 L2": sims["monterey_flank"][TABLE2_ROW]},
                                 {"L2 placed": labels["placed"], "Table 2 L2": labels["paper"]})
    z4 = fig4_start(cfgs["placed"], flank)
    fig_run = _sim(cfgs["placed"], flank, "regulator", ds["placed"], z0=z4)
    png4, cap4, v4 = fig4(cfgs["placed"], flank, fig_run)
    png5, cap5, v5 = fig5(cfgs["placed"], fig_run)
    for vv in (v2, v3, v4, v5):
        verdicts.update(vv)
    files.update({"fig2_sinusoid_trajectories.png": png2, "fig3_fourier_seabed.png": png3,
                  "fig4_real_trajectory.png": png4, "fig5_time_evolution.png": png5})

    summary = summary_md(verdicts, list(real), t3b)
    wall = time.perf_counter() - t0
    files["report.md"] = report_md(cfg_s, cfgs["paper"], cfgs["placed"],
                                   survey_count=survey_count, wall=wall, summary=summary,
                                   tables_md=(md2, md3, md3b, md4, md6, md7),
                                   captions=(cap2, cap3, cap4, cap5), verdicts=verdicts,
                                   fig_e_inf=fig_run.metrics["e_ss_inf"])
    files["tables.json"] = json.dumps({
        "table2": t2, "table3": t3, "table3b": t3b, "table4": t4, "table_6dof": t6,
        "table_sensor": t7,
        "fig2": info2, "fig3": info3,
        "paper_azores": {"table3": PAPER_T3["real"], "table4": PAPER_T4,
                         "note": "the paper's real seabed (Azores) is not available here"},
        "configs": {"sinusoid": label_s, "paper": labels["paper"], "placed": labels["placed"]},
        "verdicts": {k: {"ok": vv.ok, "text": vv.text} for k, vv in verdicts.items()},
        "wall_s": round(wall, 2)}, indent=2, default=float) + "\n"
    say("done")
    return files
