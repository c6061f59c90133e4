"""ctrlkit: control design from specifications, minimum-energy plans and Monte Carlo comparisons.

The public surface is what this module exports; everything in a module whose name starts with an
underscore is private.
"""

from ctrlkit import lessons, paper, plotting
from ctrlkit._stats import MethodStatistics, Moments
from ctrlkit.controllers import (
    ALL_METHODS,
    METHODS,
    PV,
    RTOC,
    CLIPatch,
    Controller,
    DIPatch,
    DIPatchTuned,
    OpenLoop,
    RTOCCLIPatch,
    make_controller,
)
from ctrlkit.filters import (
    NOMINAL_METHODS,
    control_law_inversion_filter,
    double_integrator_filter,
    nominal_response,
)
from ctrlkit.montecarlo import ComparisonResult, compare, compare_rtoc_solvers, sweep
from ctrlkit.optimal import (
    RTOC_SOLVERS,
    MinEnergyPlan,
    min_energy_plan,
    rtoc_determinant,
    rtoc_matrix,
    solve_rtoc,
)
from ctrlkit.plant import double_integrator, pv_loop
from ctrlkit.scenario import Scenario
from ctrlkit.simulate import DivergenceWarning, SimulationResult, simulate
from ctrlkit.specs import PVDesign, SecondOrderSpec, StepInfo, design_pv, pv_closed_loop, spec_from_gains

__version__ = "0.1.0"

__all__ = [
    "ALL_METHODS",
    "METHODS",
    "NOMINAL_METHODS",
    "PV",
    "RTOC",
    "RTOC_SOLVERS",
    "CLIPatch",
    "ComparisonResult",
    "Controller",
    "DIPatch",
    "DIPatchTuned",
    "DivergenceWarning",
    "MethodStatistics",
    "MinEnergyPlan",
    "Moments",
    "OpenLoop",
    "PVDesign",
    "RTOCCLIPatch",
    "Scenario",
    "SecondOrderSpec",
    "SimulationResult",
    "StepInfo",
    "__version__",
    "compare",
    "compare_rtoc_solvers",
    "control_law_inversion_filter",
    "design_pv",
    "double_integrator",
    "double_integrator_filter",
    "lessons",
    "make_controller",
    "min_energy_plan",
    "nominal_response",
    "paper",
    "plotting",
    "pv_closed_loop",
    "pv_loop",
    "rtoc_determinant",
    "rtoc_matrix",
    "simulate",
    "solve_rtoc",
    "spec_from_gains",
    "sweep",
]
