"""Seabed profiles for bottom-following: the paper's sinusoid and real bathymetry.

A :class:`Seabed` is a depth profile ``z_s(x)`` along the AUV track: ``x`` is the
horizontal along-track distance (m, uniformly sampled, starting at 0) and
``depth`` is the seabed depth (m, positive down, NED convention).

Sources
-------
* :func:`sinusoid` -- the paper's test seabed ``z_s(x) = 48 + 5 sin(0.2 x + pi/4)``
  (evaluated analytically by :meth:`Seabed.depth_at`).
* :func:`load_csv` -- a transect file with columns ``x_m,depth_m``.
* :func:`load_grid` / :func:`cut_transect` -- a bathymetry grid (``.npz``) and
  a straight bilinear cut through it.
* :func:`portsmouth_transect`, :func:`bering_transect`,
  :func:`monterey_canyon_transect` -- the measured seabeds shipped in the shared
  bathymetry folder (see its ``README.md``); :func:`bathymetry_dir` finds it.
* :func:`resolve_seabed` -- maps a command-line string to one of the above.

:func:`fourier_fit` gives the least-squares ("open-loop") truncated Fourier
approximation ``A0 + sum_i A_i sin(2 pi i x / T_x + phi_i)`` of a window of a
seabed (the paper's Fig. 3).

Every bad input raises :class:`SeabedError` with a one-line message that names
the file (or seabed) and what is wrong.
"""

from __future__ import annotations

import csv
import math
import os
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BATHYMETRY_ENV",
    "MONTEREY_END_XY",
    "MONTEREY_FLANK_END_XY",
    "MONTEREY_FLANK_START_XY",
    "MONTEREY_START_XY",
    "SINUSOID_AMPLITUDE_M",
    "SINUSOID_MEAN_M",
    "SINUSOID_PHASE_RAD",
    "SINUSOID_WAVENUMBER",
    "FourierFit",
    "Grid",
    "Seabed",
    "SeabedError",
    "bathymetry_dir",
    "bering_transect",
    "cut_transect",
    "fourier_fit",
    "load_csv",
    "load_grid",
    "monterey_canyon_transect",
    "monterey_flank_transect",
    "portsmouth_transect",
    "random_transects",
    "resolve_seabed",
    "sinusoid",
    "sinusoid_depth",
    "sinusoid_slope",
]

FloatArray = NDArray[np.float64]

#: Environment variable that overrides the location of the shared bathymetry folder.
BATHYMETRY_ENV = "BOTTOMFOLLOW_BATHYMETRY"

#: Paper test seabed ``z_s(x) = SINUSOID_MEAN_M + SINUSOID_AMPLITUDE_M *
#: sin(SINUSOID_WAVENUMBER * x + SINUSOID_PHASE_RAD)``.
SINUSOID_MEAN_M = 48.0
SINUSOID_AMPLITUDE_M = 5.0
SINUSOID_WAVENUMBER = 0.2  # rad/m
SINUSOID_PHASE_RAD = math.pi / 4.0

#: Monterey Canyon transect endpoints in grid-local metres (x east, y north from
#: the first cell centre of ``monterey_canyon_grid.npz``): a 1800 m south-to-north
#: line that crosses the canyon head where its axis runs roughly east-west.
MONTEREY_START_XY = (1000.0, 250.0)
MONTEREY_END_XY = (1000.0, 2050.0)

#: Monterey flank transect endpoints (grid-local metres): an 800 m line heading
#: about 146 deg (north-west, measured from east) down the south-eastern flank
#: of the canyon head, 21 to 100 m deep (21 to 45 m over the 500 m a 1000 s run at
#: 0.5 m/s covers) with slopes up to about 7 deg over 10 m there:
#: relief on the 100 m scale of the paper's T_x, like its Azores seabed.
MONTEREY_FLANK_START_XY = (1536.0, 366.0)
MONTEREY_FLANK_END_XY = (873.0, 813.0)

_UNIFORM_RTOL = 1e-6  # relative tolerance on the sample spacing
_COUNT_EPS = 1e-9  # slack when counting samples that fit in a length

_PORTSMOUTH_CSV = "portsmouth_transect.csv"
_BERING_CSV = "bering_transect.csv"
_MONTEREY_GRID = "monterey_canyon_grid.npz"
_BATHY_README = "shared bathymetry README.md"


class SeabedError(ValueError):
    """Bad seabed input: the message names the file or seabed and what is wrong."""


