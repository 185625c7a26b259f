"""Seabed profiles along a track: the :class:`Seabed` type and the paper's sinusoid.

A :class:`Seabed` is a depth profile ``z_s(x)`` along the AUV track: ``x`` is the
horizontal along-track distance (m, uniformly sampled, starting at 0) and
``depth`` is the seabed depth (m, positive down, NED convention).
:func:`sinusoid` is the paper's test seabed ``z_s(x) = 48 + 5 sin(0.2 x + pi/4)``
(Section 5), evaluated analytically by :meth:`Seabed.depth_at`.

Every bad input raises :class:`SeabedError` with a one-line message that names
the file (or seabed) and what is wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Paper test seabed ``z_s(x) = SINUSOID_MEAN_M + SINUSOID_AMPLITUDE_M *
#: sin(SINUSOID_WAVENUMBER * x + SINUSOID_PHASE_RAD)``.
SINUSOID_MEAN_M = 48.0
SINUSOID_AMPLITUDE_M = 5.0
SINUSOID_WAVENUMBER = 0.2  # rad/m
SINUSOID_PHASE_RAD = math.pi / 4.0

_UNIFORM_RTOL = 1e-6  # relative tolerance on the sample spacing
_COUNT_EPS = 1e-9  # slack when counting samples that fit in a length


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
