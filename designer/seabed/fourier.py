"""Least-squares truncated Fourier series of a seabed window (the paper's Fig. 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np
from numpy.typing import ArrayLike

from .profile import (
    _UNIFORM_RTOL,
    FloatArray,
    Seabed,
    SeabedError,
    _readonly,
)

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
