"""The physical limit of bottom following: trajectory optimisation (``bottomfollow bound``).

Modules: :mod:`.ocp` (the vehicle model with the survey speed held, RK4 multiple
shooting, the IPOPT solver) and :mod:`.limit` (the full-preview limit in overlapping
windows, the sensor-preview receding horizon and "flying the mean", the figures).
Layer: above :mod:`..sim`, below :mod:`..tune`.
"""

from .limit import (
    DENSE_DT_S,
    FULL_INTERVAL_S,
    BoundOptions,
    BoundResult,
    Trajectory,
    beam_preview,
    bound,
    ping_period,
)
from .ocp import CONVERGED, BoundError, Vehicle, plan_solver

__all__ = ["CONVERGED", "DENSE_DT_S", "FULL_INTERVAL_S", "BoundError", "BoundOptions",
           "BoundResult", "Trajectory", "Vehicle", "beam_preview", "bound", "ping_period",
           "plan_solver"]
