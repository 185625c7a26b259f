"""The relief a set of cuts shows: along-track spectra and slope statistics.

* :func:`along_track_spectrum` -- the cuts' averaged one-sided PSD of depth and of
  slope, in wavenumber (rad/m) and, at the mission speed, in temporal frequency
  (rad/s);
* :func:`slope_statistics` -- RMS, 95th percentile and maximum of ``|slope|`` per
  baseline.

:mod:`.analysis` draws the cuts and turns these measures into the followable band
and the exo-system's candidates (its docstring states the conventions).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..config import Mission
from .profile import FloatArray, Seabed, SeabedError, _readonly

#: Cuts must share one spacing to this relative tolerance.
_SPACING_RTOL = 1e-6


def positive_float(value: object, what: str, label: str) -> float:
    """``value`` as a finite float > 0; SeabedError naming ``label`` and ``what`` otherwise."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SeabedError(f"{label}: {what} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise SeabedError(f"{label}: {what} must be > 0, got {value!r}")
    return v


def check_cuts(cuts: Sequence[Seabed], min_samples: int = 2) -> float:
    """Common sample spacing of ``cuts`` (m); SeabedError if empty or mixed."""
    if len(cuts) == 0:
        raise SeabedError("seabed analysis: no cuts given")
    h = float(cuts[0].spacing)
    for c in cuts:
        if not isinstance(c, Seabed):
            raise SeabedError(f"seabed analysis: cuts must be Seabed profiles, got {c!r}")
        if abs(float(c.spacing) - h) > _SPACING_RTOL * h:
            raise SeabedError(
                f"seabed analysis: cut {c.name} has spacing {c.spacing:g} m, "
                f"cut {cuts[0].name} {h:g} m (all cuts need the same spacing)"
            )
        if len(c.depth) < min_samples:
            raise SeabedError(
                f"seabed analysis: cut {c.name} has {len(c.depth)} samples, "
                f"needs at least {min_samples}"
            )
    return h


# ---------------------------------------------------------------------------
# spectrum
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Spectrum:
    """Averaged one-sided along-track power spectral density of a set of cuts.

    Densities are per rad/m, so ``sum(psd_depth) * dk`` is the depth variance (m^2)
    and ``sum(psd_slope) * dk`` the slope variance. The zero-wavenumber bin (the mean,
    removed by the detrending) is dropped.

    Attributes
    ----------
    k : ndarray
        Wavenumbers (rad/m), ``dk, 2 dk, ...`` up to the Nyquist wavenumber ``pi / h``.
    wavelength_m : ndarray
        ``2 pi / k`` (m).
    omega : ndarray
        Temporal frequencies at the mission speed, ``V_d k`` (rad/s).
    psd_depth : ndarray
        PSD of depth (m^2 per rad/m).
    psd_slope : ndarray
        PSD of slope ``dz/dx``, ``k^2 psd_depth`` ((m/m)^2 per rad/m).
    dk : float
        Bin width (rad/m), ``2 pi / segment_m``.
    depth_variance : float
        Depth variance after detrending (m^2).
    slope_variance : float
        Total slope variance (dimensionless, ``(m/m)^2``).
    V_d : float
        Mission speed used for ``omega`` (m/s).
    spacing_m : float
        Along-track sample spacing ``h`` (m).
    segment_m : float
        Welch segment length (m), ``nperseg h``.
    n_cuts : int
        Number of cuts averaged.
    detrend : str
        Detrending applied per segment (``"linear"`` or ``"constant"``).
    """

    k: FloatArray
    wavelength_m: FloatArray
    omega: FloatArray
    psd_depth: FloatArray
    psd_slope: FloatArray
    dk: float
    depth_variance: float
    slope_variance: float
    V_d: float
    spacing_m: float
    segment_m: float
    n_cuts: int
    detrend: str

    def band_variance(self, k_lo: float, k_hi: float, *, slope: bool = False) -> float:
        """Variance of depth (m^2) or slope in the bins with ``k_lo <= k <= k_hi`` (rad/m)."""
        m = (self.k >= k_lo) & (self.k <= k_hi)
        psd = self.psd_slope if slope else self.psd_depth
        return float(np.sum(psd[m]) * self.dk)

    def dominant_wavenumber(self, k_max: float | None = None) -> float:
        """Wavenumber (rad/m) of the slope-PSD peak up to ``k_max`` (rad/m, None = Nyquist).

        The largest slope-PSD bin, refined by a parabola through ``log psd_depth`` of it
        and its two neighbours: the window smears a line at ``k0`` over its main lobe, and
        the ``k^2`` factor of the slope PSD would pull the refined position upwards.
        """
        kmax = float(self.k[-1]) if k_max is None else float(k_max)
        idx = np.flatnonzero(self.k <= kmax * (1.0 + 1e-12))
        if idx.size == 0:
            raise SeabedError(f"seabed spectrum: no bin at or below {kmax:g} rad/m")
        i = int(idx[np.argmax(self.psd_slope[idx])])
        if 0 < i < len(self.k) - 1 and np.all(self.psd_depth[i - 1 : i + 2] > 0.0):
            a, b, c = np.log(self.psd_depth[i - 1 : i + 2])
            den = a - 2.0 * b + c
            if den < 0.0:
                shift = min(max(0.5 * (a - c) / den, -0.5), 0.5)
                return float(self.k[i] + shift * self.dk)
        return float(self.k[i])


