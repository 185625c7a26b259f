"""The files of ``bottomfollow tune``: ``config.toml``, ``tune.json``, ``report.md`` and PNGs.

:func:`tune_files` renders a :class:`~bottomfollow.designer.tune.TuneResult`; nothing is
written here (the CLI writes the folder, :mod:`bottomfollow.designer.outdir`). The
files depend only on the inputs (survey, base configuration, options): no date, no wall
time, no host, no backend, so the same inputs give byte-identical files, locally or on a
dask cluster.

Every sentence of the report that judges a result is computed by a ``verdict_*``
function of :mod:`.verdicts` from the numbers beside it and states its rule; a negative verdict
contains the word ``NOT``.


Modules: :mod:`.verdicts` (the rules), :mod:`.figures` (the PNGs), :mod:`.files`
(``config.toml``, ``tune.json``, ``report.md`` and :func:`tune_files`).
"""

from .files import config_file, report_md, tune_files, tune_json
from .verdicts import (
    WIN_TARGET,
    beats,
    count_wins,
    verdict_contact,
    verdict_pitch,
    verdict_wins_both,
)

__all__ = ["WIN_TARGET", "beats", "config_file", "count_wins", "report_md", "tune_files",
           "tune_json", "verdict_contact", "verdict_pitch", "verdict_wins_both"]
