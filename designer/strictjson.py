"""Strict JSON: every JSON file or line bottomfollow writes parses with a strict parser.

JSON has no ``NaN`` or ``Infinity``; Python's :mod:`json` writes them unless told not to.
:func:`clean` turns every non-finite float into ``null`` (and numpy scalars into Python
ones), and :func:`dumps` then serialises with ``allow_nan=False``, so a non-finite number
that slipped through is an error here, never a file other tools reject.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["clean", "dumps"]


def clean(obj: Any) -> Any:
    """Replace non-finite floats by ``None`` (strict JSON), numpy scalars by Python ones."""
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean(v) for v in obj]
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def dumps(obj: Any, **kwargs: Any) -> str:
    """``json.dumps(clean(obj), allow_nan=False, **kwargs)``."""
    return json.dumps(clean(obj), allow_nan=False, **kwargs)
