"""``python -m benchmarks``: a benchmark that crashes fails ``--strict`` (and so CI).

The runner's parts are replaced by stubs that give one figure each (or raise),
so that these tests take no time: what is checked is the runner's verdict.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import shlex
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _benchmarks() -> ModuleType:
    """The checkout's ``benchmarks`` package: importable when the tests run from the root
    folder (``python3 -m pytest``, as ``python -m benchmarks`` runs), else loaded from its
    folder (a bare ``pytest``), so that collecting this module never fails."""
    try:
        return importlib.import_module("benchmarks")
    except ImportError:
        spec = importlib.util.spec_from_file_location(
            "benchmarks", ROOT / "benchmarks" / "__init__.py",
            submodule_search_locations=[str(ROOT / "benchmarks")])
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules["benchmarks"] = mod
        spec.loader.exec_module(mod)
        return mod


_benchmarks()
runner = importlib.import_module("benchmarks.__main__")
common = importlib.import_module("benchmarks.common")
CRASH, PASS, Section = common.CRASH, common.PASS, common.Section


def _ok(name: str) -> Section:
    sec = Section(name)
    sec.add(f"{name} figure", "1.0 s", "< 2 s", PASS)
    return sec


@pytest.fixture
def stub_benchmarks(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """Every part of the quick run replaced by a passing stub; returns the stubs' table."""
    parts: dict[str, Any] = {
        "design": lambda Ns, designs, out: (designs.update({1: object()}), _ok("design"))[1],
        "grid": lambda out, quick: _ok("grid"),
        "c": lambda designs, quick, work: [_ok("C step N=1")],
        "simulation": lambda design, quick: _ok("simulation"),
        "cli": lambda quick: _ok("cli"),
        "safety": lambda quick, out: _ok("safety"),
    }
    monkeypatch.setattr(runner, "design_section",
                        lambda Ns, d, out: parts["design"](Ns, d, out))
    monkeypatch.setattr(runner.design_grid, "run", lambda out, quick: parts["grid"](out, quick))
    monkeypatch.setattr(runner, "c_sections", lambda d, q, w: parts["c"](d, q, w))
    monkeypatch.setattr(runner.simulation, "run", lambda d, quick: parts["simulation"](d, quick))
    monkeypatch.setattr(runner.cli_timing, "run_section", lambda quick: parts["cli"](quick))
    monkeypatch.setattr(runner.safety, "section", lambda quick, out: parts["safety"](quick, out))
    monkeypatch.setattr(runner, "machine_info", lambda: {
        "platform": "test", "cpu_model": "test", "cores": 2, "load_average_at_start": [0.0],
        "python": "3", "numpy": "2", "casadi": "3", "gcc": None, "clang": None,
        "valgrind": None})
    return parts


def _raise(*_args: Any, **_kw: Any) -> Section:
    raise ValueError("broken benchmark")


def test_all_pass_exit_0(stub_benchmarks: dict[str, Any], tmp_path: Path) -> None:
    assert runner.main(["--quick", "--strict", "--out", str(tmp_path)]) == 0


@pytest.mark.parametrize("part", ["design", "grid", "simulation", "cli", "safety"])
def test_crash_fails_strict(part: str, stub_benchmarks: dict[str, Any], tmp_path: Path,
                            capsys: pytest.CaptureFixture[str]) -> None:
    """A benchmark that raises is a CRASHED row: exit 1 under --strict, 0 without (reported)."""
    stub_benchmarks[part] = _raise
    assert runner.main(["--quick", "--strict", "--out", str(tmp_path)]) == 1
    out = capsys.readouterr()
    assert "broken benchmark" in out.out and CRASH in out.out
    assert "ValueError" in out.err  # the traceback
    j = json.loads((tmp_path / "results.json").read_text())
    assert any("broken benchmark" in r["value"] and r["status"] == CRASH
               for s in j["sections"].values() for r in s["rows"])
    assert runner.main(["--quick", "--out", str(tmp_path)]) == 0


