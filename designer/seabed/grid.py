"""Bathymetry grids (the project's ``.npz``), straight cuts through them, random transects."""

from __future__ import annotations

import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .profile import (
    _COUNT_EPS,
    FloatArray,
    Seabed,
    SeabedError,
    _readonly,
)

# ---------------------------------------------------------------------------
# grids
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Grid:
    """A bathymetry grid (cell-centre samples, row 0 south, column 0 west).

    Grid-local coordinates (m): ``x`` east from the centre of the first
    (western) column, ``y`` north from the centre of the first (southern)
    row, so cell ``[row, col]`` is at ``(col * dx, row * dy)``.

    Parameters
    ----------
    depth : ndarray, shape (ny, nx)
        Depth (m, positive down), NaN where there is no data; read-only float64.
    dx, dy : float
        Cell size east and north (m, ground metres).
    x0, y0 : float or None
        Position of the first cell centre in the grid's projected CRS (m), if
        the file gives one (keys ``x0_<crs>``, ``y0_<crs>`` or ``x0``, ``y0``).
    crs : str or None
        The ``<crs>`` suffix of the origin keys (e.g. ``"utm19N"``), if any.
    note : str
        The file's ``note`` (empty if absent).
    name : str
        Label for messages (:func:`load_grid` uses the file path as given).

    Raises
    ------
    SeabedError
        If ``depth`` is not a 2-D array of at least 2 x 2 with no infinite or
        negative values and some data, a cell size is not positive and finite,
        or only one of ``x0``/``y0`` is given.
    """

    depth: FloatArray
    dx: float
    dy: float
    x0: float | None = None
    y0: float | None = None
    crs: str | None = None
    note: str = ""
    name: str = "grid"

    def __post_init__(self) -> None:
        label = self.name or "grid"
        try:
            depth = np.array(self.depth, dtype=float)
        except (TypeError, ValueError):
            raise SeabedError(f"{label}: 'depth' must be a numeric array") from None
        if depth.ndim != 2:
            raise SeabedError(f"{label}: 'depth' must be 2-D, got shape {depth.shape}")
        if depth.shape[0] < 2 or depth.shape[1] < 2:
            raise SeabedError(f"{label}: 'depth' must be at least 2 x 2, got shape {depth.shape}")
        if np.any(np.isinf(depth)):
            raise SeabedError(f"{label}: 'depth' has infinite values (use NaN for no data)")
        if not np.any(np.isfinite(depth)):
            raise SeabedError(f"{label}: 'depth' has no data (all NaN)")
        if np.nanmin(depth) < 0.0:
            raise SeabedError(
                f"{label}: 'depth' has negative values (min {np.nanmin(depth):g} m); "
                "depth must be positive down"
            )
        for key in ("dx", "dy"):
            v = getattr(self, key)
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise SeabedError(f"{label}: {key!r} must be a number, got {v!r}") from None
            if not (math.isfinite(fv) and fv > 0.0):
                raise SeabedError(f"{label}: {key!r} must be > 0 m, got {v!r}")
            object.__setattr__(self, key, fv)
        if (self.x0 is None) != (self.y0 is None):
            raise SeabedError(f"{label}: origin needs both x0 and y0")
        for key in ("x0", "y0"):
            v = getattr(self, key)
            if v is not None:
                if not math.isfinite(float(v)):
                    raise SeabedError(f"{label}: {key!r} must be finite, got {v!r}")
                object.__setattr__(self, key, float(v))
        object.__setattr__(self, "depth", _readonly(depth))

    @property
    def ny(self) -> int:
        """Number of rows (south to north)."""
        return int(self.depth.shape[0])

    @property
    def nx(self) -> int:
        """Number of columns (west to east)."""
        return int(self.depth.shape[1])

    @property
    def width_m(self) -> float:
        """East extent between the first and last cell centres (m)."""
        return (self.nx - 1) * self.dx

    @property
    def height_m(self) -> float:
        """North extent between the first and last cell centres (m)."""
        return (self.ny - 1) * self.dy

    @property
    def metric_origin(self) -> bool:
        """Whether ``x0``/``y0`` are in a CRS whose metres are the grid's metres.

        True for a UTM origin (``crs`` starting with ``"utm"``) or an origin
        without a CRS suffix; False without an origin or for other CRSs such
        as EPSG:3857, whose metres are stretched by ``1/cos(latitude)``.
        """
        if self.x0 is None or self.y0 is None:
            return False
        return self.crs is None or self.crs.lower().startswith("utm")

    def to_local(self, easting: float, northing: float) -> tuple[float, float]:
        """Convert projected coordinates of the grid's CRS to grid-local metres.

        ``(easting - x0, northing - y0)``; valid only when the CRS metre is the
        grid metre (:attr:`metric_origin`, e.g. UTM).

        Parameters
        ----------
        easting, northing : float
            Position in the CRS of ``x0``/``y0`` (m).

        Returns
        -------
        tuple of float
            ``(x, y)`` grid-local (m).

        Raises
        ------
        SeabedError
            If the grid has no origin, or its CRS is not metric in grid metres
            (e.g. EPSG:3857).
        """
        if self.x0 is None or self.y0 is None:
            raise SeabedError(f"{self.name}: grid has no origin (x0/y0 keys)")
        if not self.metric_origin:
            raise SeabedError(
                f"{self.name}: cannot convert {self.crs} coordinates to grid metres "
                "by subtraction (only UTM or plain metric origins)"
            )
        return float(easting) - self.x0, float(northing) - self.y0

    def depth_at(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Bilinear interpolation of the grid at grid-local points.

        Parameters
        ----------
        x, y : array_like
            Grid-local east and north coordinates (m), broadcast together.

        Returns
        -------
        ndarray
            Depth (m, positive down); NaN outside the grid or where a cell
            with non-zero interpolation weight has no data.
        """
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        fc = xa / self.dx
        fr = ya / self.dy
        inside = (
            np.isfinite(fc)
            & np.isfinite(fr)
            & (fc >= -_COUNT_EPS)
            & (fc <= self.nx - 1 + _COUNT_EPS)
            & (fr >= -_COUNT_EPS)
            & (fr <= self.ny - 1 + _COUNT_EPS)
        )
        fc = np.clip(np.where(inside, fc, 0.0), 0.0, self.nx - 1)
        fr = np.clip(np.where(inside, fr, 0.0), 0.0, self.ny - 1)
        c0 = np.minimum(np.floor(fc).astype(int), self.nx - 2)
        r0 = np.minimum(np.floor(fr).astype(int), self.ny - 2)
        t = fc - c0
        u = fr - r0
        out = np.zeros(xa.shape)
        missing = ~inside
        for dr, dc, w in (
            (0, 0, (1 - t) * (1 - u)),
            (0, 1, t * (1 - u)),
            (1, 0, (1 - t) * u),
            (1, 1, t * u),
        ):
            zc = self.depth[r0 + dr, c0 + dc]
            used = w > 0.0
            nan = np.isnan(zc)
            missing |= used & nan
            out += np.where(used & ~nan, w * np.where(nan, 0.0, zc), 0.0)
        out[missing] = np.nan
        return out


def load_grid(path: str | os.PathLike[str]) -> Grid:
    """Load a bathymetry grid from an ``.npz`` file.

    Required keys: ``depth`` (2-D, at least 2 x 2, float, NaN = no data,
    row 0 south, column 0 west, cell centres, m positive down), ``dx`` and
    ``dy`` (positive scalars, m). Optional: an origin ``x0_<crs>``/``y0_<crs>``
    (or ``x0``/``y0``), the projected position of the first cell centre (m),
    and ``note``.

    Parameters
    ----------
    path : str or os.PathLike
        ``.npz`` file.

    Returns
    -------
    Grid
        The grid, depth as a read-only float64 array.

    Raises
    ------
    SeabedError
        If the file is missing or not a readable ``.npz``, a required key is
        missing, a value has the wrong shape or type, a cell size is not
        positive, depths are infinite or negative, there is no finite depth at
        all, or the origin keys are incomplete or ambiguous.
    """
    p = Path(path)
    fname = str(path)
    if not p.is_file():
        raise SeabedError(f"{fname}: file not found")
    try:
        loaded = np.load(p, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise SeabedError(f"{fname}: not a readable .npz archive ({exc})") from None
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise SeabedError(f"{fname}: not an .npz archive (a single .npy array?)")
    try:
        with loaded as npz:
            arrays: dict[str, Any] = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise SeabedError(f"{fname}: not a readable .npz archive ({exc})") from None
    for key in ("depth", "dx", "dy"):
        if key not in arrays:
            raise SeabedError(f"{fname}: key {key!r} missing (has {', '.join(sorted(arrays))})")
    raw = arrays["depth"]
    if not (np.issubdtype(raw.dtype, np.floating) or np.issubdtype(raw.dtype, np.integer)):
        raise SeabedError(f"{fname}: 'depth' must be numeric, got dtype {raw.dtype}")

    def scalar(key: str) -> float:
        v = arrays[key]
        if v.shape != () or not np.issubdtype(v.dtype, np.number):
            raise SeabedError(f"{fname}: {key!r} must be a numeric scalar, got shape {v.shape}")
        return float(v)

    dx, dy = scalar("dx"), scalar("dy")
    x_keys = sorted(k for k in arrays if k == "x0" or k.startswith("x0_"))
    y_keys = sorted(k for k in arrays if k == "y0" or k.startswith("y0_"))
    x0 = y0 = None
    crs = None
    if x_keys or y_keys:
        if len(x_keys) != 1 or len(y_keys) != 1 or x_keys[0][2:] != y_keys[0][2:]:
            raise SeabedError(
                f"{fname}: origin keys must be one matching x0_<crs>/y0_<crs> pair, "
                f"got {x_keys + y_keys}"
            )
        x0, y0 = scalar(x_keys[0]), scalar(y_keys[0])
        crs = x_keys[0][3:] or None
    note = ""
    if "note" in arrays:
        n = arrays["note"]
        if n.shape != () or n.dtype.kind not in "US":
            raise SeabedError(f"{fname}: 'note' must be a string")
        note = str(n)
    return Grid(depth=raw, dx=dx, dy=dy, x0=x0, y0=y0, crs=crs, note=note, name=fname)


def _xy(point: ArrayLike, what: str, label: str) -> FloatArray:
    try:
        a = np.asarray(point, dtype=float)
    except (TypeError, ValueError):
        raise SeabedError(f"{label}: transect {what} must be (x, y) in metres") from None
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise SeabedError(
            f"{label}: transect {what} must be finite (x, y) in metres, got {point!r}"
        )
    return a


def cut_transect(
    grid: Grid,
    start_xy: ArrayLike,
    end_xy: ArrayLike,
    spacing_m: float = 1.0,
    name: str = "transect",
) -> Seabed:
    """Cut a straight transect through a grid by bilinear interpolation.

    Samples are taken at along-track distances ``0, h, 2h, ...`` from
    ``start_xy`` towards ``end_xy`` up to the segment length (the last sample
    is the last multiple of ``h`` that fits, so it is ``end_xy`` only when the
    length is a multiple of ``h``).

    Parameters
    ----------
    grid : Grid
        Source grid.
    start_xy, end_xy : array_like, shape (2,)
        Segment endpoints in grid-local metres: ``x`` east from the first
        (western) cell centre, ``y`` north from the first (southern) cell
        centre. Use :meth:`Grid.to_local` for projected coordinates.
    spacing_m : float
        Along-track sample spacing ``h`` (m), ``0 < h <= length``.
    name : str
        Name of the resulting seabed.

    Returns
    -------
    Seabed
        The profile, with the endpoints and the grid in ``source``.

    Raises
    ------
    SeabedError
        If an endpoint is not finite, the endpoints coincide, the spacing is
        not in ``(0, length]``, the segment leaves the grid (between the
        outermost cell centres), or it crosses cells without data (the
        message gives the along-track distance of the first missing sample).
    """
    label = grid.name
    p0 = _xy(start_xy, "start", label)
    p1 = _xy(end_xy, "end", label)
    seg = p1 - p0
    length = float(np.hypot(seg[0], seg[1]))
    if length == 0.0:
        raise SeabedError(f"{label}: transect start and end coincide at {tuple(p0)} m")
    h = float(spacing_m)
    if not (math.isfinite(h) and 0.0 < h <= length):
        raise SeabedError(
            f"{label}: transect spacing must be in (0, {length:g}] m, got {spacing_m!r}"
        )
    tol_x = _COUNT_EPS * max(grid.width_m, 1.0)
    tol_y = _COUNT_EPS * max(grid.height_m, 1.0)
    for what, q in (("start", p0), ("end", p1)):
        if not (-tol_x <= q[0] <= grid.width_m + tol_x and -tol_y <= q[1] <= grid.height_m + tol_y):
            raise SeabedError(
                f"{label}: transect {what} ({q[0]:g}, {q[1]:g}) m leaves the grid "
                f"(x 0..{grid.width_m:g} m east, y 0..{grid.height_m:g} m north)"
            )
    n = int(math.floor(length / h + _COUNT_EPS)) + 1
    s: FloatArray = np.arange(n, dtype=np.float64) * h
    u = seg / length
    z = grid.depth_at(p0[0] + s * u[0], p0[1] + s * u[1])
    bad = np.isnan(z)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise SeabedError(
            f"{label}: transect crosses cells with no data at along-track {s[k]:g} m "
            f"(first of {int(bad.sum())} of {n} samples without data)"
        )
    origin = ""
    if grid.metric_origin and grid.x0 is not None and grid.y0 is not None:
        crs = f" {grid.crs}" if grid.crs else ""
        origin = (
            f" = ({grid.x0 + p0[0]:.3f}, {grid.y0 + p0[1]:.3f}) to "
            f"({grid.x0 + p1[0]:.3f}, {grid.y0 + p1[1]:.3f}){crs}"
        )
    source = (
        f"bilinear cut of grid {grid.name} from ({p0[0]:g}, {p0[1]:g}) to "
        f"({p1[0]:g}, {p1[1]:g}) m grid-local{origin}, {h:g} m spacing"
    )
    if grid.note:
        source += f"; grid note: {grid.note}"
    return Seabed(x=s, depth=z, name=name, source=source)



def random_transects(grid: Grid, count: int, length_m: float, seed: int,
                     max_slope_deg: float = 25.0, spacing_m: float = 1.0,
                     prefix: str = "cut") -> list[Seabed]:
    """Seeded straight transects of a grid, for surveys over many seabeds.

    Start points and headings are drawn uniformly with
    ``numpy.random.default_rng(seed)``; a candidate is kept when it stays in
    the grid, crosses no cells without data and its steepest slope over 10 m
    baselines is at most ``max_slope_deg``. Gives up after ``50 count`` draws.

    Parameters
    ----------
    grid : Grid
        Source grid.
    count : int
        Number of transects wanted.
    length_m : float
        Length of each (m).
    seed : int
        Seed of the draw.
    max_slope_deg : float
        Steepest 10 m slope kept (deg).
    spacing_m : float
        Sample spacing (m).
    prefix : str
        Names are ``f"{prefix}{i}"``.

    Returns
    -------
    list of Seabed
        Up to ``count`` transects, in the order drawn.
    """
    return [sb for _, _, sb in random_cuts(grid, count, length_m, seed, max_slope_deg,
                                           spacing_m, prefix)]


def random_cuts(grid: Grid, count: int, length_m: float, seed: int,
                max_slope_deg: float = 25.0, spacing_m: float = 1.0,
                prefix: str = "cut") -> list[tuple[FloatArray, FloatArray, Seabed]]:
    """:func:`random_transects` with each transect's end points (grid-local metres):
    ``(start_xy, end_xy, seabed)``, so that a cut can be named and replayed
    (``GRID.npz:X0,Y0:X1,Y1`` on the command line)."""
    rng = np.random.default_rng(seed)
    out: list[tuple[FloatArray, FloatArray, Seabed]] = []
    step = max(1, int(round(10.0 / spacing_m)))
    for _ in range(50 * count):
        if len(out) == count:
            break
        p0 = rng.uniform((0.0, 0.0), (grid.width_m, grid.height_m))
        ang = rng.uniform(0.0, 2.0 * math.pi)
        p1 = p0 + length_m * np.array([math.cos(ang), math.sin(ang)])
        if not (0.0 <= p1[0] <= grid.width_m and 0.0 <= p1[1] <= grid.height_m):
            continue
        try:
            sb = cut_transect(grid, p0, p1, spacing_m, name=f"{prefix}{len(out)}")
        except SeabedError:
            continue
        z = sb.depth[::step]
        slope = math.degrees(math.atan(float(np.max(np.abs(np.diff(z)))) / (step * spacing_m)))
        if slope <= max_slope_deg:
            out.append((p0, p1, sb))
    return out
