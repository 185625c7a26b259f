"""Reading survey files (BAG, GeoTIFF, XYZ, npz): the originals give the shipped grids."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest
import tifffile

from bottomfollow.designer.seabed import Grid, SeabedError, load_grid
from bottomfollow.designer.seabed.survey import read_survey, read_survey_tiles

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "tests" / "data" / "bathymetry_raw"
SHIPPED = ROOT / "designer" / "seabed" / "data"
MONTEREY = RAW / "dave_monterey"

#: x pixel size of the Monterey tiles in EPSG:3857 metres (their ModelTransformationTag).
MONTEREY_SX = 10.30736033897847
MONTEREY_SY_ROWS = (12.871591694913489, 12.873272372875363)  # south and north tile rows


def _same_depth(got: Grid, want: Grid) -> None:
    assert got.depth.shape == want.depth.shape
    np.testing.assert_array_equal(np.isnan(got.depth), np.isnan(want.depth))
    ok = ~np.isnan(want.depth)
    np.testing.assert_allclose(got.depth[ok], want.depth[ok], rtol=float(np.finfo(np.float32).eps))


def _one_line_error(path: Path) -> str:
    with pytest.raises(SeabedError) as info:
        read_survey(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg, msg
    return msg


# --- the originals give the shipped grids ------------------------------------------


def test_portsmouth_bag_is_the_shipped_grid() -> None:
    got = read_survey(RAW / "sh2007.bag")
    want = load_grid(SHIPPED / "portsmouth_sh2007_grid.npz")
    _same_depth(got, want)
    assert np.array_equal(got.depth, want.depth, equal_nan=True)  # depth = -elevation exactly
    assert (got.dx, got.dy) == (want.dx, want.dy) == (0.5, 0.5)
    assert (got.x0, got.y0, got.crs) == (want.x0, want.y0, want.crs) == (360973.0, 4769372.0,
                                                                          "utm19N")
    assert got.note == want.note


def test_bering_bag_is_the_shipped_grid() -> None:
    got = read_survey(RAW / "JD211_public_Release_1-4_UTM.bag", name="bering")
    want = load_grid(SHIPPED / "bering_jd211_grid.npz")
    assert got.name == "bering"
    _same_depth(got, want)
    assert (got.dx, got.dy) == (want.dx, want.dy) == (2.0, 2.0)
    assert got.crs == want.crs == "utm2N"
    # the metadata corner is 620153.87288537, 7243549.91172769; the npz rounded it to 0.1 mm
    assert got.x0 == pytest.approx(want.x0, abs=1e-4)
    assert got.y0 == pytest.approx(want.y0, abs=1e-4)
    assert got.note == want.note


@pytest.mark.parametrize("how", ["folder", "tiles"])
def test_monterey_tiles_mosaic_is_the_shipped_grid(how: str) -> None:
    tiles = sorted(MONTEREY.glob("*.tif"))
    assert len(tiles) == 4
    got = read_survey(MONTEREY) if how == "folder" else read_survey_tiles(reversed(tiles))
    want = load_grid(SHIPPED / "monterey_canyon_grid.npz")
    assert got.depth.shape == (227, 227)
    assert np.array_equal(got.depth, want.depth, equal_nan=True)
    assert got.crs == want.crs == "epsg3857"
    # ground metres: EPSG:3857 metres x cos(36.8 deg)
    assert got.dx == pytest.approx(want.dx, rel=1e-6)
    assert got.dx == pytest.approx(MONTEREY_SX * math.cos(math.radians(36.8)), rel=1e-6)
    # the npz took the y pixel as 12.8724 (rounded); the tiles' mean is 12.87243199
    assert got.dy == pytest.approx(want.dy, rel=5e-6)
    assert got.dy / math.cos(math.radians(36.8)) == pytest.approx(
        float(np.mean(MONTEREY_SY_ROWS)), rel=1e-6)
    # RasterPixelIsArea: the npz origin is the corner of the first pixel, ours its centre
    assert got.x0 == pytest.approx(want.x0 + 0.5 * MONTEREY_SX, abs=1e-6)
    assert got.y0 == pytest.approx(want.y0 + 0.5 * MONTEREY_SY_ROWS[0], abs=1e-6)


def test_one_monterey_tile_is_the_south_west_block() -> None:
    tile = read_survey(MONTEREY / "MontereyBay.R_-121.825_-121.815_36.790_36.800.epsg3857.tif")
    want = load_grid(SHIPPED / "monterey_canyon_grid.npz")
    assert tile.depth.shape == (119, 119)
    assert np.array_equal(tile.depth, want.depth[:119, :119])


def test_npz_reads_as_load_grid() -> None:
    path = SHIPPED / "portsmouth_sh2007_grid.npz"
    got, want = read_survey(path), load_grid(path)
    assert np.array_equal(got.depth, want.depth, equal_nan=True)
    assert (got.dx, got.dy, got.x0, got.y0, got.crs) == (want.dx, want.dy, want.x0, want.y0,
                                                         want.crs)


# --- XYZ ----------------------------------------------------------------------------


def _small_grid() -> Grid:
    rng = np.random.default_rng(3)
    depth = 20.0 + rng.uniform(0.0, 5.0, (4, 6))
    depth[1, 2] = depth[3, 0] = np.nan
    return Grid(depth=depth, dx=2.5, dy=1.5, x0=350000.0, y0=4760000.0)


@pytest.mark.parametrize("style", ["xyz_elevation", "csv_depth"])
def test_xyz_round_trip(tmp_path: Path, style: str) -> None:
    g = _small_grid()
    rows, cols = np.nonzero(~np.isnan(g.depth))
    order = np.random.default_rng(5).permutation(rows.size)  # any point order
    lines = []
    for k in order:
        r, c = rows[k], cols[k]
        x, y, z = g.x0 + c * g.dx, g.y0 + r * g.dy, g.depth[r, c]
        if style == "xyz_elevation":
            lines.append(f"{x:.3f} {y:.3f} {-z:.6f}")  # elevations, negative: flipped
        else:
            lines.append(f"{x:.3f},{y:.3f},{z:.6f}")
    if style == "xyz_elevation":
        path = tmp_path / "small.xyz"
        path.write_text("# a small grid\n" + "\n".join(lines) + "\n")
    else:
        path = tmp_path / "small.csv"
        path.write_text("easting,northing,depth\n" + "\n".join(lines) + "\n")
    got = read_survey(path)
    np.testing.assert_array_equal(np.isnan(got.depth), np.isnan(g.depth))
    np.testing.assert_allclose(got.depth, g.depth, atol=1e-6, equal_nan=True)
    assert got.dx == pytest.approx(g.dx) and got.dy == pytest.approx(g.dy)
    assert (got.x0, got.y0) == (g.x0, g.y0)


def test_xyz_with_both_signs_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "mixed.xyz"
    path.write_text("0 0 -1\n1 0 2\n0 1 3\n1 1 4\n")
    assert "both signs" in _one_line_error(path)


def test_xyz_off_a_regular_grid_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "scatter.xyz"
    path.write_text("0 0 1\n1 0 2\n0 1 3\n1.37 1 4\n")
    assert "regular grid" in _one_line_error(path)


# --- GeoTIFF conventions --------------------------------------------------------------


def _geotiff(path: Path, data: np.ndarray, keys: list[int], *, scale: tuple[float, ...] | None,
             tie: tuple[float, ...] | None, nodata: str | None = None) -> Path:
    tags: list[tuple[int, str, int, object, bool]] = [
        (34735, "H", len(keys), tuple(keys), False)
    ]
    if scale is not None:
        tags.append((33550, "d", 3, scale, False))
    if tie is not None:
        tags.append((33922, "d", 6, tie, False))
    if nodata is not None:
        tags.append((42113, "s", 0, nodata, False))
    tifffile.imwrite(path, data.astype(np.float32), extratags=tags)
    return path


GEOGRAPHIC = [1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326]
UTM33N = [1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32633]


def test_geotiff_north_up_utm_with_nodata(tmp_path: Path) -> None:
    data = -np.arange(12.0).reshape(3, 4) - 10.0  # row 0 = north (pixel-scale convention)
    data[0, 3] = -9999.0
    path = _geotiff(tmp_path / "utm.tif", data, UTM33N, scale=(2.0, 3.0, 0.0),
                    tie=(0.0, 0.0, 0.0, 500000.0, 6000000.0, 0.0), nodata="-9999")
    g = read_survey(path)
    assert g.crs == "utm33N" and (g.dx, g.dy) == (2.0, 3.0)
    assert np.isnan(g.depth[2, 3]) and np.isnan(g.depth).sum() == 1
    np.testing.assert_array_equal(g.depth[0], -data[2])  # south row first
    assert (g.x0, g.y0) == (500001.0, 6000000.0 - 3.0 * 2.5)  # centre of the south-west pixel


def test_geotiff_degrees_with_a_scale(tmp_path: Path) -> None:
    data = np.full((3, 3), -50.0)
    path = _geotiff(tmp_path / "deg.tif", data, GEOGRAPHIC, scale=(1e-4, 1e-4, 0.0),
                    tie=(0.0, 0.0, 0.0, -122.0, 36.0 + 1.5e-4, 0.0))
    g = read_survey(path)
    assert g.crs == "epsg4326"
    lat = math.radians(36.0)  # grid centre
    assert g.dx == pytest.approx(math.radians(1e-4) * 6378137.0 * math.cos(lat), rel=3e-3)
    assert g.dy == pytest.approx(math.radians(1e-4) * 6371000.0, rel=5e-3)
    assert np.all(g.depth == 50.0)


@pytest.mark.parametrize("scale", [None, (0.0, 0.0, 0.0)])
def test_geotiff_degrees_without_a_usable_scale_is_refused(
    tmp_path: Path, scale: tuple[float, ...] | None
) -> None:
    path = _geotiff(tmp_path / "deg.tif", np.full((3, 3), -5.0), GEOGRAPHIC, scale=scale,
                    tie=(0.0, 0.0, 0.0, -122.0, 36.0, 0.0))
    assert "cell size" in _one_line_error(path)


def test_plain_tiff_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "photo.tif"
    tifffile.imwrite(path, np.zeros((4, 4), np.uint8))
    assert "not a survey" in _one_line_error(path)


def test_disagreeing_tiles_are_refused(tmp_path: Path) -> None:
    data = np.full((4, 4), -10.0)
    a = _geotiff(tmp_path / "a.tif", data, UTM33N, scale=(1.0, 1.0, 0.0),
                 tie=(0.0, 0.0, 0.0, 0.0, 4.0, 0.0))
    b = _geotiff(tmp_path / "b.tif", data - 1.0, UTM33N, scale=(1.0, 1.0, 0.0),
                 tie=(0.0, 0.0, 0.0, 2.0, 4.0, 0.0))  # overlaps a by two columns
    with pytest.raises(SeabedError, match="disagrees"):
        read_survey_tiles([a, b])
    c = _geotiff(tmp_path / "c.tif", data, UTM33N, scale=(1.0, 1.0, 0.0),
                 tie=(0.0, 0.0, 0.0, 2.0, 4.0, 0.0))
    g = read_survey_tiles([a, c])
    assert g.depth.shape == (4, 6) and np.all(g.depth == 10.0)


# --- not a survey -------------------------------------------------------------------


def test_text_that_is_not_a_survey(tmp_path: Path) -> None:
    path = tmp_path / "notes.txt"
    path.write_text("Dear colleague,\nplease find the survey attached.\nRegards\n")
    assert "not a survey" in _one_line_error(path)


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.xyz"
    path.write_bytes(b"")
    assert "empty" in _one_line_error(path)


def test_binary_and_hdf5_that_are_not_surveys(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bag"
    junk.write_bytes(bytes(range(256)) * 4)
    assert "not a survey" in _one_line_error(junk)
    h5 = tmp_path / "other.h5"
    with h5py.File(h5, "w") as f:
        f["x"] = np.zeros(3)
    assert "not a BAG" in _one_line_error(h5)


def test_missing_file(tmp_path: Path) -> None:
    assert "not found" in _one_line_error(tmp_path / "nowhere.bag")