# ---------------------------------------------------------------------------
# analytic sinusoid
# ---------------------------------------------------------------------------


@overload
def sinusoid_depth(x: float) -> float: ...
@overload
def sinusoid_depth(x: ArrayLike) -> FloatArray: ...
def sinusoid_depth(x: ArrayLike) -> float | FloatArray:
    """Depth of the paper's test seabed, ``48 + 5 sin(0.2 x + pi/4)``.

    Parameters
    ----------
    x : float or array_like
        Along-track distance (m); any value, the formula is defined everywhere.

    Returns
    -------
    float or ndarray
        Seabed depth ``z_s`` (m, positive down); a float for scalar input,
        otherwise an array of the shape of ``x``.
    """
    xa = np.asarray(x, dtype=float)
    z = SINUSOID_MEAN_M + SINUSOID_AMPLITUDE_M * np.sin(
        SINUSOID_WAVENUMBER * xa + SINUSOID_PHASE_RAD
    )
    return float(z) if z.ndim == 0 else z


@overload
def sinusoid_slope(x: float) -> float: ...
@overload
def sinusoid_slope(x: ArrayLike) -> FloatArray: ...
def sinusoid_slope(x: ArrayLike) -> float | FloatArray:
    """Slope ``dz_s/dx = 5 * 0.2 cos(0.2 x + pi/4)`` of the paper's test seabed.

    Parameters
    ----------
    x : float or array_like
        Along-track distance (m).

    Returns
    -------
    float or ndarray
        Seabed slope (m/m, positive where the seabed gets deeper with ``x``).
    """
    xa = np.asarray(x, dtype=float)
    s = (SINUSOID_AMPLITUDE_M * SINUSOID_WAVENUMBER) * np.cos(
        SINUSOID_WAVENUMBER * xa + SINUSOID_PHASE_RAD
    )
    return float(s) if s.ndim == 0 else s


_ANALYTIC = {"sinusoid": (sinusoid_depth, sinusoid_slope)}


# ---------------------------------------------------------------------------
# Seabed
# ---------------------------------------------------------------------------


