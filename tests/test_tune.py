"""``bottomfollow tune SURVEY`` (issue 13, items 3-4): outputs, determinism, bad input.

The fast tests fly a small synthetic survey (an npz grid of sand waves) with few, short
cuts and one analysis candidate; the full Portsmouth BAG run is ``slow``.
"""

from __future__ import annotations

import json
import math
import shutil
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tifffile
from conftest import HAVE_CC

from bottomfollow.designer import tune as tune_mod
from bottomfollow.designer.cli import main
from bottomfollow.designer.config import ConfigError, load_config, shipped_examples
from bottomfollow.designer.outdir import MANIFEST
from bottomfollow.designer.report.tune import beats, count_wins, verdict_wins_both
from bottomfollow.designer.tune import Criterion, TuneOptions, config_toml

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "tests" / "data" / "bathymetry_raw"

pytestmark = pytest.mark.skipif(not HAVE_CC, reason="no C compiler")

#: A tiny, fast case: 3 + 3 cuts of 95 m (180 s runs), the base and one N = 1 candidate
#: with two seabed observers and two echo-sounder mounts.
FAST = ["--train-cuts", "3", "--test-cuts", "3", "--t-final", "180", "--max-candidates", "1",
        "--max-harmonics", "1", "--seed", "2", "--observer-scales", "1,0.5", "--mounts", "0,35"]
OUTPUTS = ("config.toml", "tune.json", "report.md", "survey_map.png", "spectrum.png",
           "held_out_e_ss_inf.png")
GEOGRAPHIC = [1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326]


def _sand_waves(path: Path, width_m: float = 260.0, height_m: float = 160.0) -> Path:
    """An npz survey: 30 m deep, 0.6 m sand waves of 20 m wavelength crossing a 60 m swell,
    1 m cells, a no-data strip in the west."""
    x = np.arange(0.0, width_m + 0.5, 1.0)
    y = np.arange(0.0, height_m + 0.5, 1.0)
    xx, yy = np.meshgrid(x, y)
    depth = (30.0 + 0.6 * np.sin(2 * math.pi * (xx + 0.3 * yy) / 20.0)
             + 1.5 * np.sin(2 * math.pi * yy / 60.0) + 0.01 * xx)
    depth[:, :8] = np.nan
    np.savez(path, depth=depth, dx=1.0, dy=1.0, x0=500000.0, y0=6000000.0,
             note="synthetic sand waves (tests/test_tune.py)")
    return path


def _run(*args: str) -> int:
    return int(main(["tune", *args]))


