"""The regulator equations (10) and their pseudo-spectral solution (Section 3, Step 3).

:mod:`.cheb` holds the Chebyshev nodes and barycentric interpolation,
:mod:`.collocation` the linear oracle, the table and the three collocation
methods (orbit, tensor Chebyshev, the paper's eq. 15 basis).
"""

from .collocation import (
    NewtonSolver,
    RegulatorError,
    RegulatorTable,
    box_shape,
    linear_regulator,
    orbit_coordinates,
    parity_coefficients,
    residual,
    solve,
    solve_orbit,
    solve_paper,
    solve_tensor,
    sparse_dm,
    test_points,
)

__all__ = [
    "NewtonSolver",
    "RegulatorError",
    "RegulatorTable",
    "box_shape",
    "linear_regulator",
    "orbit_coordinates",
    "parity_coefficients",
    "residual",
    "solve",
    "solve_orbit",
    "solve_paper",
    "solve_tensor",
    "sparse_dm",
    "test_points",
]