def _readonly(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Seabed:
    """A seabed depth profile along a straight track.

    Instances are immutable (the arrays are read-only copies). Equality is
    identity (``eq=False``), because element-wise array comparison has no
    single truth value.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Along-track distance of the samples (m): ``n >= 2``, finite, uniform
        spacing (within 1e-6 relative), strictly increasing, ``x[0] == 0``.
    depth : ndarray, shape (n,)
        Seabed depth at ``x`` (m, positive down, finite, >= 0).
    name : str
        Short identifier (e.g. ``"portsmouth"``), used in messages and plots.
    source : str
        Provenance: where the data came from and what was done to it.
    analytic : str or None
        ``"sinusoid"`` if this is the paper's analytic seabed, so that
        :meth:`depth_at` and :meth:`slope_at` use :func:`sinusoid_depth` and
        :func:`sinusoid_slope` instead of the samples; ``None`` for sampled data.

    Raises
    ------
    SeabedError
        If any of the constraints above is violated.
    """

    x: FloatArray
    depth: FloatArray
    name: str
    source: str = ""
    analytic: str | None = None
    _grad: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        label = self.name or "seabed"
        try:
            x = np.array(self.x, dtype=float)
            z = np.array(self.depth, dtype=float)
        except (TypeError, ValueError) as exc:
            raise SeabedError(f"{label}: x and depth must be numeric arrays ({exc})") from None
        if x.ndim != 1 or z.ndim != 1:
            raise SeabedError(
                f"{label}: x and depth must be 1-D, got shapes {x.shape} and {z.shape}"
            )
        if x.size != z.size:
            raise SeabedError(f"{label}: x has {x.size} samples but depth has {z.size}")
        if x.size < 2:
            raise SeabedError(f"{label}: needs at least 2 samples, got {x.size}")
        if not np.all(np.isfinite(x)):
            raise SeabedError(f"{label}: x has non-finite values")
        if not np.all(np.isfinite(z)):
            raise SeabedError(f"{label}: depth has non-finite values")
        dxs = np.diff(x)
        if np.any(dxs <= 0.0):
            i = int(np.argmax(dxs <= 0.0)) + 1
            raise SeabedError(f"{label}: x not increasing at sample {i}")
        h = (x[-1] - x[0]) / (x.size - 1)
        if np.max(np.abs(dxs - h)) > _UNIFORM_RTOL * h:
            raise SeabedError(f"{label}: x spacing is not uniform ({dxs.min():g}..{dxs.max():g} m)")
        if abs(x[0]) > _UNIFORM_RTOL * h:
            raise SeabedError(f"{label}: x must start at 0, starts at {x[0]:g} m")
        if np.any(z < 0.0):
            i = int(np.argmax(z < 0.0))
            raise SeabedError(
                f"{label}: negative depth {z[i]:g} m at sample {i} (depth is positive down)"
            )
        if self.analytic is not None and self.analytic not in _ANALYTIC:
            raise SeabedError(
                f"{label}: unknown analytic seabed {self.analytic!r} "
                f"(known: {', '.join(sorted(_ANALYTIC))})"
            )
        object.__setattr__(self, "x", _readonly(x))
        object.__setattr__(self, "depth", _readonly(z))
        object.__setattr__(self, "_grad", _readonly(np.gradient(z, h)))

    @property
    def length(self) -> float:
        """Track length ``x[-1] - x[0]`` (m)."""
        return float(self.x[-1] - self.x[0])

    @property
    def spacing(self) -> float:
        """Sample spacing (m)."""
        return self.length / (self.x.size - 1)

    @overload
    def depth_at(self, x: float) -> float: ...
    @overload
    def depth_at(self, x: ArrayLike) -> FloatArray: ...
    def depth_at(self, x: ArrayLike) -> float | FloatArray:
        """Seabed depth at along-track distance ``x``.

        Sampled seabeds are interpolated linearly between samples; for ``x``
        outside ``[0, length]`` the end value is held (``depth[0]`` before the
        start, ``depth[-1]`` after the end). The analytic sinusoid
        (``analytic == "sinusoid"``) uses the exact formula everywhere,
        including outside ``[0, length]``.

        Parameters
        ----------
        x : float or array_like
            Along-track distance (m).

        Returns
        -------
        float or ndarray
            Depth (m, positive down); a float for scalar input, otherwise an
            array of the shape of ``x``.
        """
        if self.analytic is not None:
            return _ANALYTIC[self.analytic][0](x)
        xa = np.asarray(x, dtype=float)
        z = np.interp(xa, self.x, self.depth)
        return float(z) if np.ndim(z) == 0 else np.asarray(z, dtype=float)

    @overload
    def slope_at(self, x: float) -> float: ...
    @overload
    def slope_at(self, x: ArrayLike) -> FloatArray: ...
    def slope_at(self, x: ArrayLike) -> float | FloatArray:
        """Seabed slope ``dz_s/dx`` at along-track distance ``x``.

        Sampled seabeds: finite differences on the samples
        (:func:`numpy.gradient`: central differences inside, one-sided at the
        two ends), interpolated linearly between samples; outside
        ``[0, length]`` the slope is 0, consistent with the held depth of
        :meth:`depth_at`. The analytic sinusoid uses its exact derivative.

        Parameters
        ----------
        x : float or array_like
            Along-track distance (m).

        Returns
        -------
        float or ndarray
            Slope (m/m, positive where the seabed deepens with increasing ``x``).
        """
        if self.analytic is not None:
            return _ANALYTIC[self.analytic][1](x)
        xa = np.asarray(x, dtype=float)
        s = np.interp(xa, self.x, self._grad, left=0.0, right=0.0)
        return float(s) if np.ndim(s) == 0 else np.asarray(s, dtype=float)

    def max_slope_deg(self, scale_m: float) -> float:
        """Steepest seabed slope measured over a horizontal baseline.

        ``max over x of atan(|z(x + scale_m) - z(x)| / scale_m)`` for every sample
        ``x`` with ``x + scale_m <= length`` (the far end is interpolated with
        :meth:`depth_at` if ``scale_m`` is not a multiple of the spacing). This is
        the "steepest (1 m / 10 m scale)" figure of the bathymetry README.

        Parameters
        ----------
        scale_m : float
            Baseline (m), ``0 < scale_m <= length``.

        Returns
        -------
        float
            Steepest slope (degrees, >= 0).

        Raises
        ------
        SeabedError
            If ``scale_m`` is not a positive finite number no longer than the seabed.
        """
        scale = float(scale_m)
        if not math.isfinite(scale) or scale <= 0.0:
            raise SeabedError(f"{self.name}: slope scale must be > 0 m, got {scale_m!r}")
        if scale > self.length * (1.0 + _UNIFORM_RTOL):
            raise SeabedError(
                f"{self.name}: slope scale {scale:g} m exceeds the length {self.length:g} m"
            )
        k = scale / self.spacing
        if abs(k - round(k)) <= _UNIFORM_RTOL * max(k, 1.0) and self.analytic is None:
            n = max(int(round(k)), 1)
            dz = self.depth[n:] - self.depth[:-n]
        else:
            xs = self.x[self.x + scale <= self.length * (1.0 + _UNIFORM_RTOL)]
            dz = self.depth_at(xs + scale) - self.depth_at(xs)
        return math.degrees(math.atan(float(np.max(np.abs(dz))) / scale))


def sinusoid(length_m: float = 2000.0, spacing_m: float = 0.1) -> Seabed:
    """The paper's test seabed ``z_s(x) = 48 + 5 sin(0.2 x + pi/4)``.

    Parameters
    ----------
    length_m : float
        Track length (m), > 0. If it is not a multiple of ``spacing_m`` the
        samples stop at the last multiple below it.
    spacing_m : float
        Sample spacing (m), ``0 < spacing_m <= length_m``.

    Returns
    -------
    Seabed
        Samples of the sinusoid, ``analytic == "sinusoid"`` (so
        :meth:`Seabed.depth_at` and :meth:`Seabed.slope_at` are exact).

    Raises
    ------
    SeabedError
        If the length or spacing is not positive and finite, or the spacing
        exceeds the length.
    """
    length = float(length_m)
    h = float(spacing_m)
    if not (math.isfinite(length) and length > 0.0):
        raise SeabedError(f"sinusoid: length must be > 0 m, got {length_m!r}")
    if not (math.isfinite(h) and 0.0 < h <= length):
        raise SeabedError(f"sinusoid: spacing must be in (0, {length:g}] m, got {spacing_m!r}")
    n = int(math.floor(length / h + _COUNT_EPS)) + 1
    x = np.arange(n, dtype=np.float64) * h
    return Seabed(
        x=x,
        depth=sinusoid_depth(x),
        name="sinusoid",
        source=(
            "analytic test seabed of the paper: z_s(x) = 48 + 5 sin(0.2 x + pi/4) m, "
            f"sampled every {h:g} m over {x[-1]:g} m"
        ),
        analytic="sinusoid",
    )


# ---------------------------------------------------------------------------
# CSV transects
# ---------------------------------------------------------------------------


def _parse_float(text: str, where: str, column: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise SeabedError(f"{where}: {column} value {text.strip()!r} is not a number") from None


def load_csv(path: str | os.PathLike[str]) -> Seabed:
    """Load a seabed transect from a CSV file.

    The file needs a header row with the columns ``x_m`` (along-track
    distance, m) and ``depth_m`` (depth, m, positive down), in any order;
    other columns are ignored, blank lines are skipped. ``x`` is shifted to
    start at 0. If the spacing is not uniform (every step within 1e-6
    relative of the mean step) the profile is resampled by linear
    interpolation to the median spacing (the samples stop at the last
    multiple of it that fits); shifting and resampling are recorded in
    ``source``. Rows are numbered from 1 for the first data row (the header
    is line 1 of the file, data row ``k`` is on line ``k + 1`` when there are
    no blank lines); messages give both.

    Parameters
    ----------
    path : str or os.PathLike
        CSV file.

    Returns
    -------
    Seabed
        ``name`` is the file stem, ``source`` the file path plus processing notes.

    Raises
    ------
    SeabedError
        If the file is missing or empty, the header or a column is missing, a
        value is not a number, there are fewer than 2 data rows, a row has a
        non-finite x or depth (the first such row is named; rows are never
        dropped silently), x is not strictly increasing, or a depth is negative.
    """
    p = Path(path)
    fname = str(path)
    if not p.exists():
        raise SeabedError(f"{fname}: file not found")
    if not p.is_file():
        raise SeabedError(f"{fname}: not a regular file")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise SeabedError(f"{fname}: cannot be read ({exc})") from None
    if not text.strip():
        raise SeabedError(f"{fname}: file is empty")

    rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines()))]
    rows = [(line, r) for line, r in rows if any(c.strip() for c in r)]
    if not rows:
        raise SeabedError(f"{fname}: file is empty (no values)")
    header_line, header = rows[0]
    names = [c.strip() for c in header]
    for col in ("x_m", "depth_m"):
        if names.count(col) > 1:
            raise SeabedError(f"{fname}: column {col!r} appears more than once in the header")
    missing = [c for c in ("x_m", "depth_m") if c not in names]
    if missing:
        if all(_is_number(c) for c in names):
            raise SeabedError(
                f"{fname}: header row missing (line {header_line} is numeric; "
                "expected columns 'x_m' and 'depth_m')"
            )
        raise SeabedError(
            f"{fname}: column {missing[0]!r} missing (header has {', '.join(map(repr, names))})"
        )
    ix, iz = names.index("x_m"), names.index("depth_m")

    data = rows[1:]
    if len(data) < 2:
        raise SeabedError(f"{fname}: needs at least 2 data rows, found {len(data)}")
    xs = np.empty(len(data))
    zs = np.empty(len(data))
    for k, (line, r) in enumerate(data):
        where = f"{fname}: row {k + 1} (line {line})"
        for col, j in (("x_m", ix), ("depth_m", iz)):
            if j >= len(r) or not r[j].strip():
                raise SeabedError(f"{where}: value for {col!r} missing")
        xs[k] = _parse_float(r[ix], where, "x_m")
        zs[k] = _parse_float(r[iz], where, "depth_m")

    bad_x = ~np.isfinite(xs)
    bad_z = ~np.isfinite(zs)
    if np.any(bad_x | bad_z):
        k = int(np.argmax(bad_x | bad_z))
        what = f"x_m ({xs[k]})" if bad_x[k] else f"depth ({zs[k]})"
        raise SeabedError(
            f"{fname}: row {k + 1} (line {data[k][0]}) has a non-finite {what}; "
            "rows are not dropped silently"
        )
    steps = np.diff(xs)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0)) + 1
        raise SeabedError(
            f"{fname}: x_m not increasing at row {k + 1} (line {data[k][0]}): "
            f"{xs[k]:g} after {xs[k - 1]:g}"
        )
    if np.any(zs < 0.0):
        k = int(np.argmax(zs < 0.0))
        raise SeabedError(
            f"{fname}: row {k + 1} (line {data[k][0]}) has a negative depth ({zs[k]:g} m); "
            "depth must be positive down"
        )

    notes = [f"CSV file {fname}"]
    x0 = xs[0]
    h_mean = (xs[-1] - x0) / (len(xs) - 1)
    h = float(np.median(steps))
    if np.max(np.abs(steps - h_mean)) <= _UNIFORM_RTOL * h_mean:  # same test as Seabed
        x = xs - x0
    else:
        n = int(math.floor((xs[-1] - x0) / h + _COUNT_EPS)) + 1
        x = np.arange(n) * h
        zs = np.interp(x + x0, xs, zs)
        notes.append(
            f"resampled from non-uniform spacing ({steps.min():g}..{steps.max():g} m) "
            f"to {h:g} m by linear interpolation ({len(xs)} -> {n} samples)"
        )
    if x0 != 0.0:
        notes.append(f"x shifted by {-x0:g} m to start at 0")
    return Seabed(x=x, depth=zs, name=p.stem, source="; ".join(notes))


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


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


