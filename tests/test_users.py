"""What a new user ran into (issue 23): lost results, quiet failures, bad help texts.

Every CLI call is in-process (``main(argv)`` in a temporary folder). The ``--out`` table
runs sequences of commands into shared folders and checks after every step that no file
of another command and no input was deleted or changed. ``tune`` and ``paper`` are
replaced there by stand-ins that return their real file names (the table is about the
folders, not about their minutes of work); ``design`` is the real one.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from bottomfollow.designer.cli import main
from bottomfollow.designer.cli import tune as cli_tune
from bottomfollow.designer.config import load_config
from bottomfollow.designer.outdir import MANIFEST, OutputDirError, write_output_dir
from bottomfollow.designer.tune import config_toml

#: The module (``bottomfollow.designer.cli.main`` the attribute is the function).
cli_main = importlib.import_module("bottomfollow.designer.cli.main")


def strict_json(text: str) -> Any:
    """``json.loads`` that rejects NaN, Infinity and -Infinity (as strict parsers do)."""

    def bad(name: str) -> Any:
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=bad)


def one_line_error(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# --------------------------------------------------------------------------- --out table


#: The config.toml the tune stand-in writes: the paper's configuration, so design reads it.
TUNED_TOML = "# tuned (stand-in)\n" + config_toml(load_config("paper_real"))


def _fake_tune(survey: Any, base: Any, options: Any, **_kw: Any) -> Any:
    chosen = SimpleNamespace(label="base", N=1, T_x=100.0, half_width=10.0, score=0.3)
    return SimpleNamespace(chosen=chosen, sensor="imagenex852", held_out_clear=True,
                           test_runs={"regulator": [{"altitude_min": 4.9}]})


def _fake_tune_files(result: Any, command: str) -> dict[str, str | bytes]:
    return {"config.toml": TUNED_TOML, "tune.json": '{"stand-in": true}\n',
            "report.md": "# tune report\n", "survey_map.png": b"\x89PNG map",
            "spectrum.png": b"\x89PNG spectrum", "held_out_e_ss_inf.png": b"\x89PNG errors"}


def _fake_paper_files(**_kw: Any) -> dict[str, str | bytes]:
    return {"report.md": "# paper report\n", "tables.json": "{}\n",
            "fig2.png": b"\x89PNG 2", "fig3.png": b"\x89PNG 3"}


@pytest.fixture
def stand_ins(monkeypatch: pytest.MonkeyPatch) -> None:
    """tune and paper return their file names at once; design is real, computed once per
    configuration."""
    import bottomfollow.designer.report.paper as report_paper
    import bottomfollow.designer.report.tune as report_tune
    import bottomfollow.designer.tune as tune_pkg

    monkeypatch.setattr(tune_pkg, "tune", _fake_tune)
    monkeypatch.setattr(report_tune, "tune_files", _fake_tune_files)
    monkeypatch.setattr(report_tune, "count_wins",
                        lambda runs: {"both": 1, "simple": 1, "pid": 1, "n": 1})
    monkeypatch.setattr(report_paper, "paper_files", _fake_paper_files)
    monkeypatch.setattr(cli_main, "design_files", _cached_design_files)


_REAL_DESIGN_FILES = cli_main.design_files
_DESIGNS: dict[str, tuple[dict[str, str], Any]] = {}


def _cached_design_files(cfg: Any, progress: Any) -> tuple[dict[str, str], Any]:
    key = json.dumps(cfg.to_dict(), sort_keys=True, default=str)
    if key not in _DESIGNS:
        _DESIGNS[key] = _REAL_DESIGN_FILES(cfg, progress)
    return _DESIGNS[key]


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def _owners(root: Path) -> dict[str, str]:
    """``{path relative to root: command}`` from every manifest below ``root``."""
    out: dict[str, str] = {}
    for m in root.rglob(MANIFEST):
        doc = strict_json(m.read_text())
        folder = m.parent.relative_to(root)
        for name in doc["files"]:
            out[str(folder / name)] = doc.get("commands", {}).get(name, doc["command"])
    return out


SURVEY = "survey.npz"  # a stand-in survey file in the folder (read by nobody)

#: (id, [(cwd, argv, expected exit code)]): each sequence runs in a fresh empty folder
#: holding only SURVEY, a user's ``fw/main.c`` where the id says so.
SEQUENCES = [
    ("tune-then-design-into-it", [
        (".", ["tune", SURVEY, "--out", "build/tune"], 0),
        (".", ["design", "build/tune/config.toml", "--out", "build/tune"], 0)]),
    ("design-from-inside-the-tune-folder", [
        (".", ["tune", SURVEY, "--out", "build/tune"], 0),
        ("build/tune", ["design", "config.toml", "--out", "."], 0)]),
    ("design-into-the-paper-folder", [
        (".", ["paper", "--out", "build/paper"], 0),
        (".", ["design", "--out", "build/paper"], 0)]),
    ("design-tune-paper-in-one-folder", [
        (".", ["design", "--out", "fw"], 0),
        (".", ["tune", SURVEY, "--out", "fw"], 0),
        (".", ["paper", "--out", "fw"], 2),  # report.md is tune's
        (".", ["design", "--out", "fw"], 0)]),
    ("firmware-folder-with-main.c", [
        (".", ["design", "--out", "fw"], 2),
        (".", ["design", "--out", "fw", "--force"], 0),
        (".", ["tune", SURVEY, "--out", "fw"], 0),
        ("fw", ["paper", "--out", "."], 2)]),
    ("rerun-replaces-its-own", [
        (".", ["design", "--out", "d"], 0),
        (".", ["design", "paper_sinusoid", "--out", "d"], 0)]),
    ("tune-whose-base-is-its-own-output", [
        (".", ["tune", SURVEY, "--out", "t"], 0),
        (".", ["tune", SURVEY, "--config", "t/config.toml", "--out", "t"], 2),
        (".", ["tune", SURVEY, "--config", "t/config.toml", "--out", "t", "--force"], 2)]),
    ("paper-over-tune-forced", [
        (".", ["tune", SURVEY, "--out", "o"], 0),
        (".", ["paper", "--out", "o", "--force"], 0),  # takes report.md, keeps the rest
        (".", ["design", "o/config.toml", "--out", "o"], 0)]),
]


@pytest.mark.parametrize(("name", "steps"), SEQUENCES, ids=[s[0] for s in SEQUENCES])
def test_out_sequences_never_lose_results(name: str, steps: list[tuple[str, list[str], int]],
                                          tmp_path: Path, stand_ins: None,
                                          monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / SURVEY).write_bytes(b"stand-in survey")
    if "main.c" in name:
        (tmp_path / "fw").mkdir()
        (tmp_path / "fw" / "main.c").write_text("int main(void) { return 0; }\n")
    for cwd, argv, code in steps:
        before, owners = _tree(tmp_path), _owners(tmp_path)
        monkeypatch.chdir(tmp_path / cwd)
        capsys.readouterr()
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc == code, (argv, err)
        after = _tree(tmp_path)
        command = argv[0]
        forced = "--force" in argv
        inputs = {str((tmp_path / cwd / a).resolve().relative_to(tmp_path))
                  for a in argv[1:] if (tmp_path / cwd / a).is_file()}
        for path, data in before.items():
            own = owners.get(path) == command
            if path.endswith(MANIFEST) or (own and path not in inputs):
                continue  # the command's own earlier results may be replaced or removed
            if forced and path in after and path not in inputs and path in owners:
                continue  # --force may overwrite another command's same-named file
            assert after.get(path) == data, f"{argv}: {path} was deleted or changed"
        if rc == 2:
            assert one_line_error(err).startswith("error: --out "), err
            assert after == before, argv  # refused before writing anything
        else:
            out = (tmp_path / cwd / argv[argv.index("--out") + 1]).resolve()
            there = [p for p in owners if (tmp_path / p).parent == out]
            if there:  # says what it did to the results already there
                assert "kept" in err or "replaced" in err or "removed" in err, err


def test_design_says_what_it_replaced(tmp_path: Path, stand_ins: None,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "d")
    assert main(["design", "--out", out]) == 0
    capsys.readouterr()
    assert main(["design", "--out", out]) == 0
    assert "replaced 'CMakeLists.txt', 'bf_controller.c', 'bf_controller.h' and 1 more" \
        in capsys.readouterr().err


def test_input_is_never_overwritten_even_with_force(tmp_path: Path) -> None:
    out = tmp_path / "o"
    write_output_dir(out, {"config.toml": "a = 1\n"}, command="tune")
    before = (out / "config.toml").read_bytes()
    for force in (False, True):
        with pytest.raises(OutputDirError, match="this command's input"):
            write_output_dir(out, {"config.toml": "a = 2\n"}, command="tune", force=force,
                             inputs=[out / "config.toml"])
    assert (out / "config.toml").read_bytes() == before


def test_other_commands_files_stay_listed(tmp_path: Path) -> None:
    out = tmp_path / "o"
    write_output_dir(out, {"report.md": "t", "tune.json": "{}"}, command="tune")
    write_output_dir(out, {"design.json": "{}"}, command="design")
    write_output_dir(out, {"design.json": "{ }"}, command="design")
    doc = strict_json((out / MANIFEST).read_text())
    assert doc["commands"] == {"report.md": "tune", "tune.json": "tune",
                               "design.json": "design"}
    write_output_dir(out, {"tune.json": "{}"}, command="tune")  # tune drops its report
    assert not (out / "report.md").exists() and (out / "design.json").exists()


@pytest.mark.parametrize("out", ["/proc/nope", "/proc/nope/deeper"])
def test_unwritable_out_refused_before_any_work(out: str, monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    def no_work(*_a: Any, **_k: Any) -> Any:
        raise AssertionError("the design ran before --out was checked")

    monkeypatch.setattr(cli_main, "design_files", no_work)
    assert main(["design", "--out", out]) == 2
    assert one_line_error(capsys.readouterr().err).startswith(f"error: --out {out}: ")


def test_read_only_folder_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    assert main(["design", "--out", str(ro / "x")]) == 2
    assert "--out" in one_line_error(capsys.readouterr().err)


# --------------------------------------------------------------------------- stability

SLOW_AUTOPILOT = "[autopilot]\nlambda_u = 0.01\nlambda_q = 0.01\n"


def test_unstable_design_refused_unless_asked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    Path("slow.toml").write_text(SLOW_AUTOPILOT)
    assert main(["design", "slow.toml", "--out", "d"]) == 1
    line = one_line_error(capsys.readouterr().err)
    assert "unstable" in line and "0.1506" in line and "--allow-unstable" in line
    assert not Path("d").exists()
    assert main(["design", "slow.toml", "--out", "d", "--allow-unstable"]) == 0
    out = capsys.readouterr().out
    assert "NOT STABLE" in out and "margin 0.0664x" in out
    v = strict_json(Path("d/design.json").read_text())["stability"]["verdict"]
    assert v["stable"] is False and math.isclose(v["margin"], 0.01 / v["lambda_critical"])
    assert main(["simulate", "slow.toml", "--seabed", "bering", "--t-final", "20"]) == 1
    assert "unstable" in one_line_error(capsys.readouterr().err)


def test_stable_design_states_its_margin(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "--out", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[1]
    assert first.startswith("  stability: stable; autopilot bandwidth lambda_u = 5, "
                            "lambda_q = 5 1/s, critical 0.1506 1/s, margin 33.2x"), out
    assert "with AHRS" in out and "without AHRS" in out and "as altitude" in out
    doc = strict_json((tmp_path / "d" / "design.json").read_text())
    assert doc["stability"]["verdict"]["stable"] is True


# --------------------------------------------------------------------------- strict JSON


def test_every_json_the_cli_writes_is_strict(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """design.json (with its flat_critical_pitch_deg), the manifest, simulate --json and
    montecarlo --json (tune.json: tests/test_tune.py; tables.json: the README test)."""
    monkeypatch.chdir(tmp_path)
    assert main(["design", "--out", "d"]) == 0
    doc = strict_json(Path("d/design.json").read_text())
    assert "flat_critical_pitch_deg" in doc["stability"]["echo_loop"]["altitude_as_range"]
    strict_json(Path("d", MANIFEST).read_text())
    capsys.readouterr()
    assert main(["simulate", "--seabed", "bering", "--t-final", "30", "--json"]) == 0
    strict_json(capsys.readouterr().out)
    assert main(["simulate", "--seabed", "bering", "--t-final", "30", "--json",
                 "--controller", "pid", "--z0", "80"]) == 0  # a run into the seabed
    strict_json(capsys.readouterr().out)
    assert main(["montecarlo", "--seabed", "bering", "--runs", "2", "--t-final", "30",
                 "--workers", "1", "--json"]) == 0
    strict_json(capsys.readouterr().out)


def test_strict_json_rejects_nan() -> None:
    with pytest.raises(ValueError):
        strict_json('{"a": NaN}')


# --------------------------------------------------------------------------- smaller


def test_dask_missing_is_a_missing_extra(monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    for mod in ("distributed", "distributed.comm", "distributed.comm.addressing",
                "distributed.comm.registry"):
        monkeypatch.setitem(sys.modules, mod, None)
    assert main(["montecarlo", "--seabed", "sinusoid", "--runs", "2", "--dask",
                 "tcp://127.0.0.1:8786"]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert "--dask" in line and "pip install 'bottomfollow[dask]'" in line


def test_tune_takes_a_shipped_grid_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    grids = cli_tune.shipped_grids()
    assert "portsmouth_sh2007_grid.npz" in grids
    assert Path(cli_tune.resolve_survey("portsmouth_sh2007_grid.npz")).is_file()
    assert main(["tune", "no_such_grid.npz", "--out", "x"]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert "no_such_grid.npz" in line and "portsmouth_sh2007_grid.npz" in line


@pytest.mark.parametrize(("command", "words"), [
    ("design", ["paper_real", "paper_sinusoid", "real_seabed", "--allow-unstable"]),
    ("simulate", ["paper_sinusoid", "imagenex852 5 Hz", "--allow-unstable"]),
    ("montecarlo", ["paper_sinusoid", "--dask"]),
    ("tune", ["portsmouth_sh2007_grid.npz"]),
])
def test_help_mentions(command: str, words: list[str],
                       capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as ex:
        main([command, "--help"])
    assert ex.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for w in words:
        assert w in text, (command, w)
    assert "altimeter 100 ms)" not in text


def _say_lines(verbose: bool, tty: bool, monkeypatch: pytest.MonkeyPatch,
               capsys: pytest.CaptureFixture[str]) -> list[str]:
    from bottomfollow.designer.cli import progress

    monkeypatch.setattr(sys.stderr, "isatty", lambda: tty)
    say: Callable[[str], None] = progress.progress_lines(verbose)
    for msg in ("designing 3 candidates ...", "  c1 (N = 1): orbit", "designed 3 of 3"):
        say(msg)
    return capsys.readouterr().err.splitlines()


def test_progress_a_line_per_candidate_with_v(monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from bottomfollow.designer.cli import progress

    assert _say_lines(True, False, monkeypatch, capsys) == [
        "designing 3 candidates ...", "  c1 (N = 1): orbit", "designed 3 of 3"]
    assert _say_lines(False, False, monkeypatch, capsys) == ["designed 3 of 3"]
    assert _say_lines(False, True, monkeypatch, capsys) == [
        "designing 3 candidates ...", "designed 3 of 3"]  # the bar shows the candidates
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert progress.show_bars(False) and not progress.show_bars(True)


def test_a_folder_as_config_is_named_a_folder(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", str(tmp_path), "--out", str(tmp_path / "d")]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert "is a folder" in line and "not found" not in line


def test_l2_poles_replace_an_l2_of_another_n(tmp_path: Path) -> None:
    """real_seabed's L2 (3 rows, for N = 1) beside five poles for N = 2: the poles rule."""
    path = tmp_path / "n2.toml"
    path.write_text("[exo]\nN = 2\nT_x = 100.0\n[gains]\nmode = \"lqr\"\n"
                    "L2 = [[0.1, 0.0], [0.0, 0.1], [0.0, 0.1]]\n"
                    "L2_poles = [-1.0, -1.1, -1.2, -1.3, -1.4]\n")
    cfg = load_config(path)
    assert cfg.exo.N == 2 and cfg.gains.L2_poles == (-1.0, -1.1, -1.2, -1.3, -1.4)


def test_wide_beam_error_is_about_the_width(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "wide.toml"
    path.write_text("[sensor]\nbeam_deg = 95.0\n")
    assert main(["design", str(path), "--out", str(tmp_path / "d")]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert "sensor.beam_deg" in line and "95" in line and "pencil" not in line
