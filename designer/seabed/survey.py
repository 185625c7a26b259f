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
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .grid import Grid, load_grid
from .profile import FloatArray, SeabedError

__all__ = ["BAG_NODATA", "read_survey", "read_survey_tiles"]

#: No-data value of BAG elevation and uncertainty layers.
BAG_NODATA = 1.0e6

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

#: Largest grid (cells) inferred from an XYZ file.
_XYZ_MAX_CELLS = 200_000_000

# GeoTIFF linear units (GeoKey codes) in metres.
_LINEAR_UNITS_M = {9001: 1.0, 9002: 0.3048, 9003: 1200.0 / 3937.0}
_PSEUDO_MERCATOR = (3857, 3785, 900913, 102100, 102113)


def _one_line(exc: BaseException | str) -> str:
    return " ".join(str(exc).split())


@dataclass
class _Raster:
    """A raster of one file in its CRS, normalised to row 0 south, column 0 west."""

    values: FloatArray  # raw values (m), NaN = no data; sign not yet resolved
    x0: float  # first (south-western) cell centre, CRS units
    y0: float
    sx: float  # cell size east and north, CRS units, > 0
    sy: float
    kind: str  # "metric" | "mercator" | "geographic"
    crs: str | None  # origin key suffix (utm19N, epsg3857, epsg4326, ...) or None
    unit_m: float = 1.0  # metres per CRS unit (metric kind)
    sign: str = "auto"  # "up" (elevation), "down" (depth) or "auto" (sign rule)
    vdatum: str | None = None
    what: str = ""  # extra words for the note
    label: str = ""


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
    rasters: list[_Raster] = []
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
        raise SeabedError(f"{fname}: cannot read ({_one_line(exc)})") from None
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


def _read_raster(p: Path, fname: str, kind: str) -> _Raster:
    if kind == "bag":
        return _read_bag(p, fname)
    if kind == "tiff":
        return _read_geotiff(p, fname)
    return _read_xyz(p, fname)


# ---------------------------------------------------------------------------
# BAG
# ---------------------------------------------------------------------------


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _floats(text: str | None) -> float | None:
    try:
        v = float((text or "").strip())
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _bag_resolution(root: ET.Element) -> dict[str, tuple[float, str]]:
    """``{"row": (res, uom), "column": (res, uom)}`` from the axis dimensions."""
    out: dict[str, tuple[float, str]] = {}
    for dim in root.iter():
        if _local(dim.tag) != "MD_Dimension":
            continue
        dname = None
        res = None
        uom = ""
        for el in dim.iter():
            tag = _local(el.tag)
            if tag in ("dimensionName", "MD_DimensionNameTypeCode"):
                txt = (el.attrib.get("codeListValue") or el.text or "").strip()
                if txt:
                    dname = txt.lower()
            elif tag in ("Measure", "value", "Real") and res is None:
                res = _floats(el.text)
                uom = el.attrib.get("uom", "")
            elif tag == "uom_r" and el.text:
                uom = el.text.strip()
        if dname in ("row", "column") and res is not None and dname not in out:
            out[dname] = (res, uom)
    return out


def _bag_crs(root: ET.Element, text: str) -> tuple[str | None, str]:
    """(origin key suffix, kind) from the WKT or the UTM ``zone`` element."""
    m = re.search(r"UTM\s+zone\s+(\d{1,2})\s*([NS])", text, re.IGNORECASE)
    if m:
        return f"utm{int(m.group(1))}{m.group(2).upper()}", "metric"
    m = re.search(r'AUTHORITY\["EPSG",\s*"(32[67])(\d\d)"\]\]\s*$', text, re.MULTILINE)
    if m:
        return f"utm{int(m.group(2))}{'N' if m.group(1) == '326' else 'S'}", "metric"
    codes = [(el.text or "").strip() for el in root.iter() if _local(el.tag) == "code"]
    if any(c.upper() == "UTM" for c in codes):
        zone = next((el.text for el in root.iter() if _local(el.tag) == "zone"), None)
        fn = next((el.text for el in root.iter() if _local(el.tag) == "falseNorthing"), None)
        z = _floats(zone)
        if z is not None and z != 0:
            south = z < 0 or (_floats(fn) or 0.0) >= 5.0e6
            return f"utm{abs(int(z))}{'S' if south else 'N'}", "metric"
    if re.search(r"^\s*GEOGCS\[", text) or any(c.upper() in ("GEO", "GEODETIC") for c in codes):
        return "epsg4326", "geographic"
    return None, "metric"


