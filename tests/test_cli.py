"""The ``bottomfollow`` command line: exit codes, messages, atomic output."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from bottomfollow.designer.cli import main

ROOT = Path(__file__).resolve().parents[1]

BASE = (ROOT / "examples" / "paper_real.toml").read_text()


def _with(text: str, section: str, key: str, value: str) -> str:
    """The paper_real config with one key of one section replaced (or added)."""
    lines = text.splitlines()
    out, in_sec, done = [], False, False
    for line in lines:
        stripped = line.split("#")[0].strip()
        if stripped.startswith("["):
            if in_sec and not done:
                out.append(f"{key} = {value}")
                done = True
            in_sec = stripped == f"[{section}]"
        elif in_sec and stripped.split("=")[0].strip() == key:
            out.append(f"{key} = {value}")
            done = True
            continue
        out.append(line)
    if in_sec and not done:
        out.append(f"{key} = {value}")
    return "\n".join(out) + "\n"


BAD_CONFIGS = [
    # (name, toml text, field named in the message)
    ("zero mass", _with(BASE, "vehicle", "mass", "0.0"), "vehicle.mass"),
    ("negative mass", _with(BASE, "vehicle", "mass", "-30.0"), "vehicle.mass"),
    ("N = 0", _with(BASE, "exo", "N", "0"), "exo.N"),
    ("T_x <= 0", _with(BASE, "exo", "T_x", "-100.0"), "exo.T_x"),
    ("V_d <= 0", _with(BASE, "mission", "V_d", "0.0"), "mission.V_d"),
    ("h_d <= 0", _with(BASE, "mission", "h_d", "-5.0"), "mission.h_d"),
    ("unknown key", _with(BASE, "vehicle", "masss", "30.0"), "vehicle.masss"),
    ("unknown section", BASE + "\n[vehicel]\nmass = 1.0\n", "vehicel"),
    ("wrong type", _with(BASE, "exo", "N", '"one"'), "exo.N"),
    ("wrong type float", _with(BASE, "mission", "V_d", '"fast"'), "mission.V_d"),
    ("non-Hurwitz K", _with(BASE, "gains", "K", "[1.0, 1.0, 1.0]"), "gains.K"),
    ("non-Hurwitz L", _with(BASE, "gains", "L2", "[[0.0, 0.4], [0.0, 1.4], [0.0, 1.0]]"),
     "gains.L1/L2"),
    ("box too small", _with(BASE, "collocation", "half_width", "2.0"), "collocation.half_width"),
    ("bad method", _with(BASE, "collocation", "method", '"spline"'), "collocation.method"),
    ("L2 wrong shape", _with(BASE, "exo", "N", "2"), "gains.L2"),
    ("bad TOML", BASE + "\n[[[\n", "config"),
    ("NaN value", _with(BASE, "mission", "V_d", "nan"), "mission.V_d"),
    ("L2_poles wrong count", _with(BASE, "gains", "L2_poles", "[-1.0, -2.0]"), "gains.L2_poles"),
    ("L2_poles unstable", _with(BASE, "gains", "L2_poles", "[-1.0, 0.5, -2.0]"),
     "gains.L2_poles"),
    ("L2_poles repeated", _with(BASE, "gains", "L2_poles", "[-1.0, -1.0, -2.0]"),
     "gains.L2_poles"),
    ("L2_poles not a list", _with(BASE, "gains", "L2_poles", "-1.0"), "gains.L2_poles"),
]


#: A progress line of ``bottomfollow design`` (designer/cli/progress.py).
PROGRESS = re.compile(r"^\[\w+\] done in \d+\.\d+ s$")


@pytest.mark.parametrize(("label", "text", "field"), BAD_CONFIGS, ids=[b[0] for b in BAD_CONFIGS])
def test_bad_config_exit_2(label: str, text: str, field: str, tmp_path: Path,
                           capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    code = main(["design", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    # stderr is not a terminal: one progress line per finished stage, then the error
    lines = [ln for ln in err.splitlines() if ln.strip() and not PROGRESS.match(ln)]
    assert len(lines) == 1, err
    assert field in lines[0], err
    assert "Traceback" not in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_nonexistent_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["design", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert "config" in err and "not found" in err
    assert not (tmp_path / "o").exists()


def test_bad_usage_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "--no-such-flag"]) == 2
    assert main([]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err


def test_design_writes_outputs(tmp_path: Path) -> None:
    out = tmp_path / "d"
    assert main(["design", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert {"design.json", "bf_controller.h", "bf_controller.c", "CMakeLists.txt"} <= set(names)
    j = json.loads((out / "design.json").read_text())
    for key in ("config", "gains", "eig_A_K", "eig_A_L", "regulator", "stability", "timing_s"):
        assert key in j
    assert len(j["gains"]["K"]) == 3
    assert len(j["gains"]["L1"]) == 3 and len(j["gains"]["L1"][0]) == 2
    assert len(j["gains"]["L2"]) == 3
    for key in ("method", "n_points", "residual_collocation", "residual_test"):
        assert key in j["regulator"]
    for key in ("lambda_star_bound", "lambda_star_integral", "lambda_critical"):
        assert j["stability"][key] > 0
    assert j["timing_s"]["total"] > 0
    assert j["config"]["exo"]["N"] == 1 and j["config"]["exo"]["T_x"] == 100.0
    # a second run replaces the folder atomically and leaves no temporaries
    assert main(["design", "--out", str(out)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["d"]


def _imported(importtime_stderr: str) -> set[str]:
    """Module names from ``python -X importtime`` output."""
    return {ln.rsplit("|", 1)[1].strip() for ln in importtime_stderr.splitlines()
            if ln.startswith("import time:") and "|" in ln}


#: Modules that take seconds to import and that ``--version`` and ``design`` do not use
#: (issue 22: their start-up times are measured by ``python -m benchmarks.cli_timing``).
HEAVY = ("control", "matplotlib", "scipy.signal", "scipy.stats", "h5py", "tifffile", "tqdm",
         "distributed")


def test_console_script_help_progress_and_imports(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """The console script (``python -m bottomfollow``, a fresh interpreter, from an empty
    folder): ``--version`` imports no numerics at all; ``design -v`` shows progress per
    stage and imports none of :data:`HEAVY` (they are imported where they are used).
    ``--help`` exits 0."""
    exe = [sys.executable, "-X", "importtime", "-m", "bottomfollow"]
    r = subprocess.run([*exe, "--version"], capture_output=True, text=True, check=False,
                       cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("bottomfollow "), r.stderr
    loaded = _imported(r.stderr)
    assert "bottomfollow" in loaded
    assert not {"numpy", "casadi", "scipy", "jinja2", *HEAVY} & loaded
    r = subprocess.run([*exe, "design", str(ROOT / "examples" / "paper_sinusoid.toml"),
                        "--out", str(tmp_path / "s"), "-v"], capture_output=True, text=True,
                       check=False, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for stage in ("[model]", "[gains]", "[collocation]", "[residuals]", "[stability]"):
        assert stage in r.stderr
    loaded = _imported(r.stderr)
    assert {"numpy", "casadi", "jinja2"} <= loaded
    assert not set(HEAVY) & loaded, sorted(set(HEAVY) & loaded)
    with pytest.raises(SystemExit) as exc:
        main(["design", "--help"])
    assert exc.value.code == 0 and "--out" in capsys.readouterr().out


@pytest.mark.parametrize(("label", "csv", "words"), [
    ("missing column", "x_m,depth\n0,10\n1,10\n", "depth_m"),
    ("NaN row", "x_m,depth_m\n0,10\n1,nan\n2,10\n", "non-finite"),
    ("not numeric", "x_m,depth_m\n0,10\n1,ten\n", "row"),
    ("decreasing x", "x_m,depth_m\n0,10\n2,10\n1,10\n", "increasing"),
    ("empty", "", "empty"),
])
def test_simulate_bad_seabed_files(label: str, csv: str, words: str, tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    """End to end: a bad seabed CSV exits 2 with one line naming the file."""
    bad = tmp_path / "bad.csv"
    bad.write_text(csv)
    for cmd in (["simulate", "--seabed", str(bad)],
                ["montecarlo", "--seabed", str(bad), "--runs", "2"]):
        assert main(cmd) == 2, label
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "bad.csv" in err[0] and words in err[0], err


def test_simulate_resamples_non_uniform_csv(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """A non-uniformly spaced CSV is resampled (documented) and runs."""
    xs = [0.0]
    while xs[-1] < 400:
        xs.append(xs[-1] + (0.7 if len(xs) % 2 else 1.3))
    f = tmp_path / "uneven.csv"
    f.write_text("x_m,depth_m\n" + "".join(f"{x},{30 + 0.5 * (x % 7 > 3)}\n" for x in xs))
    assert main(["simulate", "--seabed", str(f), "--t-final", "50", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["t_f"] == pytest.approx(50.0)


@pytest.mark.parametrize("cmd", [["simulate", "--seabed", "sinusoid"],
                                 ["montecarlo", "--seabed", "sinusoid", "--runs", "2"]])
def test_simulate_bad_config(cmd: list[str], tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    """simulate and montecarlo: a missing or invalid CONFIG exits 2 naming the field."""
    assert main([cmd[0], str(tmp_path / "none.toml"), *cmd[1:]]) == 2
    assert "not found" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[mission]\nV_d = -1.0\n")
    assert main([cmd[0], str(bad), *cmd[1:]]) == 2
    assert "mission.V_d" in capsys.readouterr().err