@pytest.fixture(scope="module")
def survey(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _sand_waves(tmp_path_factory.mktemp("survey") / "sand.npz")


@pytest.fixture(scope="module")
def tuned(survey: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tune") / "T"
    assert _run(str(survey), "--out", str(out), *FAST, "--workers", "2") == 0
    return out


def _one_line_exit2(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert _run(*args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    return err


# --- outputs ---------------------------------------------------------------------------


def test_outputs_exist(tuned: Path) -> None:
    for name in (*OUTPUTS, MANIFEST):
        assert (tuned / name).is_file(), name
    for name in OUTPUTS:
        if name.endswith(".png"):
            assert (tuned / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert f"({name})" in (tuned / "report.md").read_text()


def test_config_loads_with_the_chosen_design(tuned: Path, survey: Path) -> None:
    j = json.loads((tuned / "tune.json").read_text())
    cfg = load_config(tuned / "config.toml")
    ch = j["chosen"]
    assert cfg.exo.N == ch["N"] and cfg.exo.T_x == ch["T_x"]
    assert cfg.half_width == ch["half_width"] and cfg.exo.amplitude == ch["amplitude"]
    text = (tuned / "config.toml").read_text()
    head = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert any(str(survey) in ln and j["survey"]["sha256"] in ln for ln in head)
    assert any(ln.startswith("# command: bottomfollow tune ") for ln in head)
    # the rest of the base is kept
    base = load_config("real_seabed")
    assert cfg.gains.L2_poles is not None and base.gains.L2_poles is not None
    scale = next(c for c in j["candidates"] if c["label"] == ch["label"])["analysis"].get(
        "observer_scale", 1.0)
    assert cfg.gains.L2_poles[:3] == tuple(scale * p for p in base.gains.L2_poles)
    assert cfg.safety == base.safety and cfg.vehicle == base.vehicle
    # the seabed model: fitted to the survey's spectrum for the candidate's band
    # (docs/seabed-model.md), the walks then scaled with the observer, no slope process
    # for "-exo"; the tracker's depth walk is the fitted mean's and harmonics' together
    assert cfg.range_observer == base.range_observer
    sb = cfg.seabed
    if ch["label"].startswith("base"):  # base-mM: the base at another mount
        assert sb == base.seabed
    else:
        if "-exo" in ch["label"]:
            assert sb.slope_walk == 0.0
        assert sb.roughness_c > 0.0 and sb.roughness_c != base.seabed.roughness_c
        assert sb.harmonic_walk > 0.0 and sb.harmonic_reversion != base.seabed.harmonic_reversion
    assert cfg.sensor.preset == "imagenex852"  # designed for the instrument it flew with
    # the mount is chosen with the rest (issue 21, item 3), among the ones tried
    assert ch["mount_deg"] in (0.0, 35.0) and abs(ch["mount_deg"]) <= 45.0
    assert j["options"]["mounts_deg"] == [0.0, 35.0]
    assert (cfg.sensor.mount_deg or 0.0) == ch["mount_deg"]
    assert f"echo-sounder mount = {ch['mount_deg']:g} deg" in text


def _strict(text: str) -> Any:
    """``json.loads`` that rejects NaN and Infinity, as strict parsers do."""

    def bad(name: str) -> Any:
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=bad)


def test_tune_json_keys(tuned: Path) -> None:
    j = _strict((tuned / "tune.json").read_text())
    _strict((tuned / MANIFEST).read_text())
    assert j["chosen"]["feasible"] is True and j["chosen"]["held_out_clear"] is True
    assert j["verdicts"][0]["text"].startswith("the tuned regulator")  # clearance first
    for key in ("survey", "command", "base_config", "options", "criterion", "cuts",
                "spectrum", "candidates", "chosen", "held_out", "verdicts"):
        assert key in j, key
    assert j["options"]["criterion"] == "p95" and j["options"]["sensor"] == "imagenex852"
    assert len(j["cuts"]["train"]) == 3 and len(j["cuts"]["test"]) == 3
    seeds = [c["seed"] for c in j["cuts"]["train"] + j["cuts"]["test"]]
    assert len(set(seeds)) == 6  # every cut its own noise seed
    labels = [c["label"] for c in j["candidates"]]
    # sand waves on a plane have no slope process: the fitted model has none, and the
    # candidates with and without the tracker are one design, flown once as "-exo"
    assert sorted(labels) == sorted(["base", "base-m35"] + [
        f"c1{x}-exo-m{m}" for x in ("", "-x0.5") for m in (0, 35)])
    assert labels[0] == j["chosen"]["label"]
    for c in j["candidates"]:  # -exo: the same candidate without the slope tracker
        if c["label"].startswith("c"):
            assert c["analysis"]["tracker"] is ("-exo" not in c["label"])
        # -mM: designed for, and flown with, the echo sounder mounted M deg forward
        want = 0.0 if c["label"] == "base" else float(c["label"].rsplit("-m", 1)[1])
        assert c["mount_deg"] == want and c["analysis"].get("mount_deg", 0.0) == want
    for c in j["candidates"]:
        assert c["designed"] and len(c["train"]) == 3
        # the stated criterion gives the stated score
        assert c["score"] == pytest.approx(np.percentile([m["e_ss_inf"] for m in c["train"]],
                                                         95.0))
    runs = j["held_out"]["runs"]
    assert set(runs) == {"regulator", "simple", "pid", "base"}
    ps = j["pid_search"]  # pid tuned with the regulator's budget on the same training cuts
    assert ps["evaluations"] == len(j["candidates"]) and ps["runs"] == 3 * ps["evaluations"]
    assert len(ps["e_ss_rms"]) == 3
    assert all(len(v) == 3 for v in runs.values())
    if j["chosen"]["label"] == "base":  # the same design on the same cuts and seeds
        assert runs["base"] == runs["regulator"]
    wins = j["held_out"]["wins"]
    assert wins == count_wins(runs)
    assert any(v["text"].startswith(f"the tuned design beats both baselines on {wins['both']} "
                                    "of 3") for v in j["verdicts"])


def test_design_of_the_tuned_config(tuned: Path, tmp_path: Path) -> None:
    assert main(["design", str(tuned / "config.toml"), "--out", str(tmp_path / "D")]) == 0
    d = json.loads((tmp_path / "D" / "design.json").read_text())
    cfg = load_config(tuned / "config.toml")
    assert d["config"]["exo"]["N"] == cfg.exo.N and d["config"]["exo"]["T_x"] == cfg.exo.T_x


@pytest.mark.slow  # a second tune, compared byte for byte with the first
def test_deterministic(tuned: Path, survey: Path, tmp_path: Path) -> None:
    out = tmp_path / "again"
    assert _run(str(survey), "--out", str(out), *FAST, "--workers", "1") == 0
    for name in (*OUTPUTS, MANIFEST):
        assert (out / name).read_bytes() == (tuned / name).read_bytes(), name


def test_rerun_into_own_folder(tuned: Path, survey: Path, tmp_path: Path) -> None:
    """A folder ``tune`` wrote (a copy of :func:`tuned`'s, manifest included) is written
    again in place."""
    own = tmp_path / "own"
    shutil.copytree(tuned, own)
    assert _run(str(survey), "--out", str(own), *FAST, "--seed", "3") == 0  # its own folder
    assert json.loads((own / "tune.json").read_text())["options"]["seed"] == 3


def test_refuses_a_user_folder_before_any_work(survey: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str],
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    user = tmp_path / "mine"
    user.mkdir()
    (user / "notes.txt").write_text("mine\n")

    def no_work(*_args: Any, **_kw: Any) -> None:
        raise AssertionError("tune() ran: the folder must be refused before any work")

    monkeypatch.setattr(tune_mod, "tune", no_work)
    err = _one_line_exit2(capsys, str(survey), "--out", str(user), *FAST)
    assert "mine" in err
    assert sorted(p.name for p in user.iterdir()) == ["notes.txt"]
    assert (user / "notes.txt").read_text() == "mine\n"


# --- safety (issue 23, item 3) ---------------------------------------------------------

#: Fewer candidates than FAST: the base and c1, one mount (one design: the sand waves have
#: no slope process, so with and without the tracker are the same).
SMALL = [*FAST[:-4], "--observer-scales", "1", "--mounts", "0"]


def test_no_safe_candidate_exits_1_and_writes_nothing(survey: Path, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "T"
    assert _run(str(survey), "--out", str(out), *SMALL, "--min-altitude", "50", "-v") == 1
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1 and lines[0].startswith("error: no safe design: ") and \
        "50 m of clearance" in lines[0], err
    assert "  base (N = 1, T_x = 100 m" in err and "  c1-exo: p95 e_ss_inf" in err  # -v
    assert not out.exists()


def test_held_out_contact_is_not_a_success(survey: Path, tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """The chosen design hits the seabed on a held-out cut (the flown altitude of one cut
    replaced by the Monterey run's -4.53 m): the console leads with it, exit 1, the report
    is written, no config.toml."""
    from bottomfollow.designer.tune import stages

    real = stages.fly_held_out

    def one_contact(*args: Any, **kw: Any) -> dict[str, list[dict[str, Any]]]:
        runs = real(*args, **kw)
        runs["regulator"][1] = {**runs["regulator"][1], "altitude_min": -4.53,
                                "contact": True}
        return runs

    monkeypatch.setattr(stages, "fly_held_out", one_contact)
    out = tmp_path / "T"
    assert _run(str(survey), "--out", str(out), *SMALL) == 1
    cap = capsys.readouterr()
    assert cap.out.splitlines()[0].startswith(f"bottomfollow tune '{survey}': NOT SAFE: "), \
        cap.out
    assert "lowest altitude -4.53 m" in cap.out.splitlines()[0]
    assert [ln for ln in cap.err.splitlines() if ln.startswith("error: ")] == [
        f"error: no safe design: {cap.out.split('chosen design ')[1].split()[0]}, the best on "
        "the training cuts, came below 1 m of altitude on 1 of 3 held-out cuts"]
    assert not (out / "config.toml").exists() and (out / "report.md").is_file()
    j = _strict((out / "tune.json").read_text())
    assert j["chosen"]["held_out_clear"] is False
    assert not j["verdicts"][0]["ok"] and j["held_out"]["contact"]["regulator"] == 1


# --- bad input -------------------------------------------------------------------------


def test_not_a_survey(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "letter.txt"
    path.write_text("Dear colleague,\nthe survey is attached.\n")
    err = _one_line_exit2(capsys, str(path), "--out", str(tmp_path / "T"), *FAST)
    assert "not a survey" in err and str(path) in err
    assert not (tmp_path / "T").exists()


def test_survey_without_a_long_enough_cut(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    small = _sand_waves(tmp_path / "small.npz", width_m=60.0, height_m=40.0)
    err = _one_line_exit2(capsys, str(small), "--out", str(tmp_path / "T"), *FAST)
    assert "no covered cut as long as the mission needs" in err
    assert not (tmp_path / "T").exists()


@pytest.mark.parametrize("case", ["no pixel scale", "latitude 89.5"])
def test_geographic_degrees_without_a_usable_cell_size(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str) -> None:
    path = tmp_path / "degrees.tif"
    tags: list[tuple[int, str, int, Any, bool]] = [(34735, "H", len(GEOGRAPHIC),
                                                    tuple(GEOGRAPHIC), False)]
    lat = 36.0 if case == "no pixel scale" else 89.5
    if case != "no pixel scale":
        tags.append((33550, "d", 3, (1e-4, 1e-4, 0.0), False))
    tags.append((33922, "d", 6, (0.0, 0.0, 0.0, -122.0, lat, 0.0), False))
    tifffile.imwrite(path, np.full((50, 50), -30.0, np.float32), extratags=tags)
    err = _one_line_exit2(capsys, str(path), "--out", str(tmp_path / "T"), *FAST)
    assert "cell size" in err and str(path) in err


@pytest.mark.parametrize("args, field", [
    (["--train-cuts", "0"], "--train-cuts"), (["--t-final", "-5"], "--t-final"),
    (["--sensor", "sonar9000"], "--sensor"), (["--pitch-budget-deg", "95"],
                                              "--pitch-budget-deg"),
    (["--config", "no_such_config"], "config"), (["--criterion", "best"], "tune"),
    (["--mounts", "0,50"], "--mounts"), (["--mounts", "0,0"], "--mounts"),
    (["--mounts", "ten"], "--mounts"),
])
def test_bad_options(survey: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                     args: list[str], field: str) -> None:
    err = _one_line_exit2(capsys, str(survey), "--out", str(tmp_path / "T"), *args)
    assert field in err


# --- pieces ----------------------------------------------------------------------------


def test_criteria() -> None:
    v = [0.1, 0.4, 0.2, 0.3]
    assert Criterion.MEAN.reduce(v) == pytest.approx(0.25)
    assert Criterion.MAX.reduce(v) == 0.4 and Criterion.MEDIAN.reduce(v) == pytest.approx(0.25)
    assert Criterion.P95.reduce(v) == pytest.approx(np.percentile(v, 95.0))
    assert all(c.reduce([0.1, None]) == math.inf for c in Criterion)  # a diverged run
    with pytest.raises(ConfigError, match="--test-cuts"):
        TuneOptions(test_cuts=0).validate()


def test_wins_and_verdict() -> None:
    runs = {"regulator": [{"e_ss_inf": 0.1}, {"e_ss_inf": 0.5}, {"e_ss_inf": None}],
            "simple": [{"e_ss_inf": 0.2}, {"e_ss_inf": 0.4}, {"e_ss_inf": 0.3}],
            "pid": [{"e_ss_inf": None}, {"e_ss_inf": 0.6}, {"e_ss_inf": 0.3}]}
    w = count_wins(runs)
    assert (w["both"], w["simple"], w["pid"], w["n"]) == (1, 1, 2, 3)
    assert beats(0.1, None) and not beats(None, 0.1) and not beats(0.2, 0.2)
    v = verdict_wins_both(8, 10)
    assert v.ok and "8 of 10" in v.text and "NOT" not in v.text
    v = verdict_wins_both(7, 10)
    assert not v.ok and "does NOT meet" in v.text


@pytest.mark.parametrize("name", shipped_examples())
def test_config_toml_round_trip(name: str) -> None:
    cfg = load_config(name)
    assert load_config_text(config_toml(cfg), name) == cfg


def load_config_text(text: str, name: str) -> Any:
    from bottomfollow.designer.config import from_dict

    return from_dict(tomllib.loads(text), name=name)


# --- dask and the full BAG -------------------------------------------------------------


@pytest.mark.slow
def test_dask_equals_local(tuned: Path, survey: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    # the workers import the package from the checkout, as in tests/test_dask.py
    env = {"BOTTOMFOLLOW_CACHE": str(tmp_path / "worker_cache"), "PYTHONPATH": str(ROOT)}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None, env=env,
                                  scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as c:
        out = tmp_path / "dask"
        assert _run(str(survey), "--out", str(out), *FAST, "--dask", c.scheduler_address) == 0
    for name in (*OUTPUTS, MANIFEST):
        assert (out / name).read_bytes() == (tuned / name).read_bytes(), name


@pytest.mark.slow
def test_portsmouth_bag(tmp_path: Path) -> None:
    # its wall time (target < 300 s) is measured by `python -m benchmarks.tune_timing`
    assert _run(str(RAW / "sh2007.bag"), "--out", str(tmp_path / "T")) == 0
    j = json.loads((tmp_path / "T" / "tune.json").read_text())
    assert len(j["held_out"]["runs"]["regulator"]) == 10
    cfg = load_config(tmp_path / "T" / "config.toml")
    assert (cfg.exo.N, cfg.exo.T_x) == (j["chosen"]["N"], j["chosen"]["T_x"])
    # what holds by construction (issue 20, item 4: no test pins a measured count): the
    # chosen candidate ranks first: feasible if any is, and scoring no worse on the training
    # cuts than the base or any other feasible candidate; the held-out win count is computed
    # and reported, and the held-out runs stay clear of the seabed and within the pitch budget
    feasible = [c for c in j["candidates"] if c["designed"] and c["feasible"]]
    assert feasible and j["chosen"]["feasible"]
    assert all(j["chosen"]["score"] <= c["score"] for c in feasible)
    wins = j["held_out"]["wins"]
    assert wins == count_wins(j["held_out"]["runs"])
    assert any(v["text"].startswith(f"the tuned design beats both baselines on {wins['both']} "
                                    "of 10") for v in j["verdicts"]), j["verdicts"]
    print("held-out wins", wins)
    reg = j["held_out"]["runs"]["regulator"]
    assert all(m["altitude_min"] >= 1.0 and m["theta_max_deg"] <= 45.0 for m in reg)
