"""The design model: the vertical-plane vehicle of eqs. (1), (2), (4), (7) and the
exo-system of eq. (6), symbolically in CasADi (:mod:`.vertical`)."""

from .vertical import (
    FP_PARAMETERS,
    Model,
    build_model,
    exo_matrices,
    fp_function,
    fp_parameters,
    heave_rhs,
)

__all__ = ["FP_PARAMETERS", "Model", "build_model", "exo_matrices", "fp_function", "fp_parameters",
           "heave_rhs"]
