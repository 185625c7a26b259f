"""The off-line design of Algorithm 1: gains (:mod:`.gains`), the stability analysis
of Section 4 (:mod:`.stability`) and the pipeline that runs every stage (:mod:`.pipeline`)."""

from .gains import GainSet, design_gains
from .pipeline import (
    Design,
    Progress,
    measure_residuals,
    regulator_hessian_q,
    run_design,
)
from .stability import Stability, UnstableDesignError, analyse

__all__ = ["Design", "GainSet", "Progress", "Stability", "UnstableDesignError", "analyse",
           "design_gains", "measure_residuals", "regulator_hessian_q", "run_design"]
