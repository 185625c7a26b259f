"""The whole ``[seabed]`` model fitted to a survey's along-track spectrum (issue 20, item 1;
the derivation is in ``docs/seabed-model.md``, section "Fitting the model to a survey").

One-sided depth spectra (m^2 per rad/m) of the model's processes, in the distance
``x`` (m), with ``Delta = 2 pi / T_x`` the exo-system's fundamental and
``Omega_i = i Delta``:

* the mean depth, a random walk of intensity ``m``: ``m^2 / (pi k^2)``;
* the slope, a random walk of intensity ``s`` (the depth its integral):
  ``s^2 / (pi k^4)``;
* harmonic ``i``, both coefficients Gauss-Markov of intensity ``q_i`` and reversion
  ``r``: a line at ``Omega_i`` of half-width ``r``,
  ``(q_i^2 / 2 pi) / ((k - Omega_i)^2 + r^2)`` (for ``r << Omega_i``), of variance
  ``P_i = q_i^2 / (2 r)`` and peak ``S(Omega_i) = q_i^2 / (2 pi r^2)``.

The fit, band by band:

1. below the fundamental's band (``3 dk <= k < Delta / 2``; the two lowest bins are
   the Hann window's main lobe around the detrended trend): ``m^2`` and ``s^2`` by
   non-negative least squares of ``(model - S) / model``, iteratively reweighted
   (:data:`WALK_PASSES`; a periodogram bin's scatter is proportional to its density);
2. harmonic ``i``'s band ``[(i - 1/2) Delta, (i + 1/2) Delta)``: the variance ``P_i``
   and the peak ``S_i(Omega_i)`` of the spectrum less the walks' share of step 1;
   the reversion is the inverse of the bands' integral correlation length,
   ``r = sum_i P_i / (pi sum_i S_i(Omega_i))`` (``P / (pi S(Omega))`` is ``r`` for the
   line above, and ``Delta / pi`` for a band of flat spectrum), and the walk makes the
   harmonics' stationary variance the bands', ``harmonic_walk^2 = 2 r sum_i P_i /
   sum_i i^-2`` (the model's ``q_i = harmonic_walk / i``);
   steps 1 and 2 alternate (:data:`FIT_PASSES`), each on the spectrum less the other's
   model (the lines' Lorentzian tails reach into the walks' band);
3. the roughness above the ride-over wavenumber: :func:`.analysis.roughness_fit` of the
   spectrum itself. The line and the walks are models of their own bands; their far
   tails (a line's ``k^-2``) are not claimed: subtracted from a real seabed's steeper
   spectrum (``k^-3`` to ``k^-4``) they would leave no roughness at all.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .analysis import Roughness, roughness_fit
from .profile import SeabedError
from .relief import Spectrum

#: The lowest bin (index from 0 at ``k = dk``) of the walks' fit: the bins ``dk`` and
#: ``2 dk`` are within the Hann window's main lobe around ``k = 0``, where the linear
#: detrend of each Welch segment removes the walks' power.
FIRST_WALK_BIN = 2

#: Passes of the alternation between step 1 (on the spectrum less the harmonics' lines)
#: and step 2 (on the spectrum less the walks): a line's Lorentzian tail reaches into the
#: walks' band and the walks' into the lines'; four passes settle both to 1e-3 on the
#: synthetic seabeds of ``tests/test_seabed_model.py``.
FIT_PASSES = 4

#: Iterations of the walks' weighted least squares: a periodogram bin scatters about
#: the true density in proportion to it (chi-square), so each bin is weighed by the
#: model's density of the previous pass (iteratively reweighted least squares, which
#: converges to the Whittle likelihood's fit of the bins' mean); the first pass by the
#: data's.
WALK_PASSES = 8

#: Upper bound of every fitted intensity and reversion: the range of the ``[seabed]``
#: keys (``docs/parameters.md``).
KEY_MAX = 1.0


@dataclass(frozen=True)
class SeabedFit:
    """The ``[seabed]`` keys fitted to a spectrum (units of ``docs/parameters.md``).

    ``band_variance`` is ``sum_i P_i`` (m^2), the harmonics' stationary variance;
    ``walk_bins`` the number of bins the walks were fitted on (0: too few, the walks
    are 0).
    """

    mean_walk: float
    harmonic_walk: float
    harmonic_reversion: float
    slope_walk: float
    roughness: Roughness
    band_variance: float
    walk_bins: int

    def keys(self) -> dict[str, float]:
        """The ``[seabed]`` keys it sets."""
        return {"mean_walk": self.mean_walk, "harmonic_walk": self.harmonic_walk,
                "harmonic_reversion": self.harmonic_reversion, "slope_walk": self.slope_walk,
                "roughness_c": self.roughness.c,
                "roughness_beta": self.roughness.beta}


def walk_psd(k: np.ndarray, mean_walk: float, slope_walk: float) -> np.ndarray:
    """One-sided depth PSD (m^2 per rad/m) of the mean and slope random walks at ``k``."""
    k = np.asarray(k, dtype=float)
    return (mean_walk**2 / k**2 + slope_walk**2 / k**4) / math.pi


def harmonic_psd(k: np.ndarray, harmonic_walk: float, reversion: float, N: int,
                 T_x: float) -> np.ndarray:
    """One-sided depth PSD (m^2 per rad/m) of the ``N`` Gauss-Markov harmonics over ``T_x``
    (m) of walk ``harmonic_walk`` (harmonic ``i``: ``/ i``) and reversion ``reversion``
    (1/m) at ``k``; zero without a reversion (lines of zero width)."""
    k = np.asarray(k, dtype=float)
    out = np.zeros_like(k)
    if reversion <= 0.0 or harmonic_walk <= 0.0:
        return out
    for i in range(1, int(N) + 1):
        om = 2.0 * math.pi * i / float(T_x)
        q2 = (harmonic_walk / i) ** 2
        out += q2 / (2.0 * math.pi) * (1.0 / ((k - om) ** 2 + reversion**2)
                                       + 1.0 / ((k + om) ** 2 + reversion**2))
    return out


def fit_walks(spectrum: Spectrum, k_top: float) -> tuple[float, float, int]:
    """``(mean_walk, slope_walk, bins)``: step 1 of the module docstring on the bins
    ``FIRST_WALK_BIN <= index`` with ``k < k_top`` (rad/m)."""
    from scipy.optimize import nnls

    k = np.asarray(spectrum.k, dtype=float)
    s = np.asarray(spectrum.psd_depth, dtype=float)
    m = (np.arange(len(k)) >= FIRST_WALK_BIN) & (k < k_top) & (s > 0.0)
    n = int(np.count_nonzero(m))
    if n < 2:
        return 0.0, 0.0, n
    km, sm = k[m], s[m]
    basis = np.column_stack([1.0 / (math.pi * km**2), 1.0 / (math.pi * km**4)])
    scale = sm  # the first pass weighs by the data, then by the model (IRLS)
    x = np.zeros(2)
    for _ in range(WALK_PASSES):
        x, _ = nnls(basis / scale[:, None], sm / scale)
        model = basis @ x
        if not np.all(model > 0.0):
            break
        scale = model
    return (min(math.sqrt(float(x[0])), KEY_MAX), min(math.sqrt(float(x[1])), KEY_MAX), n)


def seabed_fit(spectrum: Spectrum, N: int, T_x: float, k_lo: float, k_hi: float) -> SeabedFit:
    """Fit every ``[seabed]`` key to ``spectrum`` for an exo-system of ``N`` harmonics over
    ``T_x`` (m), the roughness above the ride-over wavenumber ``k_lo`` up to ``k_hi``
    (rad/m); the steps of the module docstring.

    Raises
    ------
    SeabedError
        If ``N < 1`` or ``T_x`` is not positive and finite.
    """
    if int(N) < 1 or not (math.isfinite(T_x) and T_x > 0.0):
        raise SeabedError(f"seabed fit: N = {N!r} and T_x = {T_x!r} m must be >= 1 and > 0")
    delta = 2.0 * math.pi / float(T_x)
    n = int(N)
    k = np.asarray(spectrum.k, dtype=float)
    psd = np.asarray(spectrum.psd_depth, dtype=float)
    inv_sq = sum(1.0 / (i * i) for i in range(1, n + 1))
    mw = sw = hw = r = p_sum = 0.0
    nbins = 0
    for _ in range(FIT_PASSES):
        low = dataclasses.replace(spectrum, psd_depth=psd - harmonic_psd(k, hw, r, n, T_x))
        mw, sw, nbins = fit_walks(low, 0.5 * delta)
        resid = np.maximum(psd - walk_psd(k, mw, sw), 0.0)
        p_sum = peak_sum = 0.0
        for i in range(1, n + 1):
            band = (k >= (i - 0.5) * delta) & (k < (i + 0.5) * delta)
            if np.any(band):
                p_sum += float(np.sum(resid[band])) * spectrum.dk
                peak_sum += float(np.interp(i * delta, k[band], resid[band]))
        if p_sum > 0.0 and peak_sum > 0.0:
            r = min(p_sum / (math.pi * peak_sum), KEY_MAX)
            hw = min(math.sqrt(2.0 * r * p_sum / inv_sq), KEY_MAX)
        else:
            r = hw = 0.0
    return SeabedFit(mean_walk=mw, harmonic_walk=hw, harmonic_reversion=r, slope_walk=sw,
                     roughness=roughness_fit(spectrum, k_lo, k_hi),
                     band_variance=p_sum, walk_bins=nbins)

__all__ = ["FIRST_WALK_BIN", "FIT_PASSES", "KEY_MAX", "WALK_PASSES", "SeabedFit", "fit_walks",
           "harmonic_psd", "seabed_fit", "walk_psd"]
