"""Reproduce the paper's Tables 2-4 and Figs. 2-5 (``bottomfollow paper``).

:func:`paper_files` runs the designs, simulations and Monte Carlo studies and
returns every output file (``report.md``, ``tables.json`` and the PNG
figures) as a ``{name: str | bytes}`` dict; nothing is written here (the CLI
writes the folder atomically).

The package is cut on its seams: :mod:`.runs` (the configurations, the rows
and the simulations), :mod:`.verdicts` (the judgements, their thresholds and
the paper's numbers), :mod:`.tables`, :mod:`.figures`, :mod:`.markdown` (the
report's assembly) and :mod:`.driver` (:func:`paper_files`). Every public name
is re-exported here.

Choices (see the project's design notes, ``docs/design-notes.md``):

* The configurations are the shipped examples of the package
  ``bottomfollow.examples`` (:func:`example_config`; a missing one is a
  :class:`~bottomfollow.designer.config.ConfigError`, never a silent default):
  ``paper_sinusoid.toml`` (``N = 1``, ``T_x = 2 pi / 0.2``, design notes,
  item 3) for the sinusoid, ``paper_real.toml`` (``T_x = 100``, Table 2 gains)
  and ``real_seabed.toml`` (the same with the seabed observer poles placed,
  ``gains.L2_poles``) for the real transects. Every table row names the
  configuration it ran.
* ``e_ss_2 = sqrt(int e^2 dt)`` over ``[t_ss, t_f]`` (design notes, item 12); the
  RMS is reported beside it.
* Every sentence of the report that judges a result is built by one of the
  ``verdict_*`` functions of :mod:`.verdicts` from the numbers it sits beside,
  and states the rule (threshold) it applies. A negative verdict always
  contains the word ``NOT``.
* The paper's Table 3/4 numbers appear only beside the cases the paper ran:
  the sinusoid, and its real seabed (Azores), which is not available here and
  gets rows of its own.
* Fig. 3's closed-loop curve is the seabed observer's output ``F eta2``
  (``bf_seabed_estimate``, log column ``z_s_est``).
"""

from .driver import paper_files
from .figures import fig2, fig3, fig4, fig4_start, fig5
from .markdown import report_md, summary_md
from .runs import (
    CONTROLLERS,
    EXAMPLE_NAMES,
    PLACED,
    ROWS,
    T_FINAL,
    TABLE2_ROW,
    config_label,
    describe_config,
    example_config,
)
from .tables import survey_table, table2, table3, table4, table_6dof, table_sensor
from .verdicts import (
    AZORES,
    CLOSE_ABS_M,
    CLOSE_REL,
    CREST_MAX,
    EIG_REL_TOL,
    ORACLE_EIG_A_K,
    ORACLE_EIG_A_L,
    PAPER_T3,
    PAPER_T4,
    RESIDUAL_TARGET,
    SETTLE_FRAC_HD,
    SIMPLE_REL_TOL,
    SINUSOID_TOL_M,
    WIN_FACTOR,
    Verdict,
    settle_time,
    verdict_agreement,
    verdict_at_most,
    verdict_close,
    verdict_converged,
    verdict_eigenvalues,
    verdict_settles,
    verdict_smooth,
    verdict_wins,
)

__all__ = [
    "AZORES", "CLOSE_ABS_M", "CLOSE_REL", "CONTROLLERS", "CREST_MAX", "EIG_REL_TOL",
    "EXAMPLE_NAMES", "ORACLE_EIG_A_K", "ORACLE_EIG_A_L", "PAPER_T3", "PAPER_T4", "PLACED",
    "RESIDUAL_TARGET", "ROWS", "SETTLE_FRAC_HD", "SIMPLE_REL_TOL", "SINUSOID_TOL_M",
    "TABLE2_ROW", "T_FINAL", "WIN_FACTOR", "Verdict", "config_label", "describe_config",
    "example_config", "fig2", "fig3", "fig4", "fig4_start", "fig5", "paper_files", "report_md",
    "settle_time", "summary_md", "survey_table", "table2", "table3", "table4", "table_6dof",
    "table_sensor", "verdict_agreement", "verdict_at_most", "verdict_close",
    "verdict_converged", "verdict_eigenvalues", "verdict_settles", "verdict_smooth",
    "verdict_wins",
]