def _bag_vdatum(root: ET.Element, text: str) -> str | None:
    m = re.search(r'VERT_CS\["([^"]+)"', text)
    if m:
        name = m.group(1)
    else:
        name = None
        for el in root.iter():
            if _local(el.tag) == "verticalDatum":
                codes = [(c.text or "").strip() for c in el.iter() if _local(c.tag) == "code"]
                name = next((c for c in codes if c), None)
                break
    if not name:
        return None
    short = {"mean sea level": "MSL", "mean lower low water": "MLLW", "mean low water": "MLW",
             "lowest astronomical tide": "LAT"}
    return short.get(name.strip().lower(), name.strip())


def _read_bag(p: Path, fname: str) -> _Raster:
    import h5py

    try:
        with h5py.File(p, "r") as h5:
            if "BAG_root/elevation" not in h5:
                raise SeabedError(
                    f"{fname}: HDF5 file without BAG_root/elevation, not a BAG survey"
                )
            elev = np.asarray(h5["BAG_root/elevation"][...])
            meta = h5["BAG_root/metadata"][...] if "BAG_root/metadata" in h5 else None
    except SeabedError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise SeabedError(f"{fname}: not a readable BAG/HDF5 file ({_one_line(exc)})") from None
    if elev.ndim != 2 or not np.issubdtype(elev.dtype, np.number):
        raise SeabedError(f"{fname}: BAG elevation must be a 2-D numeric array, got {elev.shape}")
    if meta is None:
        raise SeabedError(f"{fname}: BAG without BAG_root/metadata: no usable cell size")
    raw = np.asarray(meta).tobytes().replace(b"\x00", b"").strip()  # writers pad with NULs
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise SeabedError(f"{fname}: BAG metadata is not XML ({_one_line(exc)})") from None
    text = "\n".join(t for t in root.itertext())
    res = _bag_resolution(root)
    if "row" not in res or "column" not in res or min(res["row"][0], res["column"][0]) <= 0:
        raise SeabedError(f"{fname}: BAG metadata has no positive row/column resolution")
    crs, kind = _bag_crs(root, text)
    uom = (res["column"][1] or res["row"][1]).strip().lower()
    if uom.startswith("deg") or uom in ("°", "dd"):
        kind, crs = "geographic", crs if crs and crs.startswith("epsg4") else "epsg4326"
    elif uom not in ("", "m", "metre", "meter", "metres", "meters"):
        raise SeabedError(f"{fname}: BAG resolution unit {uom!r} is not metres or degrees")
    corner = None
    for el in root.iter():
        if _local(el.tag) == "coordinates" and el.text and el.text.strip():
            first = el.text.split()[0].split(",")
            if len(first) >= 2:
                corner = (_floats(first[0]), _floats(first[1]))
            break
    if corner is None or corner[0] is None or corner[1] is None:
        raise SeabedError(f"{fname}: BAG metadata has no corner point coordinates")
    values = elev.astype(np.float64)
    values[~np.isfinite(values) | (elev == np.float32(BAG_NODATA))] = np.nan
    return _Raster(
        values=values, x0=corner[0], y0=corner[1], sx=res["column"][0], sy=res["row"][0],
        kind=kind, crs=crs, sign="up", vdatum=_bag_vdatum(root, text), label=fname,
    )


# ---------------------------------------------------------------------------
# GeoTIFF
# ---------------------------------------------------------------------------


def _geokeys(tags: dict[int, Any]) -> dict[int, Any]:
    """Parse GeoKeyDirectoryTag (34735) with its double and ASCII parameter tags."""
    directory = tags.get(34735)
    if directory is None:
        return {}
    d = [int(v) for v in np.ravel(directory)]
    doubles = [float(v) for v in np.ravel(tags.get(34736, ()))]
    ascii_ = tags.get(34737, "")
    if isinstance(ascii_, bytes):
        ascii_ = ascii_.decode("latin-1")
    out: dict[int, Any] = {}
    n = d[3] if len(d) >= 4 else 0
    for i in range(n):
        k = 4 + 4 * i
        if k + 4 > len(d):
            break
        key, loc, count, val = d[k : k + 4]
        if loc == 0:
            out[key] = val
        elif loc == 34736:
            vals = doubles[val : val + count]
            out[key] = vals[0] if count == 1 and vals else vals
        elif loc == 34737:
            out[key] = str(ascii_)[val : val + count].rstrip("|")
    return out


