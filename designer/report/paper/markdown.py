"""The markdown of ``bottomfollow paper``: the summary and the assembly of ``report.md``.

The tables' and figures' own text comes from :mod:`.tables` and :mod:`.figures`
with their verdicts (:mod:`.verdicts`); this module only puts it together.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ...config import Config
from .runs import PLACED, T_FINAL, describe_config
from .verdicts import AZORES, PAPER_T3, Verdict, _cap, _f


def summary_md(verdicts: Mapping[str, Verdict], real_names: Sequence[str],
               survey: Mapping[str, Any]) -> str:
    """The report's summary: one clause per table, each computed from that table's verdicts.

    ``real_names`` are the real transects of Table 3 (``verdicts`` keys
    ``<name>_placed_vs_simple``, ...), ``survey`` the data of Table 3b.
    """
    def ok(key: str) -> bool:
        return verdicts[key].ok

    placed_both = [k for k in real_names
                   if ok(f"{k}_placed_vs_simple") and ok(f"{k}_placed_vs_pid")]
    t2_wins = [k for k in real_names if ok(f"{k}_table2_vs_simple")]
    return (
        "Summary (each clause is computed from the table it names, with the rule stated "
        "there): Table 2: the design "
        + ("reproduces" if ok("table2_eigenvalues") else "does NOT reproduce")
        + " the design notes, item 2 eigenvalues. Sinusoid (Table 3): the regulator "
        + ("reproduces" if ok("sinusoid_regulator") else "does NOT reproduce")
        + " the paper's e_inf of 0.08 m and "
        + ("wins" if ok("sinusoid_wins") else "does NOT win")
        + " against the simple controller. Real transects (Table 3): `regulator (Table 2)` "
        + (f"wins against the simple controller on {', '.join(t2_wins)}" if t2_wins
           else "does NOT win against the simple controller on any of them")
        + f"; `{PLACED}` "
        + (f"wins against both the simple controller and the PID altitude hold on "
           f"{', '.join(placed_both)}" if placed_both else
           "does NOT win against both the simple controller and the PID on any of them")
        + (f", NOT on {', '.join(k for k in real_names if k not in placed_both)}"
           if placed_both and len(placed_both) < len(real_names) else "")
        + f". Table 3b: `{PLACED}` has the smallest e_inf on {survey['wins'][PLACED]} of "
        f"{len(survey['rows'])} random cuts. Table 4: "
        + ("every Monte Carlo trajectory converges" if ok("table4_converged")
           else "some Monte Carlo trajectories do NOT converge") + ".")


def report_md(cfg_s: Config, cfg_real: Config, cfg_placed: Config, *, survey_count: int,
              wall: float, summary: str, tables_md: Sequence[str],
              captions: Sequence[str], verdicts: Mapping[str, Verdict],
              fig_e_inf: float) -> str:
    """``report.md``: the header, ``summary``, the tables' markdown and the figures.

    Parameters
    ----------
    cfg_s, cfg_real, cfg_placed : Config
        The sinusoid's configuration and the two of the real seabeds (Table 2 L2, placed).
    survey_count : int
        Random Monterey transects of Table 3b.
    wall : float
        Wall time of the whole run (s).
    summary : str
        :func:`summary_md`.
    tables_md : sequence of str
        The tables' markdown, in order.
    captions : sequence of str
        The captions of Figs. 2-5.
    verdicts : mapping
        Every verdict, by key (the figures' are quoted).
    fig_e_inf : float
        e_inf (m) of the run of Figs. 4 and 5.
    """
    cap2, cap3, cap4, cap5 = captions

    def vs(*keys: str) -> str:
        return " ".join(_cap(str(verdicts[k])) + "." for k in keys if k in verdicts)

    return "\n".join([
        "# Reproduction of the paper's results (`bottomfollow paper`)", "",
        "Paper: *Automatic Bottom-Following for Underwater Robotic Vehicles*, read with the "
        "design notes (docs/design-notes.md in the repository), cited as \"design notes, "
        "item N\". Configs (shipped examples of the package `bottomfollow.examples`; each "
        "table row names the one it ran): sinusoid " + describe_config(cfg_s)
        + "; real seabeds " + describe_config(cfg_real) + " and "
        + describe_config(cfg_placed) + ". Real seabeds: the shipped Bering Strait and "
        "Portsmouth Harbour transects, the Monterey canyon-flank transect (`monterey_flank`) "
        f"and {survey_count} random Monterey cuts (the paper's own seabed, near the Azores, "
        "is not available). C simulation core, plant 1 ms / control 10 ms / altimeter "
        f"100 ms, t_f = {T_FINAL:g} s. Total wall time {wall:.1f} s.", "",
        summary, "",
        *[line for md in tables_md for line in (md, "")],
        "## Fig. 2: trajectories on the sinusoid", "",
        "![Fig. 2](fig2_sinusoid_trajectories.png)", "", cap2 + " Agreement with the "
        "paper's Fig. 2 (which shows every trajectory converging to the target line): "
        + vs("fig2_converged", "fig2_follows"), "",
        "## Fig. 3: real seabed and its Fourier approximations", "",
        "![Fig. 3](fig3_fourier_seabed.png)", "",
        f"Monterey flank transect, x in [0, 400] m, T_x = {cfg_placed.exo.T_x:g} m. "
        + cap3 + " Agreement with the paper's Fig. 3 (closed loop significantly better "
        "than the open-loop fits): "
        + vs(*[k for k in verdicts if k.startswith("fig3_") and k.endswith("_vs_open")])
        + " Between the observers: " + vs("fig3_observers") + " The output error does "
        "not show the harmonic estimates (xi_1, xi_2) that drive pi and alpha_q; they are "
        "not logged.", "",
        "## Fig. 4: trajectory on the real transect", "",
        "![Fig. 4](fig4_real_trajectory.png)", "", cap4 + " Agreement with the paper's "
        "Fig. 4 (the vehicle follows the unknown bottom with a fairly small error): "
        + vs("fig4_settles"), "",
        "## Fig. 5: time evolution, t in [600, 1000] s", "",
        "![Fig. 5](fig5_time_evolution.png)", "", cap5 + " " + vs("fig5_q_ref")
        + f" The paper's real-seabed e_inf is {PAPER_T3['real']['regulator'][1]:.2f} m on "
        f"its own seabed ({AZORES}); ours is {_f(fig_e_inf)} m on a "
        "different seabed, so only the kind of behaviour can be compared.", "",
    ])
