"""Design for a surveyed area: choose the exo-system by simulation (issue 13, items 3-4).

:func:`~.stages.tune` reads a survey grid, draws seeded random straight cuts through its covered
cells, analyses the *training* cuts (:mod:`.seabed.analysis`: along-track spectrum,
followable band, ranked ``(T_x, N, amplitude, half_width)`` candidates), turns every
candidate into a configuration (the base configuration with ``[exo] N, T_x, amplitude``
and ``[collocation] half_width`` replaced), designs each one, flies every design over the
training cuts, ranks the designs by a stated criterion and reports the chosen one on the
*held-out* cuts against the ``simple`` and ``pid`` baselines. Nothing is written here
(:mod:`bottomfollow.designer.report.tune` renders the files).

Rules (each is recorded in ``tune.json``):

* Cuts: ``train_cuts + test_cuts`` cuts of one seeded draw (:func:`survey_cuts`, seed
  ``seed``); the first ``train_cuts`` train, the others are held out. They are different
  draws (start point and heading), not necessarily spatially apart. Cut length: ``cut_length_m``
  or ``ceil(CUT_MARGIN V_d t_final)`` m, so the track a run covers fits in the cut.
* Sensor: the runs fly the echo sounder ``sensor`` (default: the base's ``[sensor]``
  if it is not ``ideal``, else :data:`DEFAULT_SENSOR`), and every candidate, the base
  included, carries it in its ``[sensor]`` section, so the design knows its instrument.
* Runs: the disturbed scenario (:meth:`Scenario.from_config` of the base configuration),
  the echo sounder ``sensor``, ``t_final`` seconds, window ``[T_SS_FRACTION t_final,
  t_final]``, each run starting at the target depth ``z_s(0) - h_d`` (the capture is not
  what is tuned). Cut ``i`` has its own noise seed (``SeedSequence(seed)``), the same for
  every controller flown over it (common random numbers).
* The candidates are the survey analysis' ranked proposals, each with every seabed
  observer of ``observer_scales`` (the base's ``gains.L2_poles`` times the factor; labels
  ``c1``, ``c1-x0.5``, ...), each with the base's slope process (``seabed.slope_walk``,
  the slope tracker) and, when the base has one, without it (label suffix ``-exo``: the
  law's slope from the exo-state, which a seabed of sand waves, the harmonics' own,
  needs; design notes, item 15), each with the whole ``[seabed]`` model fitted to the
  training cuts' spectrum for its N and T_x (``docs/seabed-model.md``; when the fit has
  no slope process the two are one design, flown once as ``-exo``),
  each with the echo sounder mounted at every angle of ``mounts_deg``
  (``sensor.mount_deg``, label suffix ``-m20``; the plant flies that mount too: a
  forward beam sees the seabed ahead, design notes, item 17), and, first, the base
  configuration itself (label ``base``; flown as well at every other mount,
  ``base-m20``),
  so the tuned design is compared with the design one would otherwise use. When ``N``
  differs from the base's, ``gains.L2_poles`` is extended with the spacing of its first
  two poles (``2N + 1`` poles); a base without
  ``L2_poles`` (Table 2's ``L2`` is for ``N = 1``) cannot change ``N`` and such a
  candidate is reported as not designed.
* Criterion: a statistic of ``e_ss_inf`` over the training cuts (:class:`Criterion`,
  default the 95th percentile, linear interpolation); a run that diverged counts as
  ``inf``. A candidate is *feasible* when no training run comes closer to the seabed than
  ``min_altitude_m`` (``altitude_min``) and none pitches beyond the pitch budget
  (``theta_max_deg``). Ranking: feasible first, then by the criterion, then by candidate
  order; candidates that could not be designed come last.
* Baselines: ``pid`` is tuned on the same training cuts, seeds and runs
  (:func:`.sim.pid_search.search_pid`, as many candidates as regulator designs were
  flown: the same budget) and the held-out ``pid`` flies the gains found; ``simple`` is
  the paper's (the chosen design's ``K`` and ``L1``).
* Safety: only a feasible candidate is chosen; when none is, :func:`tune` raises
  :class:`NoSafeDesignError` (the CLI exits 1 and writes nothing). The held-out cuts
  check the choice and never change it (choosing on them would tune on them):
  ``TuneResult.held_out_clear`` says whether the chosen design kept ``min_altitude_m``
  on every held-out cut; when it did not, the CLI writes the report without a
  ``config.toml`` and exits 1.

The stages are :mod:`.stages` (plan, design, fly, choose), the options and results
:mod:`.options`, the candidate configurations :mod:`.configs`, the runs :mod:`.runs`.
"""

from .configs import candidate_toml, config_toml, file_sha256, with_flown_sensor
from .options import (
    BASE_KEY,
    BASELINES,
    CUT_MARGIN,
    DEFAULT_SENSOR,
    MIN_ALTITUDE_M,
    T_SS_FRACTION,
    CandidateResult,
    Criterion,
    TuneError,
    TuneOptions,
    TuneResult,
)
from .stages import (
    NoSafeDesignError,
    TunePlan,
    choose,
    design_candidates,
    fly_held_out,
    fly_training,
    plan_tune,
    tune,
)

__all__ = [
    "BASELINES", "BASE_KEY", "CUT_MARGIN", "DEFAULT_SENSOR", "MIN_ALTITUDE_M", "T_SS_FRACTION",
    "CandidateResult", "Criterion", "NoSafeDesignError", "TuneError", "TuneOptions",
    "TunePlan", "TuneResult", "candidate_toml", "choose", "config_toml", "design_candidates",
    "file_sha256", "fly_held_out", "fly_training", "plan_tune", "tune", "with_flown_sensor",
]