def _read_geotiff(p: Path, fname: str) -> _Raster:
    import tifffile

    try:
        with tifffile.TiffFile(p) as tif:
            page = tif.pages.first
            tags = {t.code: t.value for t in page.tags.values()}
            data = page.asarray()
    except Exception as exc:  # tifffile raises many kinds on corrupt files
        raise SeabedError(f"{fname}: not a readable TIFF ({_one_line(exc)})") from None
    data = np.squeeze(np.asarray(data))
    if data.ndim != 2:
        raise SeabedError(f"{fname}: GeoTIFF must hold one 2-D band, got shape {data.shape}")
    if not np.issubdtype(data.dtype, np.number):
        raise SeabedError(f"{fname}: GeoTIFF values must be numeric, got {data.dtype}")
    ny, nx = data.shape
    keys = _geokeys(tags)
    if not keys and 33550 not in tags and 34264 not in tags:
        raise SeabedError(f"{fname}: TIFF without GeoTIFF tags, not a survey grid")

    # affine map of pixel (col, row) -> CRS (x, y), no rotation
    if 34264 in tags:
        m = [float(v) for v in np.ravel(tags[34264])]
        if len(m) != 16:
            raise SeabedError(f"{fname}: ModelTransformationTag must have 16 values")
        if m[1] != 0.0 or m[4] != 0.0:
            raise SeabedError(f"{fname}: rotated GeoTIFF grids are not supported")
        a, e, cx, cy = m[0], m[5], m[3], m[7]
    elif 33550 in tags and 33922 in tags:
        scale = [float(v) for v in np.ravel(tags[33550])]
        tie = [float(v) for v in np.ravel(tags[33922])]
        if len(scale) < 2 or len(tie) < 6:
            raise SeabedError(f"{fname}: GeoTIFF pixel scale or tie point is incomplete")
        a, e = scale[0], -scale[1]  # GeoTIFF: positive y scale = y decreases down the rows
        cx, cy = tie[3] - tie[0] * a, tie[4] - tie[1] * e
    else:
        raise SeabedError(
            f"{fname}: GeoTIFF without pixel scale and tie point "
            "(ModelPixelScaleTag/ModelTiepointTag or ModelTransformationTag): no usable cell size"
        )
    if not all(math.isfinite(v) for v in (a, e, cx, cy)) or a == 0.0 or e == 0.0:
        raise SeabedError(f"{fname}: GeoTIFF pixel scale ({a:g}, {e:g}) is not a usable cell size")
    if keys.get(1025, 1) != 2:  # RasterPixelIsArea: the tie point is the pixel corner
        cx, cy = cx + 0.5 * a, cy + 0.5 * e

    values = data.astype(np.float64)
    bad = ~np.isfinite(values)
    nodata = tags.get(42113)
    if nodata is not None:
        if isinstance(nodata, bytes):
            nodata = nodata.decode("latin-1")
        nd = _floats(str(nodata).strip().rstrip("\x00"))
        if nd is not None:
            # compare in the file's precision (a float32 raster stores float32(nodata))
            bad |= (data == np.asarray(nd).astype(data.dtype)) if data.dtype.kind == "f" else (
                values == nd
            )
    values[bad] = np.nan
    if a < 0.0:
        values, cx, a = values[:, ::-1], cx + a * (nx - 1), -a
    if e < 0.0:
        values, cy, e = values[::-1, :], cy + e * (ny - 1), -e
    values = np.ascontiguousarray(values)

    model = keys.get(1024)
    pcs = keys.get(3072)
    gcs = keys.get(2048)
    vunit = _LINEAR_UNITS_M.get(int(keys.get(4099, 9001)), None)
    if vunit is None:
        raise SeabedError(f"{fname}: GeoTIFF vertical unit code {keys.get(4099)} is not supported")
    values = values * vunit if vunit != 1.0 else values
    if model == 2 or (pcs is None and gcs is not None):
        code = int(gcs) if gcs is not None and gcs != 32767 else 4326
        return _Raster(values=values, x0=cx, y0=cy, sx=a, sy=e, kind="geographic",
                       crs=f"epsg{code}", what=f"GeoTIFF EPSG:{code} degrees", label=fname)
    if model not in (1, None) and pcs is None:
        raise SeabedError(f"{fname}: GeoTIFF model type {model} is not projected or geographic")
    if pcs is not None and int(pcs) in _PSEUDO_MERCATOR:
        return _Raster(values=values, x0=cx, y0=cy, sx=a, sy=e, kind="mercator",
                       crs="epsg3857", what="GeoTIFF EPSG:3857", label=fname)
    unit = _LINEAR_UNITS_M.get(int(keys.get(3076, 9001)))
    if unit is None:
        raise SeabedError(f"{fname}: GeoTIFF linear unit code {keys.get(3076)} is not supported")
    if pcs is None or int(pcs) == 32767:
        if not keys:
            raise SeabedError(f"{fname}: TIFF without GeoKeys: CRS and cell unit unknown")
        crs = "projected"
    elif 32601 <= int(pcs) <= 32660 or 32701 <= int(pcs) <= 32760:
        crs = f"utm{int(pcs) % 100}{'N' if int(pcs) < 32700 else 'S'}"
    else:
        crs = f"epsg{int(pcs)}"
    return _Raster(values=values, x0=cx, y0=cy, sx=a, sy=e, kind="metric", crs=crs,
                   unit_m=unit, what=f"GeoTIFF {crs}", label=fname)


