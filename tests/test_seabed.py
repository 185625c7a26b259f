"""Tests of designer.seabed: analytic sinusoid, CSV/grid loading, transects, Fourier fit."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from bottomfollow.designer import seabed as sb
from bottomfollow.designer.seabed import (
    Grid,
    Seabed,
    SeabedError,
    cut_transect,
    fourier_fit,
    load_csv,
    load_grid,
    resolve_seabed,
    sinusoid,
    sinusoid_depth,
)


def _bathy() -> Path:
    try:
        return sb.bathymetry_dir()
    except SeabedError as exc:  # pragma: no cover - only without the shared data
        pytest.skip(f"shared bathymetry not available: {exc}")


@pytest.fixture(scope="module")
def portsmouth_grid() -> Grid:
    return load_grid(_bathy() / "portsmouth_sh2007_grid.npz")


def _write(tmp_path: Path, text: str, name: str = "seabed.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# ---------------------------------------------------------------------------
# sinusoid
# ---------------------------------------------------------------------------


def test_sinusoid_values() -> None:
    s = sinusoid()
    assert s.analytic == "sinusoid"
    assert s.name == "sinusoid"
    assert s.x.size == 20001
    assert s.spacing == pytest.approx(0.1)
    assert s.length == pytest.approx(2000.0)
    assert s.x[0] == 0.0
    assert s.depth_at(0.0) == pytest.approx(48.0 + 5.0 * math.sqrt(0.5), abs=1e-12)
    # crest where 0.2 x + pi/4 = pi/2, trough at 3 pi/2
    assert s.depth_at(math.pi / 0.8) == pytest.approx(53.0, abs=1e-12)
    assert s.depth_at(5.0 * math.pi / 4.0 / 0.2) == pytest.approx(43.0, abs=1e-12)
    xs = np.array([[0.0, 1.234], [777.7, 1999.95]])
    expect = 48.0 + 5.0 * np.sin(0.2 * xs + math.pi / 4.0)
    np.testing.assert_allclose(s.depth_at(xs), expect, atol=1e-12)
    np.testing.assert_allclose(sinusoid_depth(xs), expect, atol=1e-12)
    np.testing.assert_allclose(s.depth, sinusoid_depth(s.x), atol=1e-12)
    # analytic everywhere, including beyond the sampled range
    assert s.depth_at(2500.0) == pytest.approx(48.0 + 5.0 * math.sin(500.0 + math.pi / 4.0))
    np.testing.assert_allclose(s.slope_at(xs), np.cos(0.2 * xs + math.pi / 4.0), atol=1e-12)
    assert isinstance(sinusoid_depth(3.0), float)
    assert isinstance(s.depth_at(3.0), float)
    assert s.max_slope_deg(0.1) == pytest.approx(45.0, abs=0.01)


def test_sinusoid_custom_and_bad_arguments() -> None:
    s = sinusoid(length_m=10.05, spacing_m=0.5)
    assert s.length == pytest.approx(10.0)
    with pytest.raises(SeabedError, match="length"):
        sinusoid(length_m=0.0)
    with pytest.raises(SeabedError, match="spacing"):
        sinusoid(length_m=10.0, spacing_m=-1.0)


# ---------------------------------------------------------------------------
# Seabed behaviour
# ---------------------------------------------------------------------------


def test_seabed_interpolation_hold_and_slope() -> None:
    x = np.arange(5.0)
    z = np.array([10.0, 11.0, 13.0, 13.0, 12.0])
    s = Seabed(x=x, depth=z, name="t", source="test")
    assert s.depth_at(0.5) == pytest.approx(10.5)
    assert s.depth_at(-3.0) == 10.0  # end values held
    assert s.depth_at(99.0) == 12.0
    np.testing.assert_allclose(s.depth_at([[1.5, 3.5]]), [[12.0, 12.5]])
    np.testing.assert_allclose(s.slope_at(x), np.gradient(z, 1.0))
    assert s.slope_at(0.5) == pytest.approx(0.5 * (1.0 + 1.5))
    np.testing.assert_allclose(s.slope_at([-1.0, 5.0]), [0.0, 0.0])
    assert s.max_slope_deg(1.0) == pytest.approx(math.degrees(math.atan(2.0)))
    assert s.max_slope_deg(2.0) == pytest.approx(math.degrees(math.atan(1.5)))
    assert s.max_slope_deg(1.5) == pytest.approx(math.degrees(math.atan(2.0 / 1.5)))
    with pytest.raises(SeabedError, match="scale"):
        s.max_slope_deg(0.0)
    with pytest.raises(SeabedError, match="exceeds"):
        s.max_slope_deg(5.0)


def test_seabed_is_immutable() -> None:
    s = Seabed(x=np.arange(3.0), depth=np.ones(3), name="t")
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.name = "u"  # type: ignore[misc]
    with pytest.raises(ValueError):
        s.depth[0] = 5.0


@pytest.mark.parametrize(
    ("x", "z", "words"),
    [
        ([0.0, 1.0, 3.0], [1.0, 1.0, 1.0], "not uniform"),
        ([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], "start at 0"),
        ([0.0, 1.0], [1.0, -1.0], "negative depth"),
        ([0.0], [1.0], "at least 2"),
        ([0.0, 1.0], [1.0, np.nan], "non-finite"),
        ([0.0, 1.0, 2.0], [1.0, 1.0], "samples"),
    ],
)
def test_seabed_validation(x: list[float], z: list[float], words: str) -> None:
    with pytest.raises(SeabedError, match=words):
        Seabed(x=np.array(x), depth=np.array(z), name="mine")


# ---------------------------------------------------------------------------
# CSV loading
# ---------------------------------------------------------------------------


def test_shipped_portsmouth() -> None:
    _bathy()
    s = sb.portsmouth_transect()
    assert s.name == "portsmouth"
    assert s.length == pytest.approx(664.0)
    assert s.spacing == pytest.approx(1.0)
    assert round(float(s.depth.min()), 1) == 12.0
    assert round(float(s.depth.max()), 1) == 16.4
    assert round(s.max_slope_deg(1.0), 1) == 20.7  # README: 20.7 deg / 4.9 deg
    assert round(s.max_slope_deg(10.0), 1) == 4.9
    assert "portsmouth_transect.csv" in s.source


def test_shipped_bering() -> None:
    _bathy()
    s = sb.bering_transect()
    assert s.name == "bering"
    assert s.length == pytest.approx(2000.0)
    assert s.spacing == pytest.approx(1.0)
    assert round(float(s.depth.min()), 1) == 51.2
    assert round(float(s.depth.max()), 1) == 52.9
    assert round(s.max_slope_deg(1.0), 1) == 3.4  # README: 3.4 deg / 1.3 deg
    assert round(s.max_slope_deg(10.0), 1) == 1.3


def test_csv_extra_columns_order_blank_lines_bom(tmp_path: Path) -> None:
    text = "\ufeffnote, depth_m ,x_m\na,10.0,5\n\nb,11.0,6\nc,12.5,7\n"
    s = load_csv(_write(tmp_path, text))
    np.testing.assert_allclose(s.x, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(s.depth, [10.0, 11.0, 12.5])
    assert s.name == "seabed"
    assert "shifted" in s.source
    assert "resampled" not in s.source


BAD_CSVS = [
    ("", "empty"),
    ("  \n\n", "empty"),
    ("x_m,z\n0,1\n1,2\n", "column 'depth_m' missing"),
    ("depth_m\n1\n2\n", "column 'x_m' missing"),
    ("0,10\n1,11\n", "header row missing"),
    ("x_m,depth_m\n0,10\n1,abc\n2,12\n", "row 2 (line 3): depth_m value 'abc' is not a number"),
    ("x_m,depth_m\n0,10\nfoo,11\n", "row 2 (line 3): x_m value 'foo' is not a number"),
    ("x_m,depth_m\n0,10\n1\n", "row 2 (line 3): value for 'depth_m' missing"),
    ("x_m,depth_m\n", "at least 2 data rows, found 0"),
    ("x_m,depth_m\n0,10\n", "at least 2 data rows, found 1"),
    ("x_m,depth_m\n0,10\n1,11\n2,nan\n3,12\n4,inf\n", "row 3 (line 4) has a non-finite depth"),
    ("x_m,depth_m\n0,10\n1,11\n2,12\n3,-inf\n", "row 4 (line 5) has a non-finite depth"),
    ("x_m,depth_m\n0,10\ninf,11\n", "row 2 (line 3) has a non-finite x_m"),
    ("x_m,depth_m\n0,10\n1,11\n2,12\n3,12\n3,13\n", "x_m not increasing at row 5"),
    ("x_m,depth_m\n0,10\n2,11\n1,12\n", "x_m not increasing at row 3"),
    ("x_m,depth_m\n0,10\n1,-0.5\n", "row 2 (line 3) has a negative depth"),
    ("x_m,x_m,depth_m\n0,0,1\n1,1,1\n", "appears more than once"),
]


@pytest.mark.parametrize(("text", "words"), BAD_CSVS)
def test_bad_csv(tmp_path: Path, text: str, words: str) -> None:
    p = _write(tmp_path, text)
    with pytest.raises(SeabedError) as info:
        load_csv(p)
    msg = str(info.value)
    assert words in msg
    assert msg.startswith(str(p))
    assert "\n" not in msg


def test_missing_csv(tmp_path: Path) -> None:
    with pytest.raises(SeabedError, match="nope.csv: file not found"):
        load_csv(tmp_path / "nope.csv")
    with pytest.raises(SeabedError, match="not a regular file"):
        load_csv(tmp_path)


def test_nonuniform_csv_is_resampled(tmp_path: Path) -> None:
    steps = np.tile([0.7, 1.3], 10)
    x = 10.0 + np.concatenate([[0.0], np.cumsum(steps)])  # 10 .. 30 m, median step 1.0 m
    z = 20.0 + 0.25 * (x - 10.0)
    text = "x_m,depth_m\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(x, z, strict=True))
    s = load_csv(_write(tmp_path, text))
    assert s.spacing == pytest.approx(1.0)
    np.testing.assert_allclose(s.x, np.arange(21.0), atol=1e-12)
    np.testing.assert_allclose(s.depth, 20.0 + 0.25 * s.x, atol=1e-12)
    assert "resampled from non-uniform spacing (0.7..1.3 m) to 1 m" in s.source
    assert "shifted by -10 m" in s.source


def test_nearly_uniform_csv_left_alone(tmp_path: Path) -> None:
    x = np.arange(11.0) * 2.0
    x[5] += 1e-7  # 5e-8 relative to the 2 m spacing
    text = "x_m,depth_m\n" + "".join(f"{a:.17g},30\n" for a in x)
    s = load_csv(_write(tmp_path, text))
    assert "resampled" not in s.source
    assert s.x[5] == x[5]


# ---------------------------------------------------------------------------
# grids and transects
# ---------------------------------------------------------------------------


def _plane_grid(tmp_path: Path, nan_col: int | None = None) -> tuple[Path, float, float]:
    dx, dy = 2.0, 3.0
    rows, cols = np.mgrid[0:40, 0:50]
    depth = 20.0 + 0.03 * (cols * dx) - 0.02 * (rows * dy)
    if nan_col is not None:
        depth[:, nan_col] = np.nan
    p = tmp_path / "plane.npz"
    np.savez(
        p,
        depth=depth.astype(np.float64),
        dx=dx,
        dy=dy,
        x0_utm33N=500000.0,
        y0_utm33N=6000000.0,
        note="synthetic plane",
    )
    return p, dx, dy


def test_load_grid_fields(tmp_path: Path) -> None:
    p, dx, dy = _plane_grid(tmp_path)
    g = load_grid(p)
    assert (g.ny, g.nx) == (40, 50)
    assert (g.dx, g.dy) == (dx, dy)
    assert (g.x0, g.y0, g.crs) == (500000.0, 6000000.0, "utm33N")
    assert g.note == "synthetic plane"
    assert g.width_m == pytest.approx(98.0)
    assert g.height_m == pytest.approx(117.0)
    assert g.to_local(500010.0, 6000020.0) == (10.0, 20.0)


def test_cut_transect_plane_is_exact(tmp_path: Path) -> None:
    g = load_grid(_plane_grid(tmp_path)[0])

    def plane(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return 20.0 + 0.03 * x - 0.02 * y

    for start, end, h in [
        ((3.3, 7.9), (91.2, 110.4), 1.0),
        ((98.0, 117.0), (0.0, 0.0), 0.37),  # corner to corner, on the boundary
        ((10.0, 50.0), (10.0, 60.0), 2.5),  # along a grid line
    ]:
        t = cut_transect(g, start, end, spacing_m=h, name="plane")
        length = math.dist(start, end)
        assert t.spacing == pytest.approx(h)
        assert t.x[-1] <= length + 1e-9 and length - t.x[-1] < h
        u = (np.array(end) - np.array(start)) / length
        xs = start[0] + t.x * u[0]
        ys = start[1] + t.x * u[1]
        np.testing.assert_allclose(t.depth, plane(xs, ys), rtol=0, atol=1e-11)
    assert t.name == "plane"
    assert "bilinear" in t.source


def test_cut_transect_across_nan_fails(tmp_path: Path) -> None:
    g = load_grid(_plane_grid(tmp_path, nan_col=20)[0])  # no data at x = 40 m
    # from x = 10 m eastward: samples with weight on column 20 start beyond x = 38 m
    with pytest.raises(SeabedError, match=r"no data at along-track 29 m"):
        cut_transect(g, (10.0, 30.0), (80.0, 30.0))
    # a transect west of the gap is fine
    t = cut_transect(g, (0.0, 30.0), (38.0, 30.0))
    assert np.all(np.isfinite(t.depth))


def test_cut_transect_rejects_bad_segments(tmp_path: Path) -> None:
    g = load_grid(_plane_grid(tmp_path)[0])
    with pytest.raises(SeabedError, match="end .* leaves the grid"):
        cut_transect(g, (10.0, 10.0), (10.0, 200.0))
    with pytest.raises(SeabedError, match="start .* leaves the grid"):
        cut_transect(g, (-0.5, 10.0), (10.0, 10.0))
    with pytest.raises(SeabedError, match="coincide"):
        cut_transect(g, (10.0, 10.0), (10.0, 10.0))
    with pytest.raises(SeabedError, match="spacing"):
        cut_transect(g, (10.0, 10.0), (20.0, 10.0), spacing_m=0.0)
    with pytest.raises(SeabedError, match="finite"):
        cut_transect(g, (np.nan, 10.0), (20.0, 10.0))


def test_bad_grids(tmp_path: Path) -> None:
    cases: list[tuple[dict[str, object], str]] = [
        ({"dx": 1.0, "dy": 1.0}, "key 'depth' missing"),
        ({"depth": np.ones((3, 3)), "dy": 1.0}, "key 'dx' missing"),
        ({"depth": np.ones(3), "dx": 1.0, "dy": 1.0}, "2-D"),
        ({"depth": np.ones((1, 3)), "dx": 1.0, "dy": 1.0}, "at least 2 x 2"),
        ({"depth": np.ones((3, 3)), "dx": -1.0, "dy": 1.0}, "'dx' must be > 0"),
        ({"depth": np.ones((3, 3)), "dx": [1.0, 2.0], "dy": 1.0}, "scalar"),
        ({"depth": np.full((3, 3), np.nan), "dx": 1.0, "dy": 1.0}, "no data"),
        ({"depth": np.full((3, 3), np.inf), "dx": 1.0, "dy": 1.0}, "infinite"),
        ({"depth": np.ones((3, 3)), "dx": 1.0, "dy": 1.0, "x0_utm1N": 0.0}, "origin"),
    ]
    for i, (arrays, words) in enumerate(cases):
        p = tmp_path / f"g{i}.npz"
        np.savez(p, **arrays)  # type: ignore[arg-type]
        with pytest.raises(SeabedError, match=words) as info:
            load_grid(p)
        assert str(p) in str(info.value)
    with pytest.raises(SeabedError, match="file not found"):
        load_grid(tmp_path / "missing.npz")
    junk = _write(tmp_path, "not a zip", "junk.npz")
    with pytest.raises(SeabedError, match="npz"):
        load_grid(junk)


def test_monterey_transect() -> None:
    _bathy()
    m = sb.monterey_canyon_transect()
    assert m.name == "monterey"
    assert 1500.0 <= m.length <= 2000.0
    assert np.all(np.isfinite(m.depth))
    assert float(np.ptp(m.depth)) >= 60.0
    deepest = m.x[np.argmax(m.depth)]
    assert m.length / 4 < deepest < 3 * m.length / 4  # canyon floor in the middle
    assert m.depth.max() - max(m.depth[0], m.depth[-1]) >= 60.0
    assert m.max_slope_deg(1.0) > 30.0
    assert m.max_slope_deg(10.0) > 30.0


def test_portsmouth_cut_matches_shipped_csv(portsmouth_grid: Grid) -> None:
    """The shipped CSV is a 1 m bilinear cut of the Portsmouth grid.

    With the README's endpoints, which are rounded to whole metres, the cut
    agrees only loosely (the line is offset by up to ~0.5 m across sand
    ripples). Least squares on the CSV recovers the actual line: start
    (361045.263, 4769395.515), azimuth 28 deg, 664 m; cut along it, the grid
    reproduces the CSV to its 1 mm rounding, which also confirms that the npz
    origin ``x0_utm19N``/``y0_utm19N`` is the first cell centre.
    """
    g = portsmouth_grid
    assert g.crs == "utm19N"
    shipped = sb.portsmouth_transect()

    loose = cut_transect(g, g.to_local(361045.0, 4769396.0), g.to_local(361357.0, 4769982.0))
    n = loose.x.size  # 664 samples: the rounded segment is 663.88 m long
    assert n in (664, 665)
    diff = loose.depth - shipped.depth[:n]
    assert float(np.sqrt(np.mean(diff**2))) < 0.05
    assert float(np.max(np.abs(diff))) < 0.25
    assert np.corrcoef(loose.depth, shipped.depth[:n])[0, 1] > 0.999

    az = math.radians(28.0)
    start = np.array([361045.263, 4769395.515])
    end = start + 664.0 * np.array([math.sin(az), math.cos(az)])
    exact = cut_transect(g, g.to_local(*start), g.to_local(*end))
    assert exact.x.size == shipped.x.size
    np.testing.assert_allclose(exact.depth, shipped.depth, rtol=0, atol=1e-3)


def test_grid_to_local_refuses_web_mercator() -> None:
    g = Grid(depth=np.ones((2, 2)), dx=1.0, dy=1.0, x0=0.0, y0=0.0, crs="epsg3857")
    with pytest.raises(SeabedError, match="epsg3857"):
        g.to_local(1.0, 1.0)


# ---------------------------------------------------------------------------
# locating data, CLI mapping
# ---------------------------------------------------------------------------


def test_bathymetry_dir_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(sb.BATHYMETRY_ENV, str(tmp_path))
    assert sb.bathymetry_dir() == tmp_path.resolve()
    with pytest.raises(SeabedError, match="portsmouth_transect.csv"):
        sb.portsmouth_transect()
    monkeypatch.setenv(sb.BATHYMETRY_ENV, str(tmp_path / "absent"))
    with pytest.raises(SeabedError, match="BOTTOMFOLLOW_BATHYMETRY"):
        sb.bathymetry_dir()


def test_resolve_seabed(tmp_path: Path) -> None:
    assert resolve_seabed("sinusoid").analytic == "sinusoid"
    p = _write(tmp_path, "x_m,depth_m\n0,5\n1,6\n", "mine.csv")
    assert resolve_seabed(str(p)).name == "mine"
    with pytest.raises(SeabedError, match="file not found"):
        resolve_seabed(str(tmp_path / "bering"))
    with pytest.raises(SeabedError, match="empty"):
        resolve_seabed("  ")
    _bathy()
    assert resolve_seabed("portsmouth").name == "portsmouth"
    assert resolve_seabed("bering").name == "bering"
    assert resolve_seabed("monterey").name == "monterey"
    assert resolve_seabed("monterey_flank").name == "monterey_flank"


def test_resolve_grid_cut() -> None:
    """``GRID.npz:X0,Y0:X1,Y1``: the named flank transect, by coordinates."""
    _bathy()
    cut = resolve_seabed("monterey_canyon_grid.npz:1536,366:873,813")
    flank = resolve_seabed("monterey_flank")
    np.testing.assert_array_equal(cut.depth, flank.depth)
    assert cut.spacing == 1.0
    full = str(sb.bathymetry_dir() / "monterey_canyon_grid.npz") + ":1536,366:873,813"
    np.testing.assert_array_equal(resolve_seabed(full).depth, flank.depth)
    for bad, why in (("monterey_canyon_grid.npz:1,2", "expected GRID.npz"),
                     ("monterey_canyon_grid.npz:a,b:1,2", "not two numbers"),
                     ("monterey_canyon_grid.npz:1,2,3:4,5", "expected GRID.npz"),
                     ("nofile.npz:1,2:3,4", "not found"),
                     ("monterey_canyon_grid.npz:1,2:99999,3", "leaves the grid")):
        with pytest.raises(SeabedError, match=why):
            resolve_seabed(bad)


# ---------------------------------------------------------------------------
# Fourier fit
# ---------------------------------------------------------------------------


def test_fourier_fit_recovers_coefficients() -> None:
    T = 100.0
    A0, amps, phases = 50.0, np.array([3.0, 1.5, 0.4]), np.array([0.3, -1.2, 2.5])
    x = np.arange(0.0, 600.0 + 0.25, 0.25)
    k = 2.0 * np.pi * np.arange(1, 4) / T
    z = A0 + (amps[:, None] * np.sin(k[:, None] * x + phases[:, None])).sum(axis=0)
    s = Seabed(x=x, depth=z, name="synthetic")
    fit = fourier_fit(s, 3, T, 123.4, 371.0)  # window not a multiple of T
    assert fit.A0 == pytest.approx(A0, abs=1e-9)
    np.testing.assert_allclose(fit.amplitudes, amps, atol=1e-9)
    np.testing.assert_allclose(fit.phases, phases, atol=1e-9)
    assert fit.rms_residual_m < 1e-9
    np.testing.assert_allclose(fit.evaluate(x), z, atol=1e-9)
    assert fit(10.0) == pytest.approx(float(z[40]), abs=1e-9)
    F = np.array([1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0])
    assert F @ fit.exo_state(10.0) == pytest.approx(float(z[40]), abs=1e-9)

    # fewer harmonics than the data, window of whole periods (orthogonal samples):
    # the N = 1 terms are still exact
    low = fourier_fit(s, 1, T, 0.0, 300.0 - 0.25)
    assert low.A0 == pytest.approx(A0, abs=1e-9)
    assert low.amplitudes[0] == pytest.approx(3.0, abs=1e-9)
    assert low.rms_residual_m > 0.5
    mean_only = fourier_fit(s, 0, T, 0.0, 100.0)
    assert mean_only.A0 == pytest.approx(float(np.mean(z[x <= 100.0])))


def test_fourier_fit_paper_sinusoid_and_errors() -> None:
    s = sinusoid()
    fits = [fourier_fit(s, n, 100.0, 0.0, 100.0) for n in (1, 2)]
    assert fits[1].rms_residual_m <= fits[0].rms_residual_m
    with pytest.raises(SeabedError, match="outside"):
        fourier_fit(s, 1, 100.0, 1900.0, 2100.0)
    with pytest.raises(SeabedError, match="x0 < x1"):
        fourier_fit(s, 1, 100.0, 50.0, 50.0)
    with pytest.raises(SeabedError, match="needs at least 5"):
        fourier_fit(s, 2, 100.0, 0.0, 0.3)
    with pytest.raises(SeabedError, match="horizon"):
        fourier_fit(s, 1, 0.0, 0.0, 100.0)
    with pytest.raises(SeabedError, match="n_harmonics"):
        fourier_fit(s, -1, 100.0, 0.0, 100.0)