def _ro(a: np.ndarray) -> FloatArray:
    """A read-only float64 copy (:func:`..profile._readonly` on a copy)."""
    return _readonly(np.array(a, dtype=np.float64))


def along_track_spectrum(
    cuts: Sequence[Seabed],
    *,
    detrend: str = "linear",
    nperseg: int | None = None,
    V_d: float | None = None,
) -> Spectrum:
    """Averaged one-sided along-track PSD of depth and slope (Welch, Hann window).

    Each cut is split into Welch segments of ``nperseg`` samples (50 % overlap), each
    segment detrended, Hann-windowed and transformed; the segment periodograms are
    averaged per cut and the cuts averaged with weights equal to their number of
    segments. With the default ``nperseg`` (the shortest cut) a cut of that length is
    one windowed periodogram. Frequencies of ``scipy.signal.welch`` (cycles/m) become
    wavenumbers ``k = 2 pi f`` and the density is divided by ``2 pi`` (per rad/m).

    Parameters
    ----------
    cuts : sequence of Seabed
        Profiles with a common spacing ``h`` (m), e.g. from :func:`survey_cuts`.
    detrend : {"linear", "constant"}
        Trend removed from each segment before the transform.
    nperseg : int or None
        Welch segment length (samples, >= 8); ``None``: the shortest cut.
    V_d : float or None
        Mission speed (m/s) for ``omega = V_d k``; ``None``: ``Mission().V_d``.

    Returns
    -------
    Spectrum
        Wavenumbers, wavelengths, temporal frequencies, PSDs and variances.

    Raises
    ------
    SeabedError
        If there are no cuts, their spacings differ, ``detrend`` is unknown, a cut is
        shorter than ``nperseg`` or ``nperseg < 8``, or ``V_d`` is not positive.
    """
    if detrend not in ("linear", "constant"):
        raise SeabedError(f"seabed spectrum: detrend must be 'linear' or 'constant', "
                          f"got {detrend!r}")
    h = check_cuts(cuts, min_samples=8)
    n_min = min(len(c.depth) for c in cuts)
    nseg = n_min if nperseg is None else int(nperseg)
    if nseg < 8 or nseg > n_min:
        raise SeabedError(f"seabed spectrum: nperseg must be in [8, {n_min}] (shortest cut), "
                          f"got {nperseg!r}")
    speed = Mission().V_d if V_d is None else positive_float(V_d, "V_d", "seabed spectrum")
    from scipy.signal import welch  # scipy.signal takes 1 s to import: only here

    total = None
    weight = 0
    for c in cuts:
        f, p = welch(np.asarray(c.depth, dtype=float), fs=1.0 / h, window="hann",
                     nperseg=nseg, noverlap=nseg // 2, detrend=detrend, scaling="density")
        w = 1 + (len(c.depth) - nseg) // (nseg - nseg // 2)
        total = p * w if total is None else total + p * w
        weight += w
    assert total is not None
    psd_f = total / weight
    k = 2.0 * np.pi * f[1:]
    psd = psd_f[1:] / (2.0 * np.pi)
    dk = float(k[1] - k[0]) if len(k) > 1 else float(k[0])
    psd_slope = k**2 * psd
    return Spectrum(
        k=_ro(k), wavelength_m=_ro(2.0 * np.pi / k), omega=_ro(speed * k),
        psd_depth=_ro(psd), psd_slope=_ro(psd_slope), dk=dk,
        depth_variance=float(np.sum(psd) * dk), slope_variance=float(np.sum(psd_slope) * dk),
        V_d=speed, spacing_m=h, segment_m=nseg * h, n_cuts=len(cuts), detrend=detrend,
    )


# ---------------------------------------------------------------------------
# slope statistics
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SlopeStats:
    """Statistics of ``|slope|`` over one baseline, pooled over all cuts.

    Attributes
    ----------
    baseline_m : float
        Baseline actually used (m): the requested one rounded to whole samples.
    rms_deg, p95_deg, max_deg : float
        RMS, 95th percentile and maximum of ``atan(|z(x + b) - z(x)| / b)`` (deg), over
        every start sample ``x`` of every cut at least one baseline long.
    n : int
        Number of slope samples.
    """

    baseline_m: float
    rms_deg: float
    p95_deg: float
    max_deg: float
    n: int


def slope_statistics(
    cuts: Sequence[Seabed], baselines_m: Sequence[float] = (1.0, 10.0, 50.0)
) -> dict[float, SlopeStats]:
    """RMS, 95th percentile and maximum of the along-track ``|slope|`` per baseline.

    The slope over baseline ``b`` is the chord ``(z(x + b) - z(x)) / b`` for every
    sample ``x`` (sliding, overlapping chords), ``b`` rounded to ``round(b / h)`` samples.

    Parameters
    ----------
    cuts : sequence of Seabed
        Profiles with a common spacing ``h`` (m).
    baselines_m : sequence of float
        Baselines (m), each at least ``h`` and shorter than the longest cut.

    Returns
    -------
    dict of float to SlopeStats
        Keyed by the requested baseline (m).

    Raises
    ------
    SeabedError
        If there are no cuts, their spacings differ, or a baseline is below ``h`` or
        not shorter than the longest cut.
    """
    h = check_cuts(cuts)
    longest = max(len(c.depth) for c in cuts)
    out: dict[float, SlopeStats] = {}
    for b in baselines_m:
        bf = positive_float(b, "baseline", "seabed slope statistics")
        step = int(round(bf / h))
        if step < 1 or step >= longest:
            raise SeabedError(
                f"seabed slope statistics: baseline {bf:g} m must be in [{h:g}, "
                f"{(longest - 1) * h:g}] m (spacing to longest cut)"
            )
        parts = [np.abs(c.depth[step:] - c.depth[:-step]) for c in cuts if len(c.depth) > step]
        deg = np.degrees(np.arctan(np.concatenate(parts) / (step * h)))
        out[b] = SlopeStats(
            baseline_m=step * h, rms_deg=float(np.sqrt(np.mean(deg**2))),
            p95_deg=float(np.percentile(deg, 95.0)), max_deg=float(np.max(deg)), n=deg.size,
        )
    return out
