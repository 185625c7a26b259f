"""Seabed analysis (designer/seabed/analysis.py): synthetic oracles, then the shipped surveys."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bottomfollow.designer.seabed import (
    Grid,
    SeabedError,
    bathymetry_dir,
    cut_transect,
    load_grid,
)
from bottomfollow.designer.seabed.analysis import candidates, survey_cuts
from bottomfollow.designer.seabed.relief import along_track_spectrum, slope_statistics

WAVELENGTH = 25.0  # m, synthetic sinusoid
AMPLITUDE = 1.0  # m
K0 = 2.0 * math.pi / WAVELENGTH


def _sinusoid_grid() -> Grid:
    """400 x 60 m at 0.5 m; depth 20 + sin(k0 x), crests north-south (constant heading east)."""
    x = np.arange(0.0, 400.0 + 0.25, 0.5)
    y = np.arange(0.0, 60.0 + 0.25, 0.5)
    z = 20.0 + AMPLITUDE * np.sin(K0 * x)
    return Grid(depth=np.tile(z, (len(y), 1)), dx=0.5, dy=0.5, name="sinusoid")


def _sinusoid_cuts() -> list:
    g = _sinusoid_grid()
    return [cut_transect(g, (5.0 + 7.0 * i, 10.0 + 10.0 * i), (305.0 + 7.0 * i, 10.0 + 10.0 * i),
                         1.0, name=f"east{i}") for i in range(4)]


def test_sinusoid_spectrum_peak_and_variances() -> None:
    sp = along_track_spectrum(_sinusoid_cuts(), V_d=0.5)
    i = int(np.argmax(sp.psd_depth))
    assert abs(sp.k[i] - K0) <= sp.dk  # peak bin 0.2503 vs 0.2513 rad/m, dk 0.0209
    assert abs(sp.dominant_wavenumber() - K0) <= 0.02 * sp.dk  # refined: 0.25140
    assert sp.depth_variance == pytest.approx(AMPLITUDE**2 / 2, rel=0.02)  # 0.5003 m^2
    assert sp.slope_variance == pytest.approx((AMPLITUDE * K0) ** 2 / 2, rel=0.03)  # 0.03166
    np.testing.assert_allclose(sp.omega, 0.5 * sp.k)


def test_sinusoid_candidates() -> None:
    sp = along_track_spectrum(_sinusoid_cuts())
    cs = candidates(sp, V_d=0.5, theta_max_deg=45.0)
    assert cs
    top = cs[0]
    assert top.N == 1 and top.T_x == pytest.approx(WAVELENGTH, rel=0.005)  # 24.99 m
    assert top.amplitude == pytest.approx(AMPLITUDE, rel=0.05)  # 1.000 m
    assert top.half_width == pytest.approx(1.25 * top.amplitude)  # Collocation().box_margin
    assert top.coverage > 0.99  # 0.99999
    for c in cs:  # T_x 25, 25, 50, 50, 75 m for (N, j) (1,1) (2,1) (2,2) (3,2) (3,3)
        j = round(c.T_x / WAVELENGTH)
        assert 1 <= j <= c.N and c.T_x == pytest.approx(j * WAVELENGTH, rel=0.01)
        assert c.harmonic_amplitudes[j - 1] == pytest.approx(AMPLITUDE, rel=0.05)
        assert c.half_width >= 1.25 * j * c.harmonic_amplitudes[j - 1] - 1e-12


def test_plane_slope_statistics() -> None:
    slope = math.tan(math.radians(5.0))
    x = np.arange(0.0, 200.0 + 0.5, 1.0)
    g = Grid(depth=np.tile(30.0 + slope * x, (101, 1)), dx=1.0, dy=1.0, name="plane")
    cuts = [cut_transect(g, (0.0, y), (200.0, y), 1.0) for y in (10.0, 50.0, 90.0)]
    for s in slope_statistics(cuts).values():
        assert s.rms_deg == pytest.approx(5.0) and s.p95_deg == pytest.approx(5.0)
        assert s.max_deg == pytest.approx(5.0)
    # random headings see the along-track component: never steeper than the plane
    for s in slope_statistics(survey_cuts(g, 5, 60.0, seed=3)).values():
        assert s.max_deg <= 5.0 + 1e-9


def test_too_little_coverage_raises() -> None:
    depth = np.full((101, 101), np.nan)
    depth[10:41, 10:41] = 25.0  # a 30 x 30 m covered block: diagonal 42.4 m
    g = Grid(depth=depth, dx=1.0, dy=1.0, name="patch")
    with pytest.raises(SeabedError, match="no covered cut as long as the mission needs") as err:
        survey_cuts(g, 3, 100.0, seed=1)
    fits = float(str(err.value).split("about ")[1].split(" m")[0])
    assert 10.0 <= fits <= 42.5  # 17 m (found by the draw)
    assert len(survey_cuts(g, 3, 0.8 * fits, seed=1)) == 3


def _survey(name: str, length_m: float) -> tuple:
    cuts = survey_cuts(load_grid(bathymetry_dir() / name), 6, length_m, seed=1)
    sp = along_track_spectrum(cuts)
    return cuts, sp, candidates(sp, V_d=0.5, theta_max_deg=45.0)


def test_real_surveys() -> None:
    p_cuts, _, p_cand = _survey("portsmouth_sh2007_grid.npz", 200.0)
    b_cuts, _, b_cand = _survey("bering_jd211_grid.npz", 400.0)
    m_cuts, _, m_cand = _survey("monterey_canyon_grid.npz", 200.0)
    p_dom = p_cand[0].band.dominant_wavelength_m
    m_dom = m_cand[0].band.dominant_wavelength_m
    assert 8.0 <= p_dom <= 30.0  # 18.2 m (sand waves)
    assert m_dom > p_dom  # 134 m at 200 m cuts (344 m with 600 m cuts)
    b_stats = slope_statistics(b_cuts)
    assert b_stats[10.0].rms_deg < 3.0  # 0.26 deg (1 m: 0.53, 50 m: 0.11; max 1 m 2.5)
    p_stats = slope_statistics(p_cuts)
    assert b_stats[10.0].rms_deg < p_stats[10.0].rms_deg  # Portsmouth 1.54 deg (1 m: 4.19)
    for c in p_cand + b_cand + m_cand:
        assert 0.0 < c.coverage <= 1.0 + 1e-9 and c.half_width >= c.amplitude > 0.0
    assert p_cand[0].T_x == pytest.approx(p_dom, rel=0.2)  # 17.7 m, N 1, A 0.17, hw 0.21 m
