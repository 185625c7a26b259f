"""Solve the regulator equations (10) with the configured method (Section 3, Step 3).

The methods live in :mod:`.orbit`, :mod:`.tensor` and :mod:`.paper_basis`; the
table they yield and its residual in :mod:`.table`.
"""

from __future__ import annotations

from typing import Any

from ..config import CollocationMethod, Config
from ..model import Model
from .orbit import solve_orbit
from .paper_basis import solve_paper
from .table import RegulatorTable
from .tensor import solve_tensor


def solve(cfg: Config, model: Model, progress: Any = None) -> RegulatorTable:
    """Solve eq. (10) with the configured method and record its residuals."""
    method = cfg.method
    if method is CollocationMethod.ORBIT:
        table = solve_orbit(cfg, model)
    elif method is CollocationMethod.PAPER:
        table = solve_paper(cfg, model)
    else:
        table = solve_tensor(cfg, model, progress)
    return table
