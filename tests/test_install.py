"""The package as a user installs it: `pip install .` (not editable) into a folder of
its own, run from an empty folder with nothing beside it, and the CLI's promises
about user files, names and usage errors.
"""

from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from bottomfollow import __version__
from bottomfollow.designer.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``pip install --no-deps --target T .``: the wheel's content, not the repository."""
    target = tmp_path_factory.mktemp("site")
    # pip builds in the source tree (build/, *.egg-info): one build at a time across the
    # test workers (pytest-xdist; the folder above basetemp is the workers' common one)
    lock = tmp_path_factory.getbasetemp().parent / "bottomfollow-pip-install.lock"
    with lock.open("w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        proc = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                               "--target", str(target), str(ROOT)], capture_output=True,
                              text=True)
    if proc.returncode != 0:
        pytest.skip(f"pip could not build the wheel here: {proc.stderr.strip()[-300:]}")
    return target


def _run(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "BOTTOMFOLLOW_BATHYMETRY"}
    env["PYTHONPATH"] = str(site)
    return subprocess.run([sys.executable, "-m", "bottomfollow", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow  # pip builds the wheel (a minute on 2 cores)
def test_one_import_package(installed: Path) -> None:
    top = sorted(p.name for p in installed.iterdir() if not p.name.endswith(".dist-info"))
    assert [n for n in top if n not in ("bin", "__pycache__")] == ["bottomfollow"], top
    for rel in ("designer/sim/csrc/sim_core.c", "designer/seabed/data/bering_transect.csv",
                "designer/seabed/data/README.md", "codegen/templates/bf_controller.c.jinja",
                "examples/paper_sinusoid.toml", "py.typed"):
        assert (installed / "bottomfollow" / rel).is_file(), rel
    # the raw survey originals are test data of the repository, not of the package
    assert not list(installed.rglob("*.bag"))
    size = sum(p.stat().st_size for p in installed.rglob("*") if p.is_file())
    assert size < 8e6, size


@pytest.mark.slow
def test_commands_from_an_empty_folder(installed: Path, tmp_path: Path) -> None:
    work = tmp_path / "empty"
    work.mkdir()
    r = _run(installed, work, "--version")
    assert r.returncode == 0 and r.stdout.strip() == f"bottomfollow {__version__}"
    probe = subprocess.run([sys.executable, "-c",
                            "import bottomfollow; print(bottomfollow.__file__)"],
                           cwd=work, env={**os.environ, "PYTHONPATH": str(installed)},
                           capture_output=True, text=True, check=True)
    assert probe.stdout.strip().startswith(str(installed))
    for args in (("design", "--out", "d"), ("design", "paper_sinusoid", "--out", "s")):
        r = _run(installed, work, *args)
        assert r.returncode == 0, r.stderr
        assert (work / args[-1] / "bf_controller.c").is_file()
    # the default sensor is a real echo sounder (imagenex852); ideal is the paper's
    r = _run(installed, work, "simulate", "real_seabed", "--seabed", "bering", "--json")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert m["sensor"] == "imagenex852" and m["altitude_min"] > 1.0
    assert m["converged"] and m["e_ss_inf"] < 0.08, m["e_ss_inf"]
    r = _run(installed, work, "simulate", "real_seabed", "--seabed", "bering", "--json",
             "--sensor", "ideal")
    m = json.loads(r.stdout)
    assert m["sensor"] == "ideal" and m["converged"] and m["e_ss_inf"] < 0.05, m["e_ss_inf"]
    r = _run(installed, work, "simulate", "--seabed", "portsmouth", "--json", "--t-final", "200")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["seabed"] == "portsmouth"


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    """``--version`` alone is answered before the subcommands are imported; the parser's
    own ``--version`` (after other options) prints the same line."""
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"bottomfollow {__version__}\n"
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["--version", "design"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"bottomfollow {__version__}\n"


def test_config_by_name_and_unknown_name(capsys: pytest.CaptureFixture[str],
                                         tmp_path: Path) -> None:
    assert main(["design", "paper_sinusoid", "--out", str(tmp_path / "s")]) == 0
    design = json.loads((tmp_path / "s" / "design.json").read_text())
    assert design["config"]["name"] == "paper_sinusoid"
    capsys.readouterr()
    assert main(["design", "paper_sinusoidal", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "paper_real, paper_sinusoid, real_seabed" in err
    assert not (tmp_path / "x").exists()


def test_unknown_seabed_lists_the_names(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--seabed", "nonsense", "--controller", "simple"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    for name in ("sinusoid", "portsmouth", "bering", "monterey", "monterey_flank"):
        assert name in err


def test_usage_clash_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--seabed", "bering", "--controller", "simple", "--plant", "6dof",
                 "--backend", "python"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --backend") and err.count("\n") == 1


def test_montecarlo_warns_about_the_sinusoid(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["montecarlo", "--seabed", "sinusoid", "--runs", "1", "--controller", "simple",
                 "--t-final", "20", "--workers", "1", "--json"]) == 0
    cap = capsys.readouterr()
    assert "warning:" in cap.err and "T_x = 100" in cap.err
    assert json.loads(cap.out)["warnings"]


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_design_out_keeps_user_files(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    fw = tmp_path / "firmware"
    fw.mkdir()
    (fw / "main.c").write_text("int main(void) { return 0; }\n")
    fw.chmod(0o755)
    before = _tree(fw)
    monkeypatch.chdir(fw)
    assert main(["design", "--out", "."]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert _tree(fw) == before and (fw.stat().st_mode & 0o777) == 0o755
    assert main(["design", "--out", str(fw)]) == 2
    assert _tree(fw) == before
    regular = tmp_path / "out.txt"
    regular.write_bytes(b"mine\n")
    for extra in ([], ["--force"]):
        assert main(["design", "--out", str(regular), *extra]) == 2
        assert regular.read_bytes() == b"mine\n"
    # a folder bottomfollow wrote: re-written in place, a user's file beside it survives
    out = tmp_path / "d"
    assert main(["design", "--out", str(out)]) == 0
    (out / "notes.txt").write_text("keep me\n")
    assert main(["design", "--out", str(out)]) == 0
    assert (out / "notes.txt").read_text() == "keep me\n"
    assert (out / ".bottomfollow-manifest.json").is_file()
    # with --force into the firmware folder: main.c is still there, byte for byte
    assert main(["design", "--out", str(fw), "--force"]) == 0
    assert (fw / "main.c").read_bytes() == before["main.c"]
