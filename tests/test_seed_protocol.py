"""The seed protocol (issue 20, item 4; ``benchmarks/seeds.py``): tuning and report seeds
apart, and every figure the README reports drawn from report seeds."""

from __future__ import annotations

import inspect

from benchmarks import baselines_table, limits, safety, sensor_table, tune_baselines
from benchmarks.seeds import INPUT_SEEDS, REPORT_SEEDS, RETIRED_SEEDS, TUNING_SEEDS
from bottomfollow.designer.report.paper import runs as paper_runs


def test_the_seed_sets_are_disjoint() -> None:
    sets = {"tuning": set(TUNING_SEEDS), "report": set(REPORT_SEEDS),
            "retired": set(RETIRED_SEEDS), "input": set(INPUT_SEEDS.values())}
    names = list(sets)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not sets[a] & sets[b], (a, b, sets[a] & sets[b])


def test_paper_survey_draws_a_report_seed() -> None:
    """``bottomfollow paper``'s Table 3b (a README row) is drawn with a report seed."""
    assert paper_runs.SURVEY_SEED in REPORT_SEEDS


def test_reporting_benchmarks_default_to_report_seeds() -> None:
    # the safety campaign: its default --seed and its section of python -m benchmarks
    # (the parser is built inside main, so its source is what can be read)
    assert "default=REPORT_SEEDS[0]" in inspect.getsource(safety.main)
    assert "REPORT_SEEDS[0]" in inspect.getsource(safety.section)
    # the limits: every random cut and family member from a report seed
    for case in limits.cases():
        if case.seabed.startswith("cut:"):
            assert int(case.seabed.split(":")[1]) in REPORT_SEEDS, case
    assert len([c for c in limits.cases() if c.seabed.startswith("cut:")]) == len(REPORT_SEEDS)
    # the sensor table's cuts and the baselines table's noise seeds
    for fn in (sensor_table.disturbed, sensor_table.cut_safety):
        assert inspect.signature(fn).parameters["seeds"].default == REPORT_SEEDS
    assert "REPORT_SEEDS" in inspect.getsource(baselines_table.run)


def test_the_baselines_are_tuned_on_tuning_seeds() -> None:
    src = inspect.getsource(tune_baselines)
    assert "training_seabeds(TUNING_SEEDS" in src and "REPORT_SEEDS" not in src