# ---------------------------------------------------------------------------
# shipped data
# ---------------------------------------------------------------------------


def bathymetry_dir() -> Path:
    """Locate the shared bathymetry folder.

    The environment variable ``BOTTOMFOLLOW_BATHYMETRY`` if set (non-empty),
    otherwise ``<repo root>/../shared/bathymetry`` with the repository root
    taken as the parent of the ``designer`` package directory.

    Returns
    -------
    Path
        The folder (resolved).

    Raises
    ------
    SeabedError
        If the folder does not exist.
    """
    env = os.environ.get(BATHYMETRY_ENV, "").strip()
    if env:
        d = Path(env).expanduser()
        if not d.is_dir():
            raise SeabedError(f"{BATHYMETRY_ENV}={env}: not a directory")
        return d.resolve()
    d = (Path(__file__).resolve().parents[1] / ".." / "shared" / "bathymetry").resolve()
    if not d.is_dir():
        raise SeabedError(
            f"{d}: shared bathymetry folder not found; set {BATHYMETRY_ENV} to its location"
        )
    return d


def _shipped(filename: str) -> Path:
    p = bathymetry_dir() / filename
    if not p.is_file():
        raise SeabedError(f"{p}: shipped bathymetry file missing")
    return p


def portsmouth_transect() -> Seabed:
    """Measured transect across the Portsmouth Harbour sand-wave field.

    ``portsmouth_transect.csv`` of the shared bathymetry folder: 664 m at 1 m
    spacing, 12.0 to 16.4 m deep (UNH CCOM multibeam survey, 2007).

    Returns
    -------
    Seabed
        Named ``"portsmouth"``.

    Raises
    ------
    SeabedError
        If the folder or file is missing or invalid.
    """
    sb = load_csv(_shipped(_PORTSMOUTH_CSV))
    return replace(
        sb,
        name="portsmouth",
        source=(
            f"{sb.source}; Portsmouth Harbour (NH) multibeam grid sh2007, UTM 19N "
            f"(361045, 4769396) to (361357, 4769982) per the {_BATHY_README}"
        ),
    )


