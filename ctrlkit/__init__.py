"""ctrlkit: control design from specifications, minimum-energy plans and Monte Carlo comparisons.

The public surface is what this module exports; everything in a module whose name starts with an
underscore is private.
"""

from ctrlkit.optimal import (
    RTOC_SOLVERS,
    MinEnergyPlan,
    min_energy_plan,
    rtoc_determinant,
    rtoc_matrix,
    solve_rtoc,
)
from ctrlkit.specs import PVDesign, SecondOrderSpec, StepInfo, design_pv, pv_closed_loop, spec_from_gains

__version__ = "0.1.0"

__all__ = [
    "RTOC_SOLVERS",
    "MinEnergyPlan",
    "PVDesign",
    "SecondOrderSpec",
    "StepInfo",
    "__version__",
    "design_pv",
    "min_energy_plan",
    "pv_closed_loop",
    "rtoc_determinant",
    "rtoc_matrix",
    "solve_rtoc",
    "spec_from_gains",
]