# ---------------------------------------------------------------------------
# ASCII XYZ / CSV
# ---------------------------------------------------------------------------

_SPLIT = re.compile(r"[,;\s]+")


def _lattice(v: FloatArray, fname: str, axis: str) -> tuple[float, float, np.ndarray]:
    """(first, spacing, integer index) of coordinates on a regular lattice."""
    u = np.unique(v)
    if u.size < 2:
        raise SeabedError(f"{fname}: XYZ grid needs at least 2 distinct {axis} values")
    span = float(u[-1] - u[0])
    d = np.diff(u)
    tol = 1e-6 * span  # coordinates written with rounding are not merged into new columns
    step = float(np.min(d[d > tol])) if np.any(d > tol) else 0.0
    if step <= 0.0:
        raise SeabedError(f"{fname}: XYZ {axis} values have no usable spacing")
    f = (v - u[0]) / step
    idx = np.rint(f).astype(np.int64)
    if float(np.max(np.abs(f - idx))) > 1e-3:
        raise SeabedError(
            f"{fname}: XYZ points are not on a regular grid ({axis} spacing {step:g} m does not "
            "divide all offsets)"
        )
    # refine the spacing on the whole extent
    n = int(idx.max())
    step = span / n if n > 0 else step
    return float(u[0]), step, idx


def _read_xyz(p: Path, fname: str) -> _Raster:
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        raise SeabedError(f"{fname}: not a survey (not text, not BAG, GeoTIFF or .npz)") from None
    except OSError as exc:
        raise SeabedError(f"{fname}: cannot read ({_one_line(exc)})") from None
    rows: list[tuple[float, float, float]] = []
    header: str | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = [f for f in _SPLIT.split(s) if f]
        try:
            nums = [float(f) for f in fields[:3]]
        except ValueError:
            nums = []
        if len(nums) < 3:
            if header is None and not rows:
                header = s
                continue
            raise SeabedError(
                f"{fname}: not a survey (line {lineno} is not 'x y z' numbers: {s[:40]!r})"
            )
        rows.append((nums[0], nums[1], nums[2]))
    if not rows:
        raise SeabedError(f"{fname}: not a survey (no 'x y z' point lines)")
    pts = np.asarray(rows, dtype=np.float64)
    if not np.all(np.isfinite(pts[:, :2])):
        raise SeabedError(f"{fname}: XYZ coordinates must be finite")
    x0, sx, ix = _lattice(pts[:, 0], fname, "x")
    y0, sy, iy = _lattice(pts[:, 1], fname, "y")
    nx, ny = int(ix.max()) + 1, int(iy.max()) + 1
    if nx * ny > _XYZ_MAX_CELLS:
        raise SeabedError(f"{fname}: XYZ grid of {ny} x {nx} cells is too large")
    flat = iy * nx + ix
    if np.unique(flat).size != flat.size:
        raise SeabedError(f"{fname}: XYZ file has more than one point in a grid cell")
    values = np.full(ny * nx, np.nan)
    values[flat] = pts[:, 2]
    values[~np.isfinite(values)] = np.nan
    sign = "auto"
    if header is not None:
        cols = [c.lower() for c in _SPLIT.split(header.strip().lstrip("#")) if c]
        third = cols[2] if len(cols) >= 3 else ""
        if "depth" in third:
            sign = "down"
        elif any(w in third for w in ("elev", "height", "alt")):
            sign = "up"
    return _Raster(values=values.reshape(ny, nx), x0=x0, y0=y0, sx=sx, sy=sy, kind="metric",
                   crs=None, sign=sign, what="XYZ points", label=fname)


# ---------------------------------------------------------------------------
# mosaic and conversion to a Grid
# ---------------------------------------------------------------------------


def _mosaic(rasters: Sequence[_Raster]) -> _Raster:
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
    return _Raster(values=out, x0=xmin, y0=ymin, sx=sx_m, sy=sy_m, kind=ref.kind, crs=ref.crs,
                   unit_m=ref.unit_m, sign=ref.sign, vdatum=ref.vdatum, what=what,
                   label=ref.label)


def _to_grid(r: _Raster, label: str) -> Grid:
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