def bering_transect() -> Seabed:
    """Measured transect on the Bering Strait shelf (NAVOCEANO sample survey).

    ``bering_transect.csv`` of the shared bathymetry folder: 2000 m at 1 m
    spacing, 51.2 to 52.9 m deep.

    Returns
    -------
    Seabed
        Named ``"bering"``.

    Raises
    ------
    SeabedError
        If the folder or file is missing or invalid.
    """
    sb = load_csv(_shipped(_BERING_CSV))
    return replace(
        sb,
        name="bering",
        source=(
            f"{sb.source}; Bering Strait grid JD211, UTM 2N (622164, 7245067) to "
            f"(620247, 7245635) per the {_BATHY_README}"
        ),
    )


def monterey_canyon_transect(spacing_m: float = 1.0) -> Seabed:
    """Transect across the head of Monterey Canyon.

    A bilinear cut of ``monterey_canyon_grid.npz`` (NOAA NCEI 1/3 arc-second
    terrain model, cells about 8.3 x 10.3 m) along the 1800 m south-to-north
    line from :data:`MONTEREY_START_XY` to :data:`MONTEREY_END_XY` (grid-local
    metres). It starts and ends on the rims (about 30 m deep), crosses the
    canyon floor (about 170 m) in the middle, with walls up to about 47 deg
    over 1 m and 10 m baselines.

    Parameters
    ----------
    spacing_m : float
        Along-track sample spacing (m).

    Returns
    -------
    Seabed
        Named ``"monterey"``.

    Raises
    ------
    SeabedError
        If the folder or grid is missing or invalid.
    """
    grid = load_grid(_shipped(_MONTEREY_GRID))
    return cut_transect(grid, MONTEREY_START_XY, MONTEREY_END_XY, spacing_m, name="monterey")


