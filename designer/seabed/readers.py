"""The readers of the survey formats: BAG, GeoTIFF, ASCII XYZ/CSV.

Each reads one file into a :class:`Raster` in the file's own CRS, normalised to
row 0 south and column 0 west; :mod:`.survey` tells the format by content,
mosaics tiles and converts a raster to a :class:`~.grid.Grid` (its module
docstring describes each format).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .profile import FloatArray, SeabedError

#: No-data value of BAG elevation and uncertainty layers.
BAG_NODATA = 1.0e6

#: Largest grid (cells) inferred from an XYZ file.
_XYZ_MAX_CELLS = 200_000_000

# GeoTIFF linear units (GeoKey codes) in metres.
_LINEAR_UNITS_M = {9001: 1.0, 9002: 0.3048, 9003: 1200.0 / 3937.0}
_PSEUDO_MERCATOR = (3857, 3785, 900913, 102100, 102113)


def one_line(exc: BaseException | str) -> str:
    return " ".join(str(exc).split())


@dataclass
class Raster:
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


def read_bag(p: Path, fname: str) -> Raster:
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
        raise SeabedError(f"{fname}: not a readable BAG/HDF5 file ({one_line(exc)})") from None
    if elev.ndim != 2 or not np.issubdtype(elev.dtype, np.number):
        raise SeabedError(f"{fname}: BAG elevation must be a 2-D numeric array, got {elev.shape}")
    if meta is None:
        raise SeabedError(f"{fname}: BAG without BAG_root/metadata: no usable cell size")
    raw = np.asarray(meta).tobytes().replace(b"\x00", b"").strip()  # writers pad with NULs
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise SeabedError(f"{fname}: BAG metadata is not XML ({one_line(exc)})") from None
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
    return Raster(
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


def read_geotiff(p: Path, fname: str) -> Raster:
    import tifffile

    try:
        with tifffile.TiffFile(p) as tif:
            page = tif.pages.first
            tags = {t.code: t.value for t in page.tags.values()}
            data = page.asarray()
    except Exception as exc:  # tifffile raises many kinds on corrupt files
        raise SeabedError(f"{fname}: not a readable TIFF ({one_line(exc)})") from None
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
        return Raster(values=values, x0=cx, y0=cy, sx=a, sy=e, kind="geographic",
                       crs=f"epsg{code}", what=f"GeoTIFF EPSG:{code} degrees", label=fname)
    if model not in (1, None) and pcs is None:
        raise SeabedError(f"{fname}: GeoTIFF model type {model} is not projected or geographic")
    if pcs is not None and int(pcs) in _PSEUDO_MERCATOR:
        return Raster(values=values, x0=cx, y0=cy, sx=a, sy=e, kind="mercator",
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
    return Raster(values=values, x0=cx, y0=cy, sx=a, sy=e, kind="metric", crs=crs,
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


def read_xyz(p: Path, fname: str) -> Raster:
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        raise SeabedError(f"{fname}: not a survey (not text, not BAG, GeoTIFF or .npz)") from None
    except OSError as exc:
        raise SeabedError(f"{fname}: cannot read ({one_line(exc)})") from None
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
    return Raster(values=values.reshape(ny, nx), x0=x0, y0=y0, sx=sx, sy=sy, kind="metric",
                   crs=None, sign=sign, what="XYZ points", label=fname)
