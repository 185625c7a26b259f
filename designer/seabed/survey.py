"""Survey files as they come: BAG, GeoTIFF (also tiled), ASCII XYZ/CSV point grids, ``.npz``.

:func:`read_survey` reads one file (or a folder of GeoTIFF tiles) into a
:class:`~bottomfollow.designer.seabed.grid.Grid`: depth in metres positive
down, NaN where there is no data, row 0 = southern edge, column 0 = western
edge, cell centres, ``dx``/``dy`` in ground metres, and the projected position
of the first (south-western) cell centre as ``x0``/``y0`` with a CRS label.
:func:`read_survey_tiles` mosaics several tiles of one grid.

The format is told by the content (HDF5, TIFF and ZIP signatures), a text
file is read as an XYZ point grid; anything else is refused with a one-line
:class:`~bottomfollow.designer.seabed.profile.SeabedError` naming the file.

Formats
-------
BAG (``.bag``, HDF5, read with h5py)
    ``BAG_root/elevation`` (metres positive **up**, no-data value 1e6, row 0
    south) gives ``depth = -elevation``. The XML in ``BAG_root/metadata``
    gives the cell size (``resolution`` of the ``row`` and ``column``
    dimensions), the first cell centre (the first ``gml:coordinates`` corner
    point), the CRS (UTM zone from the WKT or the ``zone`` element) and the
    vertical datum (for the note).
GeoTIFF (``.tif``/``.tiff``, read with tifffile)
    The pixel size and position from ModelPixelScaleTag (33550) with
    ModelTiepointTag (33922), or from ModelTransformationTag (34264); the CRS
    from GeoKeyDirectoryTag (34735); the no-data value from GDAL_NODATA
    (42113). With the pixel-scale tags a positive y scale means row 0 is the
    northern edge (the GeoTIFF convention); with the transformation matrix
    the sign of its y term says it. Rows and columns are flipped as needed.
    For RasterPixelIsArea (the default) the tie point is the outer corner of
    the first pixel and the first cell centre is half a pixel in.
    Cell sizes in ground metres: UTM and other metric CRSs as they are;
    EPSG:3857 (Web Mercator) metres times ``cos(latitude)`` of the grid
    centre; geographic degrees by a local equirectangular approximation at
    the grid centre (WGS 84 meridional and prime-vertical radii). A grid
    without a usable pixel size is refused.
ASCII point grid (``.xyz``/``.txt``/``.csv``, any text)
    One point a line, the first three numeric columns ``x y z`` (easting,
    northing in metres, and depth or elevation in metres), separated by
    commas, semicolons, tabs or spaces; ``#`` comment lines and one header
    line are allowed. The grid is inferred from the unique coordinates (it
    must be regular; missing points become NaN). Sign rule: if the header
    names the third column a depth (``depth``) it is taken as positive down,
    if it names an elevation (``elev``, ``height``, ``alt``) as positive up;
    otherwise values all ``<= 0`` are elevations (negated to depths) and
    values all ``>= 0`` are depths; mixed signs are refused.
GeoTIFF values follow the same sign rule (no header).
``.npz``
    The project's grid format, read by
    :func:`~bottomfollow.designer.seabed.grid.load_grid`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from .grid import Grid, load_grid
from .profile import SeabedError
from .readers import (
    BAG_NODATA,
    Raster,
    one_line,
    read_bag,
    read_geotiff,
    read_xyz,
)

__all__ = ["BAG_NODATA", "read_survey", "read_survey_tiles"]


#: WGS 84 semi-major axis (m), also the sphere of EPSG:3857.
_WGS84_A = 6378137.0
#: WGS 84 first eccentricity squared.
_WGS84_E2 = 6.69437999014e-3

_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_TIFF_MAGICS = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")
_ZIP_MAGIC = b"PK\x03\x04"
_TIFF_SUFFIXES = (".tif", ".tiff")

#: Place of a tile in a mosaic: offsets must be this close to whole cells.
_TILE_ALIGN_CELLS = 0.05
#: Neighbouring tiles' cell sizes (CRS units) must agree to this relative tolerance.
_TILE_SCALE_RTOL = 1.0e-3
#: Overlapping tiles must agree to this (m).
_TILE_AGREE_M = 1.0e-3




# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------


def read_survey(path: str | os.PathLike[str], *, name: str | None = None) -> Grid:
    """Read a survey file (or a folder of GeoTIFF tiles) into a grid.

    Parameters
    ----------
    path : str or os.PathLike
        A BAG, GeoTIFF, ASCII XYZ/CSV point grid or ``.npz`` file, told by
        its content; or a folder, whose ``*.tif``/``*.tiff`` files are read
        as tiles of one grid (:func:`read_survey_tiles`).
    name : str or None
        Label of the grid (default: the path as given).

    Returns
    -------
    Grid
        Depth (m, positive down, NaN = no data), row 0 south, column 0 west,
        ``dx``/``dy`` in ground metres, origin ``x0``/``y0`` of the first cell
        centre in the file's CRS (``crs`` e.g. ``"utm19N"``, ``"epsg3857"``).

    Raises
    ------
    SeabedError
        One line naming the file: missing, empty, not a survey, a survey
        without a usable cell size, or bad values.
    """
    p = Path(path)
    fname = str(path)
    label = name or fname
    if p.is_dir():
        tiles = sorted(q for q in p.iterdir() if q.suffix.lower() in _TIFF_SUFFIXES)
        if not tiles:
            raise SeabedError(f"{fname}: folder has no GeoTIFF tiles (*.tif, *.tiff)")
        return read_survey_tiles(tiles, name=label)
    kind = _sniff(p, fname)
    if kind == "npz":
        grid = load_grid(p)
        return dataclasses.replace(grid, name=label) if name else grid
    return _to_grid(_read_raster(p, fname, kind), label)


def read_survey_tiles(
    paths: Iterable[str | os.PathLike[str]], *, name: str | None = None
) -> Grid:
    """Mosaic tiles of one survey grid (GeoTIFF, BAG or XYZ) into one grid.

    The tiles must share the CRS and, to 0.1 %, the cell size; each must sit
    on the common lattice (to 5 % of a cell). Where tiles overlap, their data
    must agree to 1 mm; a cell without data in one tile takes the other's.
    Cells covered by no tile are NaN. The mosaic's cell size in the CRS is
    the spacing between its first and last cell centres over the number of
    cells between them, then converted to ground metres at the mosaic centre.

    Parameters
    ----------
    paths : iterable of str or os.PathLike
        Tile files (at least one).
    name : str or None
        Label of the grid (default: the first path and the tile count).

    Returns
    -------
    Grid
        The mosaic, as :func:`read_survey` would give it for one file.

    Raises
    ------
    SeabedError
        If there is no tile, a tile cannot be read (:func:`read_survey`), the
        tiles are in different CRSs, cell sizes or lattices, or their
        overlaps disagree.
    """
    plist = [Path(q) for q in paths]
    if not plist:
        raise SeabedError("read_survey_tiles: no tiles given")
    label = name or (str(plist[0]) if len(plist) == 1 else f"{plist[0]} (+{len(plist) - 1} tiles)")
    rasters: list[Raster] = []
    for q in plist:
        kind = _sniff(q, str(q))
        if kind == "npz":
            raise SeabedError(
                f"{q}: .npz grids cannot be mosaicked (use GeoTIFF, BAG or XYZ tiles)"
            )
        rasters.append(_read_raster(q, str(q), kind))
    if len(rasters) == 1:
        return _to_grid(rasters[0], label)
    return _to_grid(_mosaic(rasters), label)


# ---------------------------------------------------------------------------
# format detection
# ---------------------------------------------------------------------------


def _sniff(p: Path, fname: str) -> str:
    if not p.is_file():
        raise SeabedError(f"{fname}: file not found")
    try:
        with p.open("rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        raise SeabedError(f"{fname}: cannot read ({one_line(exc)})") from None
    if not head:
        raise SeabedError(f"{fname}: empty file, not a survey")
    if head.startswith(_HDF5_MAGIC):
        return "bag"
    if head[:4] in _TIFF_MAGICS:
        return "tiff"
    if head.startswith(_ZIP_MAGIC):
        return "npz"
    if b"\x00" in head:
        raise SeabedError(
            f"{fname}: not a survey (binary content, not BAG, GeoTIFF, XYZ text or .npz)"
        )
    return "xyz"


def _read_raster(p: Path, fname: str, kind: str) -> Raster:
    if kind == "bag":
        return read_bag(p, fname)
    if kind == "tiff":
        return read_geotiff(p, fname)
    return read_xyz(p, fname)


# ---------------------------------------------------------------------------
# mosaic and conversion to a Grid
# ---------------------------------------------------------------------------


def _mosaic(rasters: Sequence[Raster]) -> Raster:
    ref = rasters[0]
    for r in rasters[1:]:
        if (r.kind, r.crs, r.unit_m, r.sign) != (ref.kind, ref.crs, ref.unit_m, ref.sign):
            raise SeabedError(
                f"{r.label}: tile CRS {r.crs or r.kind} differs from {ref.label} "
                f"({ref.crs or ref.kind})"
            )
        for a, b, ax in ((r.sx, ref.sx, "x"), (r.sy, ref.sy, "y")):
            if abs(a - b) > _TILE_SCALE_RTOL * b:
                raise SeabedError(
                    f"{r.label}: tile {ax} cell size {a:g} differs from {ref.label} ({b:g})"
                )
    sx = float(np.mean([r.sx for r in rasters]))
    sy = float(np.mean([r.sy for r in rasters]))
    xmin = min(r.x0 for r in rasters)
    ymin = min(r.y0 for r in rasters)
    offs: list[tuple[int, int]] = []
    for r in rasters:
        fc, fr = (r.x0 - xmin) / sx, (r.y0 - ymin) / sy
        c, w = round(fc), round(fr)
        if abs(fc - c) > _TILE_ALIGN_CELLS or abs(fr - w) > _TILE_ALIGN_CELLS:
            raise SeabedError(
                f"{r.label}: tile is off the lattice of {ref.label} by "
                f"({fc - c:.3f}, {fr - w:.3f}) cells"
            )
        offs.append((w, c))
    ny = max(w + r.values.shape[0] for r, (w, _) in zip(rasters, offs, strict=True))
    nx = max(c + r.values.shape[1] for r, (_, c) in zip(rasters, offs, strict=True))
    out = np.full((ny, nx), np.nan)
    owner = np.full((ny, nx), -1, dtype=np.int64)
    for k, (r, (w, c)) in enumerate(zip(rasters, offs, strict=True)):
        h, wd = r.values.shape
        dst = out[w : w + h, c : c + wd]
        own = owner[w : w + h, c : c + wd]
        both = np.isfinite(dst) & np.isfinite(r.values)
        if np.any(both):
            diff = np.abs(dst[both] - r.values[both])
            if float(diff.max()) > _TILE_AGREE_M:
                other = rasters[int(own[both][int(np.argmax(diff))])].label
                raise SeabedError(
                    f"{r.label}: tile disagrees with {other} in their overlap by up to "
                    f"{float(diff.max()):g} m"
                )
        new = np.isfinite(r.values) & ~np.isfinite(dst)
        dst[new] = r.values[new]
        own[new] = k
    # first and last cell centres of the mosaic, as the tiles place them
    top = max(r.y0 + (r.values.shape[0] - 1) * r.sy for r in rasters)
    right = max(r.x0 + (r.values.shape[1] - 1) * r.sx for r in rasters)
    sx_m = (right - xmin) / (nx - 1) if nx > 1 else sx
    sy_m = (top - ymin) / (ny - 1) if ny > 1 else sy
    rows = len({w for w, _ in offs})
    cols = len({c for _, c in offs})
    what = f"{rows}x{cols} mosaic of {len(rasters)} tiles ({ref.what or ref.kind})"
    return Raster(values=out, x0=xmin, y0=ymin, sx=sx_m, sy=sy_m, kind=ref.kind, crs=ref.crs,
                   unit_m=ref.unit_m, sign=ref.sign, vdatum=ref.vdatum, what=what,
                   label=ref.label)


def _to_grid(r: Raster, label: str) -> Grid:
    ny, nx = r.values.shape
    extra = []
    if r.kind == "mercator":
        yc = r.y0 + 0.5 * (ny - 1) * r.sy
        lat = math.degrees(math.atan(math.sinh(yc / _WGS84_A)))
        k = math.cos(math.radians(lat))
        dx, dy = r.sx * k, r.sy * k
        extra.append(f"{r.what}, dx,dy ground metres = CRS metres x cos({lat:.6f} deg)")
    elif r.kind == "geographic":
        lat = r.y0 + 0.5 * (ny - 1) * r.sy
        if not (-89.0 <= lat <= 89.0) or not (-360.0 <= r.x0 <= 360.0):
            raise SeabedError(
                f"{r.label}: grid in geographic degrees at latitude {lat:g}: no usable cell size"
            )
        phi = math.radians(lat)
        w = math.sqrt(1.0 - _WGS84_E2 * math.sin(phi) ** 2)
        n_rad = _WGS84_A / w
        m_rad = _WGS84_A * (1.0 - _WGS84_E2) / w**3
        dx = math.radians(r.sx) * n_rad * math.cos(phi)
        dy = math.radians(r.sy) * m_rad
        extra.append(f"{r.what}, dx,dy ground metres (equirectangular at {lat:.6f} deg)")
    else:
        dx, dy = r.sx * r.unit_m, r.sy * r.unit_m
        if r.what:
            extra.append(r.what)
    v = r.values
    finite = v[np.isfinite(v)]
    if finite.size == 0:
        raise SeabedError(f"{r.label}: survey has no data (all cells no-data)")
    sign = r.sign
    if sign == "auto":
        lo, hi = float(finite.min()), float(finite.max())
        if hi <= 0.0:
            sign = "up"
        elif lo >= 0.0:
            sign = "down"
        else:
            raise SeabedError(
                f"{r.label}: values of both signs ({lo:g} to {hi:g} m): cannot tell depth "
                "(positive down) from elevation (positive up)"
            )
    if sign == "up":
        v = -v
        if r.what:
            extra.append("depth = -elevation")
    datum = f"m, {r.vdatum}" if r.vdatum else "m"
    note = f"row0=south, col0=west, cell centres, depth positive down ({datum}), NaN=no data"
    if extra:
        note += "; " + "; ".join(extra)
    return Grid(depth=v, dx=dx, dy=dy, x0=r.x0, y0=r.y0, crs=r.crs, note=note, name=label)