def monterey_flank_transect(spacing_m: float = 1.0) -> Seabed:
    """Transect down the flank of the Monterey Canyon head.

    A bilinear cut of ``monterey_canyon_grid.npz`` along the 800 m line from
    :data:`MONTEREY_FLANK_START_XY` to :data:`MONTEREY_FLANK_END_XY`
    (grid-local metres). The terrain model's 8-10 m cells make it smooth below
    about 20 m, so its relief is on the scale of ``T_x = 100`` m.

    Parameters
    ----------
    spacing_m : float
        Along-track sample spacing (m).

    Returns
    -------
    Seabed
        Named ``"monterey_flank"``.

    Raises
    ------
    SeabedError
        If the folder or grid is missing or invalid.
    """
    grid = load_grid(_shipped(_MONTEREY_GRID))
    return cut_transect(grid, MONTEREY_FLANK_START_XY, MONTEREY_FLANK_END_XY, spacing_m,
                        name="monterey_flank")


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
    rng = np.random.default_rng(seed)
    out: list[Seabed] = []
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
            out.append(sb)
    return out


def resolve_seabed(spec: str) -> Seabed:
    """Map a command-line seabed specification to a :class:`Seabed`.

    Parameters
    ----------
    spec : str
        ``"sinusoid"`` (the paper's seabed, :func:`sinusoid`), ``"portsmouth"``,
        ``"bering"``, ``"monterey"``, ``"monterey_flank"`` (the shipped
        transects; case-insensitive); ``GRID.npz:X0,Y0:X1,Y1``, a transect cut
        from a grid (:func:`load_grid`; a bare file name is looked up in the
        shipped bathymetry folder) between two points in grid-local metres,
        bilinear at 1 m spacing (:func:`cut_transect`);
        or else the path of a CSV file for :func:`load_csv`.

    Returns
    -------
    Seabed
        The seabed.

    Raises
    ------
    SeabedError
        If the specification is empty or the data cannot be loaded.
    """
    key = spec.strip()
    if not key:
        raise SeabedError(
            "seabed: empty specification (use sinusoid, portsmouth, bering, monterey, "
            "monterey_flank or a CSV path)"
        )
    named = {
        "sinusoid": sinusoid,
        "portsmouth": portsmouth_transect,
        "bering": bering_transect,
        "monterey": monterey_canyon_transect,
        "monterey_flank": monterey_flank_transect,
    }
    factory = named.get(key.lower())
    if factory is not None:
        return factory()
    if ".npz:" in key:
        return _grid_cut(key)
    return load_csv(key)


