"""The regulator equations (10) and their pseudo-spectral solution (Section 3, Step 3).

:mod:`.cheb` holds the Chebyshev nodes and barycentric interpolation,
:mod:`.table` the solved table, its interpolant and the residual of eq. (10),
:mod:`.solver` the pieces the methods share (the linear oracle, the Newton
solver), :mod:`.orbit`, :mod:`.tensor` and :mod:`.paper_basis` the three
collocation methods (orbit, tensor Chebyshev, the paper's eq. 15 basis), and
:mod:`.collocation` the choice among them (:func:`solve`).
"""

from .collocation import solve
from .orbit import solve_orbit
from .paper_basis import solve_paper
from .solver import NewtonSolver, RegulatorError, linear_regulator
from .table import RegulatorTable, box_shape, orbit_coordinates, residual, test_points
from .tensor import parity_coefficients, solve_tensor, sparse_dm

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
