"""Seabed specifications of the command line (``--seabed SEABED``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .catalogue import (
    bathymetry_dir,
    bering_transect,
    monterey_canyon_transect,
    monterey_flank_transect,
    portsmouth_transect,
)
from .families import FAMILY_NAMES, family_seabed
from .grid import Grid, cut_transect, load_grid
from .io import load_csv
from .profile import (
    Seabed,
    SeabedError,
    sinusoid,
)

#: The shipped seabeds by their command-line names.
_NAMED: dict[str, Callable[[], Seabed]] = {
    "sinusoid": sinusoid,
    "portsmouth": portsmouth_transect,
    "bering": bering_transect,
    "monterey": monterey_canyon_transect,
    "monterey_flank": monterey_flank_transect,
}
#: Names :func:`resolve_seabed` accepts besides files.
SEABED_NAMES = tuple(_NAMED)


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
        ``family:NAME[:KEY=VALUE,...]``, a synthetic family
        (:func:`.families.family_seabed`; NAME one of :data:`.families.FAMILY_NAMES`);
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
        raise SeabedError(f"seabed: empty specification (use {', '.join(SEABED_NAMES)}, a CSV "
                          "path or GRID.npz:X0,Y0:X1,Y1)")
    factory = _NAMED.get(key.lower())
    if factory is not None:
        return factory()
    if key.lower().startswith("family:"):
        return family_seabed(key)
    if ".npz:" in key:
        return _grid_cut(key)
    if not Path(key).exists():
        raise SeabedError(f"{key}: file not found, and not a shipped seabed (one of "
                          f"{', '.join(SEABED_NAMES)}; or a CSV file x_m,depth_m, "
                          "GRID.npz:X0,Y0:X1,Y1, or family:NAME[:KEY=VALUE,...] with NAME one of "
                          f"{', '.join(FAMILY_NAMES)})")
    return load_csv(key)


#: Grids loaded by :func:`_grid`, by (resolved path, modification time, size): a
#: campaign cuts hundreds of transects from the same three files. A :class:`Grid` is
#: immutable (read-only arrays), so sharing one is safe.
_GRIDS: dict[tuple[str, int, int], Grid] = {}
#: Grids kept at most.
GRID_CACHE = 8


def _grid(path: Path) -> Grid:
    """:func:`load_grid`, remembered while the file is unchanged."""
    try:
        st = path.stat()
    except OSError:
        return load_grid(path)  # its message names the file
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _GRIDS:
        if len(_GRIDS) >= GRID_CACHE:
            _GRIDS.pop(next(iter(_GRIDS)))  # the oldest
        _GRIDS[key] = load_grid(path)
    return _GRIDS[key]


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
    grid = _grid(path)
    name = f"{path.stem}:{parts[0]}:{parts[1]}"
    return cut_transect(grid, points[0], points[1], 1.0, name=name)