def _grid_cut(spec: str) -> Seabed:
    """``GRID.npz:X0,Y0:X1,Y1`` -> the 1 m bilinear transect (see :func:`resolve_seabed`)."""
    path_text, _, rest = spec.rpartition(".npz:")
    path = Path(path_text + ".npz")
    parts = rest.split(":")
    usage = "expected GRID.npz:X0,Y0:X1,Y1 (grid-local metres)"
    if len(parts) != 2:
        raise SeabedError(f"seabed {spec!r}: {usage}")
    points = []
    for part in parts:
        xy = part.split(",")
        if len(xy) != 2:
            raise SeabedError(f"seabed {spec!r}: {usage}")
        try:
            points.append((float(xy[0]), float(xy[1])))
        except ValueError:
            raise SeabedError(f"seabed {spec!r}: {part!r} is not two numbers; {usage}"
                              ) from None
    if not path.exists() and len(path.parts) == 1:
        path = bathymetry_dir() / path
    grid = load_grid(path)
    name = f"{path.stem}:{parts[0]}:{parts[1]}"
    return cut_transect(grid, points[0], points[1], 1.0, name=name)


# ---------------------------------------------------------------------------
# Fourier approximation
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FourierFit:
    """Least-squares truncated Fourier series of a seabed window.

    ``z(x) ~ A0 + sum_{i=1..N} A_i sin(2 pi i x / T_x + phi_i)`` with ``x`` the
    along-track distance of the seabed (m, the same origin as ``Seabed.x``).

    Attributes
    ----------
    A0 : float
        Mean term (m).
    amplitudes : ndarray, shape (N,)
        ``A_i >= 0`` (m).
    phases : ndarray, shape (N,)
        ``phi_i`` in ``(-pi, pi]`` (rad); 0 where ``A_i == 0``.
    horizon_m : float
        Fundamental period ``T_x`` (m).
    x0, x1 : float
        Fitted window (m).
    rms_residual_m, max_residual_m : float
        RMS and largest absolute residual over the window samples (m).
    """

    A0: float
    amplitudes: FloatArray
    phases: FloatArray
    horizon_m: float
    x0: float
    x1: float
    rms_residual_m: float
    max_residual_m: float

    @property
    def n_harmonics(self) -> int:
        """Number of harmonics ``N``."""
        return int(self.amplitudes.size)

    @property
    def wavenumbers(self) -> FloatArray:
        """Spatial frequencies ``W_i = 2 pi i / T_x`` (rad/m), shape (N,)."""
        k = np.arange(1, self.n_harmonics + 1, dtype=np.float64)
        return np.asarray(2.0 * np.pi * k / self.horizon_m, dtype=np.float64)

    @overload
    def evaluate(self, x: float) -> float: ...
    @overload
    def evaluate(self, x: ArrayLike) -> FloatArray: ...
    def evaluate(self, x: ArrayLike) -> float | FloatArray:
        """Evaluate the series (defined for every ``x``, not only the window).

        Parameters
        ----------
        x : float or array_like
            Along-track distance (m).

        Returns
        -------
        float or ndarray
            Approximate depth (m, positive down).
        """
        xa = np.asarray(x, dtype=float)
        z = np.full(xa.shape, self.A0)
        for w, a, ph in zip(self.wavenumbers, self.amplitudes, self.phases, strict=True):
            z = z + a * np.sin(w * xa + ph)
        return float(z) if z.ndim == 0 else z

    __call__ = evaluate

    def exo_state(self, x: float) -> FloatArray:
        """Exo-system state of eq. (6) that produces this series at ``x``.

        Parameters
        ----------
        x : float
            Along-track distance (m).

        Returns
        -------
        ndarray, shape (2N+1,)
            ``[A0, A_1 sin(W_1 x + phi_1), A_1 cos(W_1 x + phi_1), ...]`` (m), so
            that ``F xi`` with ``F = [1, 1, 0, 1, 0, ...]`` is the series value.
        """
        xi = np.empty(2 * self.n_harmonics + 1)
        xi[0] = self.A0
        arg = self.wavenumbers * float(x) + self.phases
        xi[1::2] = self.amplitudes * np.sin(arg)
        xi[2::2] = self.amplitudes * np.cos(arg)
        return xi