def test_crash_inside_a_part_fails_strict(stub_benchmarks: dict[str, Any],
                                          tmp_path: Path) -> None:
    """A part that catches its own failure (a run of the simulation benchmark) still fails."""
    def sim_with_a_crashed_run(design: Any, quick: bool) -> Section:
        sec = _ok("simulation")
        sec.crash("Monte Carlo, 2 process(es)", RuntimeError("worker died"))
        return sec

    stub_benchmarks["simulation"] = sim_with_a_crashed_run
    assert runner.main(["--quick", "--strict", "--out", str(tmp_path)]) == 1


def test_a_missed_target_fails_strict_a_missed_time_only_strict_timing(
        stub_benchmarks: dict[str, Any], tmp_path: Path) -> None:
    """FAIL (a target of the code) fails --strict; SLOW (wall clock) only --strict-timing."""
    def slow_cli(quick: bool) -> Section:
        sec = Section("cli")
        sec.add("cli: wall time", "9 s", "< 1 s", common.timing_verdict(False))
        return sec

    def failing_c(designs: Any, quick: bool, work: Path) -> list[Section]:
        sec = Section("C step N=1")
        sec.add("instructions", "9,000", "<= 8,000", common.verdict(False))
        return [sec]

    stub_benchmarks["cli"] = slow_cli
    assert runner.main(["--quick", "--strict", "--out", str(tmp_path)]) == 0
    assert runner.main(["--quick", "--strict-timing", "--out", str(tmp_path)]) == 1
    assert json.loads((tmp_path / "results.json").read_text())["slow"] == ["cli: cli: wall time"]
    stub_benchmarks["c"] = failing_c
    assert runner.main(["--quick", "--strict", "--out", str(tmp_path)]) == 1


def test_ci_runs_the_quick_benchmarks_strict() -> None:
    """``.ci/run`` runs the quick benchmarks with ``--strict`` (under ``set -e``)."""
    text = (ROOT / ".ci" / "run").read_text()
    assert "set -euo pipefail" in text
    cmds = [shlex.split(ln) for ln in text.splitlines()
            if ln.strip().startswith("python3 -m benchmarks")]
    assert cmds and all({"--quick", "--strict"} <= set(c) for c in cmds), cmds


def test_readme_block_is_written_from_a_full_run_only(stub_benchmarks: dict[str, Any],
                                                      tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    """``--readme`` copies the last full run's table between the markers (nothing typed by
    hand) and refuses a --quick run, a missing run and a README without the markers."""
    readme = tmp_path / "README.md"
    text = f"before\n{runner.README_BEGIN}\nstale\n{runner.README_END}\nafter\n"
    readme.write_text(text)
    out = tmp_path / "res"
    assert runner.main(["--readme", str(readme), "--out", str(out)]) == 2   # no run yet
    assert runner.main(["--quick", "--out", str(out)]) == 0
    assert runner.main(["--readme", str(readme), "--out", str(out)]) == 2   # quick
    assert readme.read_text() == text
    monkeypatch.setattr(runner.blas_threads, "run_section", lambda: _ok("BLAS threads"))
    monkeypatch.setattr(runner.tune_timing, "run_section", lambda: _ok("tune"))
    assert runner.main(["--out", str(out)]) == 0   # a full run (of the stubs)
    assert runner.main(["--readme", str(readme), "--out", str(out)]) == 0
    got = readme.read_text()
    assert got.startswith("before\n") and got.endswith(f"{runner.README_END}\nafter\n")
    assert "stale" not in got and "design figure" in got and "# Benchmarks" not in got
    (tmp_path / "bare.md").write_text("no markers\n")
    assert runner.main(["--readme", str(tmp_path / "bare.md"), "--out", str(out)]) == 2
    assert "error:" in capsys.readouterr().err
