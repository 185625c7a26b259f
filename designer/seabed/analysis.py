"""The seabed as the vehicle will see it: random cuts, along-track spectra, exo-system candidates.

A survey grid is analysed through the straight tracks the vehicle could fly:

* :func:`survey_cuts` -- seeded random straight cuts lying entirely in covered cells;
* :func:`.relief.along_track_spectrum` and :func:`.relief.slope_statistics` measure
  their relief (spectra of depth and slope; slope statistics);
* :func:`followable_band` -- the wavenumbers the vehicle can follow (rules below);
* :func:`candidates` -- ranked ``(T_x, N, amplitude, half_width)`` proposals for the
  Fourier exo-system (:class:`~bottomfollow.designer.config.Exo`,
  :class:`~bottomfollow.designer.config.Collocation`).

Conventions: the exo-system of ``N`` harmonics of the fundamental ``Delta = 2 pi / T_x``
(rad/m) *covers* the wavenumbers ``[Delta / 2, (N + 1/2) Delta]``, harmonic ``i`` the bin
``[(i - 1/2) Delta, (i + 1/2) Delta]`` around ``Omega_i = i Delta``. Harmonic ``i`` gets
the box half-width ``hw / i`` (``regulator.box_shape``), so every harmonic's box has the
same peak slope ``(hw / i) Omega_i = 2 pi hw / T_x``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import Collocation
from .grid import Grid, random_transects
from .profile import Seabed, SeabedError
from .relief import (
    Spectrum,
    positive_float,
)

#: Fraction of the slope variance below the vehicle cutoff that the followable band keeps.
FOLLOW_FRACTION = 0.90
#: Default closed-loop bandwidth of the vehicle (rad/s): the modulus of the slow pole
#: pair of ``A_p + B_p K`` for the paper's gains, -0.1989 +/- 0.1827j (design notes, item 2).
DEFAULT_OMEGA_MAX = math.hypot(0.1989, 0.1827)
#: Score cost of each harmonic beyond the first (fraction of followable slope energy).
HARMONIC_COST = 0.05
#: A free fundamental is proposed only if it covers this much more than the anchored ones.
FREE_GAIN = 0.02
#: Number of trial fundamentals of the free search, per ``N``.
N_FREE_TRIALS = 400
#: Bisection steps when searching the longest covered cut.
_BISECT_STEPS = 8


# ---------------------------------------------------------------------------
# cuts
# ---------------------------------------------------------------------------


def survey_cuts(
    grid: Grid,
    count: int,
    length_m: float,
    seed: int,
    *,
    spacing_m: float = 1.0,
    max_slope_deg: float | None = None,
) -> list[Seabed]:
    """Seeded random straight cuts of a survey, entirely inside covered cells.

    Uses :func:`~bottomfollow.designer.seabed.grid.random_transects` (uniform start
    points and headings from ``numpy.random.default_rng(seed)``, at most ``50 count``
    draws, names ``cut0, cut1, ...``).

    Parameters
    ----------
    grid : Grid
        Survey grid.
    count : int
        Number of cuts wanted (>= 1).
    length_m : float
        Length of each cut (m), the stretch of track the mission needs.
    seed : int
        Seed of the draw.
    spacing_m : float
        Along-track sample spacing (m), ``0 < spacing_m <= length_m / 2``.
    max_slope_deg : float or None
        Steepest 10 m slope kept (deg); ``None`` keeps every covered cut.

    Returns
    -------
    list of Seabed
        ``count`` cuts, in the order drawn.

    Raises
    ------
    SeabedError
        If an argument is out of range, or the draw finds fewer than ``count`` covered
        cuts of ``length_m``; the message then gives the longest length at which the
        same seeded draw finds ``count`` cuts (halving, then 8 bisection steps), a lower
        bound on the longest covered straight cut.
    """
    label = grid.name
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
        raise SeabedError(f"{label}: cut count must be an integer >= 1, got {count!r}")
    length = positive_float(length_m, "cut length", label)
    h = positive_float(spacing_m, "cut spacing", label)
    if h > length / 2.0:
        raise SeabedError(f"{label}: cut spacing {h:g} m must be at most half the length")
    slope = 90.0 if max_slope_deg is None else float(max_slope_deg)
    if not 0.0 < slope <= 90.0:
        raise SeabedError(f"{label}: max_slope_deg must be in (0, 90], got {max_slope_deg!r}")
    # random_transects measures slopes over 10 m baselines: a cut needs two such samples.
    min_len = max(2.0 * h, h * (max(1, round(10.0 / h)) + 1))

    def draw(ell: float) -> list[Seabed]:
        if ell < min_len:
            return []
        return random_transects(grid, int(count), ell, seed, max_slope_deg=slope,
                                spacing_m=h, prefix="cut")

    cuts = draw(length)
    if len(cuts) >= count:
        return cuts
    ok, bad = 0.0, length
    trial = length / 2.0
    while trial >= min_len:
        if len(draw(trial)) >= count:
            ok = trial
            break
        bad, trial = trial, trial / 2.0
    if ok == 0.0:
        raise SeabedError(
            f"{label}: the survey has no covered cut as long as the mission needs "
            f"({length:g} m); found fewer than {count} even at {min_len:g} m"
        )
    for _ in range(_BISECT_STEPS):
        mid = 0.5 * (ok + bad)
        ok, bad = (mid, bad) if len(draw(mid)) >= count else (ok, mid)
    raise SeabedError(
        f"{label}: the survey has no covered cut as long as the mission needs "
        f"({length:g} m, {count} cuts); the longest that fits is about {ok:.0f} m"
        f" (by {50 * count} seeded draws)"
    )


# ---------------------------------------------------------------------------
# followable band and exo-system candidates
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FollowBand:
    """The wavenumbers the vehicle can follow (rules: :func:`followable_band`).

    Attributes
    ----------
    k_pitch : float
        Pitch-envelope cutoff (rad/m).
    k_bandwidth : float
        Bandwidth cutoff ``omega_max / V_d`` (rad/m).
    k_cutoff : float
        Vehicle cutoff used (rad/m): ``k_follow`` if given, else ``min(k_pitch,
        k_bandwidth)``, at most the Nyquist wavenumber.
    k_low, k_high : float
        The band (rad/m): lowest resolved bin to the wavenumber where the cumulative
        slope energy reaches ``FOLLOW_FRACTION`` of the energy below ``k_cutoff``.
    k_dominant : float
        Slope-PSD peak below ``k_cutoff`` (rad/m).
    slope_energy : float
        Slope variance below ``k_cutoff`` (the followable slope energy, ``(m/m)^2``).
    fraction_of_total : float
        ``slope_energy / spectrum.slope_variance``.
    """

    k_pitch: float
    k_bandwidth: float
    k_cutoff: float
    k_low: float
    k_high: float
    k_dominant: float
    slope_energy: float
    fraction_of_total: float

    @property
    def wavelengths_m(self) -> tuple[float, float]:
        """Band as wavelengths (m), longest first."""
        return 2.0 * math.pi / self.k_low, 2.0 * math.pi / self.k_high

    @property
    def dominant_wavelength_m(self) -> float:
        """``2 pi / k_dominant`` (m)."""
        return 2.0 * math.pi / self.k_dominant


def followable_band(
    spectrum: Spectrum,
    *,
    V_d: float,
    theta_max_deg: float,
    k_follow: float | None = None,
    omega_max: float = DEFAULT_OMEGA_MAX,
) -> FollowBand:
    """The wavelength band carrying the slope energy the vehicle can follow.

    Rules (``P_s`` = slope PSD, ``E(k) = int_0^k P_s dk'``):

    1. Pitch envelope: a sinusoid of amplitude ``A`` and wavenumber ``k`` needs slope
       ``A k <= tan(theta_max)``. The content below ``k``, taken as one sinusoid of the
       same slope variance, has peak slope ``sqrt(2 E(k))``; ``k_pitch`` is the largest
       bin with ``sqrt(2 E(k)) <= tan(theta_max)`` (the lowest bin if none).
    2. Bandwidth: the vehicle follows temporal frequencies up to ``omega_max`` (rad/s),
       so ``k_bandwidth = omega_max / V_d``.
    3. ``k_cutoff = k_follow`` if given, else ``min(k_pitch, k_bandwidth)``, clipped to
       the Nyquist wavenumber.
    4. The band is ``[k_low, k_high]``: ``k_low`` the lowest resolved bin
       (``2 pi / segment``), ``k_high`` the first bin where ``E(k)`` reaches
       ``FOLLOW_FRACTION`` (0.90) of ``E(k_cutoff)``.
    5. ``k_dominant`` is :meth:`Spectrum.dominant_wavenumber` below ``k_cutoff``.

    Parameters
    ----------
    spectrum : Spectrum
        From :func:`along_track_spectrum`.
    V_d : float
        Mission speed (m/s).
    theta_max_deg : float
        Pitch envelope (deg), in (0, 90).
    k_follow : float or None
        Vehicle cutoff (rad/m) overriding rules 1-2.
    omega_max : float
        Vehicle bandwidth (rad/s); default :data:`DEFAULT_OMEGA_MAX`.

    Returns
    -------
    FollowBand

    Raises
    ------
    SeabedError
        If a parameter is out of range or the spectrum has no slope energy below the
        cutoff.
    """
    speed = positive_float(V_d, "V_d", "seabed candidates")
    th = float(theta_max_deg)
    if not 0.0 < th < 90.0:
        raise SeabedError(f"seabed candidates: theta_max_deg must be in (0, 90), got {th!r}")
    wmax = positive_float(omega_max, "omega_max", "seabed candidates")
    k = spectrum.k
    cum = np.cumsum(spectrum.psd_slope) * spectrum.dk
    within = np.flatnonzero(np.sqrt(2.0 * cum) <= math.tan(math.radians(th)))
    k_pitch = float(k[within[-1]]) if within.size else float(k[0])
    k_bw = wmax / speed
    if k_follow is None:
        k_cut = min(k_pitch, k_bw)
    else:
        k_cut = positive_float(k_follow, "k_follow", "seabed candidates")
    k_cut = min(max(k_cut, float(k[0])), float(k[-1]))
    below = k <= k_cut * (1.0 + 1e-12)
    energy = float(cum[below][-1])
    if not energy > 0.0:
        raise SeabedError(f"seabed candidates: no slope energy below {k_cut:g} rad/m")
    i_hi = int(np.searchsorted(cum, FOLLOW_FRACTION * energy))
    return FollowBand(
        k_pitch=k_pitch, k_bandwidth=k_bw, k_cutoff=k_cut, k_low=float(k[0]),
        k_high=float(k[min(i_hi, int(np.flatnonzero(below)[-1]))]),
        k_dominant=spectrum.dominant_wavenumber(k_cut), slope_energy=energy,
        fraction_of_total=energy / spectrum.slope_variance,
    )


@dataclass(frozen=True)
class Candidate:
    """A proposed exo-system (``Exo.N``, ``Exo.T_x``, ``Exo.amplitude``) and box.

    Attributes
    ----------
    T_x : float
        Fourier horizon (m).
    N : int
        Number of harmonics.
    anchor : int
        Harmonic placed on the dominant wavenumber (``T_x = 2 pi anchor / k_dominant``);
        0 for a free fundamental.
    amplitude : float
        ``sqrt(2 x depth variance in [Delta/2, (N+1/2) Delta])`` (m).
    harmonic_amplitudes : tuple of float
        ``A_i = sqrt(2 x depth variance in [(i-1/2) Delta, (i+1/2) Delta])`` (m).
    half_width : float
        ``box_margin x max(amplitude, max_i i A_i)`` (m), so that the box of harmonic
        ``i``, ``half_width / i``, holds ``A_i`` with the margin.
    coverage : float
        Fraction of the followable slope energy (below ``k_cutoff``) in the covered bins.
    score : float
        ``coverage - HARMONIC_COST (N - 1)``, the ranking key.
    box_slope_deg : float
        Pitch the box corner asks for: ``atan(N 2 pi half_width / T_x)`` (deg).
    within_envelope : bool
        ``box_slope_deg <= theta_max_deg``.
    band : FollowBand
        The band the candidate was built from.
    """

    T_x: float
    N: int
    anchor: int
    amplitude: float
    harmonic_amplitudes: tuple[float, ...]
    half_width: float
    coverage: float
    score: float
    box_slope_deg: float
    within_envelope: bool
    band: FollowBand

    @property
    def wavenumbers(self) -> tuple[float, ...]:
        """Harmonic wavenumbers ``2 pi i / T_x`` (rad/m)."""
        return tuple(2.0 * math.pi * i / self.T_x for i in range(1, self.N + 1))


def candidates(
    spectrum: Spectrum,
    *,
    V_d: float,
    theta_max_deg: float,
    max_harmonics: int = 3,
    k_follow: float | None = None,
    omega_max: float = DEFAULT_OMEGA_MAX,
    box_margin: float | None = None,
    max_candidates: int = 5,
) -> list[Candidate]:
    """Ranked ``(T_x, N, amplitude, half_width)`` proposals covering the followable band.

    Rules (band from :func:`followable_band`; ``Delta = 2 pi / T_x``):

    1. Anchored fundamentals: for ``N = 1 .. max_harmonics`` and ``j = 1 .. N``, harmonic
       ``j`` sits on the dominant wavenumber: ``T_x = 2 pi j / k_dominant``.
    2. Free fundamental: per ``N``, the ``Delta`` among ``N_FREE_TRIALS`` log-spaced values
       in ``[k_low, k_cutoff / N]`` with the largest coverage; kept only if it covers
       ``FREE_GAIN`` (0.02) more than the best anchored candidate of that ``N``.
    3. A candidate is kept only if its fundamental is resolved (``Delta >= k_low``) and
       its top harmonic is followable (``N Delta <= k_cutoff``).
    4. Coverage: slope energy in the bins of ``[Delta/2, (N+1/2) Delta]`` below
       ``k_cutoff``, over the slope energy below ``k_cutoff``.
    5. Amplitudes: ``sqrt(2 x band depth variance)`` over the covered band, and per
       harmonic bin; ``half_width = box_margin x max(amplitude, max_i i A_i)``.
    6. Ranking: by ``score = coverage - HARMONIC_COST (N - 1)`` (0.05 a harmonic), those
       within the pitch envelope (``atan(N 2 pi half_width / T_x) <= theta_max``) first,
       ties by shorter ``T_x``; near duplicates (same ``N``, ``T_x`` within 1 %) dropped.

    Parameters
    ----------
    spectrum : Spectrum
        From :func:`along_track_spectrum`.
    V_d : float
        Mission speed (m/s).
    theta_max_deg : float
        Pitch envelope (deg), ``Limits.theta_max_deg``.
    max_harmonics : int
        Largest ``N`` proposed (>= 1).
    k_follow : float or None
        Vehicle cutoff (rad/m) overriding the pitch and bandwidth rules.
    omega_max : float
        Vehicle bandwidth (rad/s).
    box_margin : float or None
        Box margin; ``None``: ``Collocation().box_margin``.
    max_candidates : int
        Number of candidates returned at most.

    Returns
    -------
    list of Candidate
        Best first; may be empty if no fundamental satisfies rule 3.

    Raises
    ------
    SeabedError
        If a parameter is out of range (see also :func:`followable_band`).
    """
    if isinstance(max_harmonics, bool) or not isinstance(max_harmonics, int) or max_harmonics < 1:
        raise SeabedError(f"seabed candidates: max_harmonics must be an integer >= 1, "
                          f"got {max_harmonics!r}")
    margin = Collocation().box_margin if box_margin is None else positive_float(
        box_margin, "box_margin", "seabed candidates")
    band = followable_band(spectrum, V_d=V_d, theta_max_deg=theta_max_deg, k_follow=k_follow,
                           omega_max=omega_max)
    k = spectrum.k
    follow = k <= band.k_cutoff * (1.0 + 1e-12)
    ps = np.where(follow, spectrum.psd_slope, 0.0)
    tol = 1e-9

    def coverage(delta: float, n: int) -> float:
        m = (k >= (0.5 - tol) * delta) & (k <= (n + 0.5 + tol) * delta)
        return float(np.sum(ps[m]) * spectrum.dk / band.slope_energy)

    def ok(delta: float, n: int) -> bool:
        return delta >= band.k_low * (1 - 1e-9) and n * delta <= band.k_cutoff * (1 + 1e-9)

    def build(delta: float, n: int, anchor: int) -> Candidate:
        var = spectrum.band_variance((0.5 - tol) * delta, (n + 0.5 + tol) * delta)
        amps = tuple(
            math.sqrt(2.0 * spectrum.band_variance((i - 0.5) * delta, (i + 0.5) * delta))
            for i in range(1, n + 1)
        )
        amp = math.sqrt(2.0 * var)
        hw = margin * max(amp, max(i * a for i, a in enumerate(amps, start=1)))
        t_x = 2.0 * math.pi / delta
        cov = coverage(delta, n)
        box = math.degrees(math.atan(n * 2.0 * math.pi * hw / t_x))
        return Candidate(T_x=t_x, N=n, anchor=anchor, amplitude=amp, harmonic_amplitudes=amps,
                         half_width=hw, coverage=cov, score=cov - HARMONIC_COST * (n - 1),
                         box_slope_deg=box, within_envelope=box <= float(theta_max_deg),
                         band=band)

    found: list[Candidate] = []
    for n in range(1, max_harmonics + 1):
        anchored = [build(band.k_dominant / j, n, j) for j in range(1, n + 1)
                    if ok(band.k_dominant / j, n)]
        found += anchored
        hi = band.k_cutoff / n
        if hi >= band.k_low:
            trials = np.geomspace(band.k_low, hi, N_FREE_TRIALS)
            covs = [coverage(float(d), n) for d in trials]
            best = float(trials[int(np.argmax(covs))])
            best_anchored = max((c.coverage for c in anchored), default=-1.0)
            if max(covs) > best_anchored + FREE_GAIN:
                found.append(build(best, n, 0))
    found.sort(key=lambda c: (not c.within_envelope, -c.score, c.T_x))
    out: list[Candidate] = []
    for c in found:
        if any(o.N == c.N and abs(o.T_x - c.T_x) <= 0.01 * c.T_x for o in out):
            continue
        out.append(c)
    return out[: max(1, int(max_candidates))]


@dataclass(frozen=True)
class Roughness:
    """A power-law fit ``S(k) = c k^-beta`` (one-sided, m^2 per rad/m) of a spectrum over
    ``[k_lo, k_hi]`` (rad/m): the ``[seabed]`` roughness (``roughness_c``,
    ``roughness_beta``); ``variance`` (m^2) is the band's measured variance, which the fit
    reproduces exactly."""

    c: float
    beta: float
    k_lo: float
    k_hi: float
    variance: float


#: Range of the fitted exponent (``seabed.roughness_beta``'s).
BETA_RANGE = (0.0, 6.0)


def roughness_fit(spectrum: Spectrum, k_lo: float, k_hi: float) -> Roughness:
    """Fit the roughness above the exo-system's band ``k_lo`` to the bins of ``spectrum``
    up to ``k_hi`` (rad/m, at most the Nyquist wavenumber).

    ``beta`` is the least-squares slope of ``log psd_depth`` against ``log k`` on the
    band's positive bins (clipped to :data:`BETA_RANGE`); ``c`` then makes the
    power law's variance over ``[k_lo, k_hi]`` (closed form,
    :func:`..design.seabed_model.power_law_variance`) the band's measured variance,
    the figure the filter's measurement noise follows from. No energy in the band
    (or fewer than two bins): ``c = 0``.
    """
    from ..design.seabed_model import power_law_variance  # the model's own formula

    k_top = min(float(k_hi), float(spectrum.k[-1]))
    m = (spectrum.k >= k_lo) & (spectrum.k <= k_top) & (spectrum.psd_depth > 0.0)
    var = spectrum.band_variance(k_lo, k_top)
    if int(np.count_nonzero(m)) < 2 or not var > 0.0:
        return Roughness(0.0, 2.0, float(k_lo), float(k_hi), 0.0)
    slope = float(np.polyfit(np.log(spectrum.k[m]), np.log(spectrum.psd_depth[m]), 1)[0])
    beta = min(max(-slope, BETA_RANGE[0]), BETA_RANGE[1])
    unit = power_law_variance(1.0, beta, float(k_lo), k_top)
    return Roughness(float(var / unit), beta, float(k_lo), float(k_hi), var)
