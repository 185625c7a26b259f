"""``tune`` fills every ``[seabed]`` key from the survey's spectrum
(:mod:`bottomfollow.designer.seabed.model_fit`; docs/seabed-model.md, "Fitting the model
to a survey").

The oracles are independent of the fit: seabeds drawn in numpy from the model's
statement (random walks, exact AR(1) steps of the Gauss-Markov harmonics), spectra
written out from the processes' closed forms, and the bias of the stated rule for a
Lorentzian line computed from its own formula.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from bottomfollow.designer.config import load_config
from bottomfollow.designer.seabed.analysis import Candidate
from bottomfollow.designer.seabed.model_fit import seabed_fit
from bottomfollow.designer.seabed.profile import Seabed, SeabedError
from bottomfollow.designer.seabed.relief import Spectrum, along_track_spectrum
from bottomfollow.designer.tune.configs import candidate_toml

TRUE = {"mean_walk": 0.05, "slope_walk": 0.002, "harmonic_walk": 0.05,
        "harmonic_reversion": 0.02}
T_X, N_H = 50.0, 2


def _draw(rng: np.random.Generator, n: int, h: float) -> np.ndarray:
    """A seabed of the model (no roughness): depth (m) every ``h`` m."""
    x = np.arange(n) * h
    z = np.cumsum(TRUE["mean_walk"] * math.sqrt(h) * rng.standard_normal(n))
    slope = np.cumsum(TRUE["slope_walk"] * math.sqrt(h) * rng.standard_normal(n))
    z += np.cumsum(slope) * h
    r = TRUE["harmonic_reversion"]
    a = math.exp(-r * h)
    for i in range(1, N_H + 1):
        sd = TRUE["harmonic_walk"] / i / math.sqrt(2.0 * r)  # stationary std
        for trig in (np.cos, np.sin):
            e = rng.standard_normal(n)
            c = np.empty(n)
            c[0] = sd * e[0]
            for j in range(1, n):
                c[j] = a * c[j - 1] + math.sqrt(1.0 - a * a) * sd * e[j]
            z += c * trig(2.0 * math.pi * i * x / T_X)
    return z - z.min() + 10.0


@pytest.mark.parametrize("seed", [3, 4])
def test_fit_recovers_a_drawn_seabed(seed: int) -> None:
    """16 cuts of 2 km drawn from a known model: the walks within 25 %, the harmonics'
    walk and reversion within 25 % (their stated bias for this line is -20 %, below)."""
    rng = np.random.default_rng(seed)
    n = 2000
    cuts = [Seabed(np.arange(n) * 1.0, _draw(rng, n, 1.0), f"draw{j}", "test_seabed_fit")
            for j in range(16)]
    fit = seabed_fit(along_track_spectrum(cuts, V_d=0.5), N_H, T_X, 1.0, 3.0)
    for key, want in TRUE.items():
        assert getattr(fit, key) == pytest.approx(want, rel=0.25), key
    assert fit.walk_bins >= 10


def _spectrum(k: np.ndarray, psd: np.ndarray) -> Spectrum:
    dk = float(k[1] - k[0])
    return Spectrum(k=k, wavelength_m=2 * np.pi / k, omega=0.5 * k, psd_depth=psd,
                    psd_slope=k ** 2 * psd, dk=dk, depth_variance=float(np.sum(psd) * dk),
                    slope_variance=float(np.sum(k ** 2 * psd) * dk), V_d=0.5, spacing_m=0.5,
                    segment_m=2 * np.pi / dk, n_cuts=1, detrend="linear")


def test_fit_of_closed_form_spectra() -> None:
    """Exact densities, no scatter: the walks alone come back to 1e-6; a single line of
    half-width ``r`` comes back with the bias of the stated rule, the share of a
    Lorentzian within its band, ``(2 / pi) atan(Delta / (2 r))``, on ``r`` and on
    ``harmonic_walk`` alike (to 1 %); the rest of the line's tails, which the fitted
    line lacks, moves the walks by under 10 %; a roughness that dominates above the
    ride-over wavenumber keeps its exponent to 0.2 (the walks' and the line's tails are
    not subtracted from it)."""
    dk = 1.0e-3
    k = dk * np.arange(1, 12000)
    m, s = 0.03, 0.001
    walks = (m * m / k ** 2 + s * s / k ** 4) / math.pi
    T_x = 60.0
    om = 2 * math.pi / T_x
    delta = om
    q, r = 0.04, 0.01
    line = q * q / (2 * math.pi) * (1 / ((k - om) ** 2 + r * r) + 1 / ((k + om) ** 2 + r * r))
    k_lo = 0.6
    rough = np.where(k >= k_lo, 5.0e-2 * k ** -3.0, 0.0)
    fit = seabed_fit(_spectrum(k, walks + line + rough), 1, T_x, k_lo, 6.0)
    assert fit.mean_walk == pytest.approx(m, rel=0.1)
    assert fit.slope_walk == pytest.approx(s, rel=0.1)
    share = 2.0 / math.pi * math.atan(delta / (2.0 * r))
    assert fit.harmonic_reversion == pytest.approx(share * r, rel=0.01)
    assert fit.harmonic_walk == pytest.approx(share * q, rel=0.01)
    assert fit.roughness.beta == pytest.approx(3.0, abs=0.2)
    # nothing but the walks: exact walks, no harmonic
    bare = seabed_fit(_spectrum(k, walks), 1, T_x, k_lo, 6.0)
    assert bare.mean_walk == pytest.approx(m, rel=1e-6)
    assert bare.slope_walk == pytest.approx(s, rel=1e-6)
    assert bare.harmonic_walk == 0.0 and bare.harmonic_reversion == 0.0


def test_fit_without_walk_bins_and_bad_band() -> None:
    """A spectrum that starts above the fundamental's half band has no walks' bins: the
    walks are 0, not a guess; ``N < 1`` or a bad ``T_x`` is a :class:`SeabedError`."""
    k = 0.2 + 0.01 * np.arange(400)
    sp = _spectrum(k, 1e-3 * k ** -2.0)
    fit = seabed_fit(sp, 1, 20.0, 1.0, 4.0)
    assert fit.walk_bins == 0 and fit.mean_walk == 0.0 and fit.slope_walk == 0.0
    for bad in ((0, 20.0), (1, 0.0), (1, float("nan"))):
        with pytest.raises(SeabedError):
            seabed_fit(sp, *bad, 1.0, 4.0)


def test_candidate_takes_the_whole_fit() -> None:
    """``tune``'s candidate: every ``[seabed]`` key but ``roughness_k_hi`` from the fit,
    the walks then times the observer scale, no slope walk without the tracker."""
    base = load_config("real_seabed")
    dk = 2.0e-3
    k = dk * np.arange(1, 3000)
    om = 2 * math.pi / 40.0
    psd = ((0.02 ** 2 / k ** 2 + 0.001 ** 2 / k ** 4) / math.pi
           + 0.03 ** 2 / (2 * math.pi) / ((k - om) ** 2 + 0.01 ** 2)
           + np.where(k >= 0.6, 1e-4 * k ** -2.0, 0.0))
    sp = _spectrum(k, psd)
    cand = Candidate(N=1, T_x=40.0, amplitude=0.5, half_width=0.6, anchor=1,
                     coverage=0.9, score=1.0, box_slope_deg=5.0, within_envelope=True,
                     harmonic_amplitudes=(0.5,), band=None)  # type: ignore[arg-type]
    one = tomllib.loads(candidate_toml(base, cand, "c", spectrum=sp))["seabed"]
    two = tomllib.loads(candidate_toml(base, cand, "c", observer_scale=2.0, tracker=False,
                                       spectrum=sp))["seabed"]
    assert one["mean_walk"] == pytest.approx(0.02, rel=0.1)
    assert one["slope_walk"] == pytest.approx(0.001, rel=0.1)
    assert one["harmonic_walk"] > 0.0 and one["harmonic_reversion"] > 0.0
    assert one["roughness_k_hi"] == base.seabed.roughness_k_hi
    for key in ("mean_walk", "harmonic_walk"):
        assert two[key] == pytest.approx(2.0 * one[key], rel=1e-12)
    assert two["slope_walk"] == 0.0
    for key in ("harmonic_reversion", "roughness_c", "roughness_beta"):
        assert two[key] == pytest.approx(one[key], rel=1e-12)
