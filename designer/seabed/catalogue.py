"""The measured seabeds shipped with bottomfollow, by name."""

from __future__ import annotations

import os
from dataclasses import replace
from importlib import resources
from pathlib import Path

from .grid import cut_transect, load_grid
from .io import load_csv
from .profile import (
    Seabed,
    SeabedError,
)

#: Environment variable that overrides the location of the bathymetry folder.
BATHYMETRY_ENV = "BOTTOMFOLLOW_BATHYMETRY"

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

_PORTSMOUTH_CSV = "portsmouth_transect.csv"
_BERING_CSV = "bering_transect.csv"
_MONTEREY_GRID = "monterey_canyon_grid.npz"
_BATHY_README = "bathymetry README.md"


# ---------------------------------------------------------------------------
# shipped data
# ---------------------------------------------------------------------------


def bathymetry_dir() -> Path:
    """Locate the bathymetry folder: the package's own data, or an override.

    The environment variable ``BOTTOMFOLLOW_BATHYMETRY`` if set (non-empty),
    otherwise the ``data/`` folder shipped inside this package (its
    ``README.md`` gives the provenance of every file).

    Returns
    -------
    Path
        The folder (resolved).

    Raises
    ------
    SeabedError
        If the override is not a folder.
    """
    env = os.environ.get(BATHYMETRY_ENV, "").strip()
    if env:
        d = Path(env).expanduser()
        if not d.is_dir():
            raise SeabedError(f"{BATHYMETRY_ENV}={env}: not a directory")
        return d.resolve()
    return Path(str(resources.files("bottomfollow.designer.seabed") / "data")).resolve()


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
