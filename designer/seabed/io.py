"""Readers of seabed transect files (CSV with columns ``x_m,depth_m``)."""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np

from .profile import (
    _COUNT_EPS,
    _UNIFORM_RTOL,
    Seabed,
    SeabedError,
)

# ---------------------------------------------------------------------------
# CSV transects
# ---------------------------------------------------------------------------


def _parse_float(text: str, where: str, column: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise SeabedError(f"{where}: {column} value {text.strip()!r} is not a number") from None


def load_csv(path: str | os.PathLike[str]) -> Seabed:
    """Load a seabed transect from a CSV file.

    The file needs a header row with the columns ``x_m`` (along-track
    distance, m) and ``depth_m`` (depth, m, positive down), in any order;
    other columns are ignored, blank lines are skipped. ``x`` is shifted to
    start at 0. If the spacing is not uniform (every step within 1e-6
    relative of the mean step) the profile is resampled by linear
    interpolation to the median spacing (the samples stop at the last
    multiple of it that fits); shifting and resampling are recorded in
    ``source``. Rows are numbered from 1 for the first data row (the header
    is line 1 of the file, data row ``k`` is on line ``k + 1`` when there are
    no blank lines); messages give both.

    Parameters
    ----------
    path : str or os.PathLike
        CSV file.

    Returns
    -------
    Seabed
        ``name`` is the file stem, ``source`` the file path plus processing notes.

    Raises
    ------
    SeabedError
        If the file is missing or empty, the header or a column is missing, a
        value is not a number, there are fewer than 2 data rows, a row has a
        non-finite x or depth (the first such row is named; rows are never
        dropped silently), x is not strictly increasing, or a depth is negative.
    """
    p = Path(path)
    fname = str(path)
    if not p.exists():
        raise SeabedError(f"{fname}: file not found")
    if not p.is_file():
        raise SeabedError(f"{fname}: not a regular file")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise SeabedError(f"{fname}: cannot be read ({exc})") from None
    if not text.strip():
        raise SeabedError(f"{fname}: file is empty")

    rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines()))]
    rows = [(line, r) for line, r in rows if any(c.strip() for c in r)]
    if not rows:
        raise SeabedError(f"{fname}: file is empty (no values)")
    header_line, header = rows[0]
    names = [c.strip() for c in header]
    for col in ("x_m", "depth_m"):
        if names.count(col) > 1:
            raise SeabedError(f"{fname}: column {col!r} appears more than once in the header")
    missing = [c for c in ("x_m", "depth_m") if c not in names]
    if missing:
        if all(_is_number(c) for c in names):
            raise SeabedError(
                f"{fname}: header row missing (line {header_line} is numeric; "
                "expected columns 'x_m' and 'depth_m')"
            )
        raise SeabedError(
            f"{fname}: column {missing[0]!r} missing (header has {', '.join(map(repr, names))})"
        )
    ix, iz = names.index("x_m"), names.index("depth_m")

    data = rows[1:]
    if len(data) < 2:
        raise SeabedError(f"{fname}: needs at least 2 data rows, found {len(data)}")
    xs = np.empty(len(data))
    zs = np.empty(len(data))
    for k, (line, r) in enumerate(data):
        where = f"{fname}: row {k + 1} (line {line})"
        for col, j in (("x_m", ix), ("depth_m", iz)):
            if j >= len(r) or not r[j].strip():
                raise SeabedError(f"{where}: value for {col!r} missing")
        xs[k] = _parse_float(r[ix], where, "x_m")
        zs[k] = _parse_float(r[iz], where, "depth_m")

    bad_x = ~np.isfinite(xs)
    bad_z = ~np.isfinite(zs)
    if np.any(bad_x | bad_z):
        k = int(np.argmax(bad_x | bad_z))
        what = f"x_m ({xs[k]})" if bad_x[k] else f"depth ({zs[k]})"
        raise SeabedError(
            f"{fname}: row {k + 1} (line {data[k][0]}) has a non-finite {what}; "
            "rows are not dropped silently"
        )
    steps = np.diff(xs)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0)) + 1
        raise SeabedError(
            f"{fname}: x_m not increasing at row {k + 1} (line {data[k][0]}): "
            f"{xs[k]:g} after {xs[k - 1]:g}"
        )
    if np.any(zs < 0.0):
        k = int(np.argmax(zs < 0.0))
        raise SeabedError(
            f"{fname}: row {k + 1} (line {data[k][0]}) has a negative depth ({zs[k]:g} m); "
            "depth must be positive down"
        )

    notes = [f"CSV file {fname}"]
    x0 = xs[0]
    h_mean = (xs[-1] - x0) / (len(xs) - 1)
    h = float(np.median(steps))
    if np.max(np.abs(steps - h_mean)) <= _UNIFORM_RTOL * h_mean:  # same test as Seabed
        x = xs - x0
    else:
        n = int(math.floor((xs[-1] - x0) / h + _COUNT_EPS)) + 1
        x = np.arange(n) * h
        zs = np.interp(x + x0, xs, zs)
        notes.append(
            f"resampled from non-uniform spacing ({steps.min():g}..{steps.max():g} m) "
            f"to {h:g} m by linear interpolation ({len(xs)} -> {n} samples)"
        )
    if x0 != 0.0:
        notes.append(f"x shifted by {-x0:g} m to start at 0")
    return Seabed(x=x, depth=zs, name=p.stem, source="; ".join(notes))


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
