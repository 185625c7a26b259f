"""Seabeds: profiles along a track, grids, readers, the shipped catalogue, Fourier fits.

Modules, from the bottom up:

* :mod:`.profile` -- the :class:`Seabed` profile type and the paper's sinusoid;
* :mod:`.io` -- transect files (CSV ``x_m,depth_m``);
* :mod:`.grid` -- bathymetry grids (``.npz``), straight and random cuts;
* :mod:`.catalogue` -- the measured seabeds shipped with the package, by name;
* :mod:`.readers`, :mod:`.survey` -- survey files (BAG, GeoTIFF, XYZ) into grids;
* :mod:`.relief`, :mod:`.analysis` -- spectra and slopes of cuts; the followable band and
  the exo-system's candidates;
* :mod:`.model_fit` -- the whole ``[seabed]`` model fitted to a spectrum (``tune``);
* :mod:`.families` -- synthetic families (sand waves, boulders, ramps, steps, ...);
* :mod:`.spec` -- the ``--seabed SEABED`` specifications of the command line;
* :mod:`.fourier` -- least-squares Fourier series of a window (the paper's Fig. 3).
"""

from .catalogue import (
    BATHYMETRY_ENV,
    MONTEREY_END_XY,
    MONTEREY_FLANK_END_XY,
    MONTEREY_FLANK_START_XY,
    MONTEREY_START_XY,
    bathymetry_dir,
    bering_transect,
    monterey_canyon_transect,
    monterey_flank_transect,
    portsmouth_transect,
)
from .fourier import FourierFit, fourier_fit
from .grid import Grid, cut_transect, load_grid, random_cuts, random_transects
from .io import load_csv
from .profile import (
    SINUSOID_AMPLITUDE_M,
    SINUSOID_MEAN_M,
    SINUSOID_PHASE_RAD,
    SINUSOID_WAVENUMBER,
    Seabed,
    SeabedError,
    sinusoid,
    sinusoid_depth,
    sinusoid_slope,
)
from .spec import resolve_seabed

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
    "random_cuts",
    "random_transects",
    "resolve_seabed",
    "sinusoid",
    "sinusoid_depth",
    "sinusoid_slope",
]