def fourier_fit(
    seabed: Seabed, n_harmonics: int, horizon_m: float, x0: float, x1: float
) -> FourierFit:
    """Least-squares ("open-loop") Fourier approximation of a seabed window.

    Fits ``A0 + sum_i (a_i sin(W_i x) + b_i cos(W_i x))``, ``W_i = 2 pi i / T_x``,
    to the seabed samples with ``x0 <= x <= x1`` (the analytic sinusoid is
    evaluated exactly there), then ``A_i = hypot(a_i, b_i)`` and
    ``phi_i = atan2(b_i, a_i)``. This is the open-loop approximation of the
    paper's Fig. 3 (``N = 1, 2``, ``T_x = 100 m``).

    Parameters
    ----------
    seabed : Seabed
        Profile to approximate.
    n_harmonics : int
        Number of harmonics ``N >= 0``.
    horizon_m : float
        Fundamental period ``T_x`` (m), > 0.
    x0, x1 : float
        Window (m), ``0 <= x0 < x1 <= seabed.length``.

    Returns
    -------
    FourierFit
        Coefficients, residuals and an evaluator.

    Raises
    ------
    SeabedError
        If the arguments are out of range or the window has too few samples to
        determine ``2N + 1`` coefficients.
    """
    label = seabed.name
    if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, int | np.integer):
        raise SeabedError(f"{label}: n_harmonics must be an integer, got {n_harmonics!r}")
    n = int(n_harmonics)
    if n < 0:
        raise SeabedError(f"{label}: n_harmonics must be >= 0, got {n}")
    T = float(horizon_m)
    if not (math.isfinite(T) and T > 0.0):
        raise SeabedError(f"{label}: Fourier horizon must be > 0 m, got {horizon_m!r}")
    a, b = float(x0), float(x1)
    tol = _UNIFORM_RTOL * seabed.spacing
    if not (math.isfinite(a) and math.isfinite(b) and a < b):
        raise SeabedError(f"{label}: Fourier window needs x0 < x1, got [{x0!r}, {x1!r}] m")
    if a < -tol or b > seabed.length + tol:
        raise SeabedError(
            f"{label}: Fourier window [{a:g}, {b:g}] m is outside the seabed "
            f"[0, {seabed.length:g}] m"
        )
    sel = (seabed.x >= a - tol) & (seabed.x <= b + tol)
    xs = seabed.x[sel]
    m = 2 * n + 1
    if xs.size < m:
        raise SeabedError(
            f"{label}: Fourier window [{a:g}, {b:g}] m has {xs.size} samples, "
            f"needs at least {m} for {n} harmonics"
        )
    zs = seabed.depth_at(xs)
    w = 2.0 * np.pi * np.arange(1, n + 1) / T
    cols = [np.ones_like(xs)]
    for wi in w:
        cols += [np.sin(wi * xs), np.cos(wi * xs)]
    design = np.column_stack(cols)
    coef, _, rank, _ = np.linalg.lstsq(design, zs, rcond=None)
    if rank < m:
        raise SeabedError(
            f"{label}: Fourier fit is singular (rank {rank} < {m}); "
            "use a longer window or fewer harmonics"
        )
    sin_c, cos_c = coef[1::2], coef[2::2]
    amp = np.hypot(sin_c, cos_c)
    phase = np.where(amp > 0.0, np.arctan2(cos_c, sin_c), 0.0)
    resid = zs - design @ coef
    return FourierFit(
        A0=float(coef[0]),
        amplitudes=_readonly(np.asarray(amp, dtype=float)),
        phases=_readonly(np.asarray(phase, dtype=float)),
        horizon_m=T,
        x0=a,
        x1=b,
        rms_residual_m=float(np.sqrt(np.mean(resid**2))),
        max_residual_m=float(np.max(np.abs(resid))),
    )
