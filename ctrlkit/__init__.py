"""ctrlkit: control design from specifications, minimum-energy plans and Monte Carlo comparisons.

The public surface is what this module exports; everything in a module whose name starts with an
underscore is private.
"""

from ctrlkit import lessons, paper, plotting, rigid_body
from ctrlkit._executors import DaskExecutor, dask_executor
from ctrlkit._plant import DoubleIntegratorPlant, Plant, StepSizeWarning, plant_for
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
from ctrlkit.montecarlo import ComparisonResult, WorkerError, compare, compare_rtoc_solvers, sweep
from ctrlkit.optimal import (
    RTOC_SOLVERS,
    MinEnergyPlan,
    min_energy_plan,
    rtoc_determinant,
    rtoc_matrix,
    solve_rtoc,
)
from ctrlkit.plant import double_integrator, pv_loop
from ctrlkit.rigid_body import EigenaxisPlan, RigidBodyScenario
from ctrlkit.rigid_body.optimal_slew import OptimalSlew, SlewConvergenceError, optimal_slew
from ctrlkit.scenario import Scenario
from ctrlkit.simulate import DivergenceWarning, SimulationResult, replay, simulate
from ctrlkit.specs import PVDesign, SecondOrderSpec, StepInfo, design_pv, pv_closed_loop, spec_from_gains

__version__ = "0.1.0"


def __getattr__(name: str):
    # ctrlkit.symbolic imports sympy: load it on first use (ck.symbolic or import ctrlkit.symbolic), never
    # with ctrlkit itself. It stays out of __all__ so that "from ctrlkit import *" does not load it either.
    if name == "symbolic":
        import importlib

        return importlib.import_module("ctrlkit.symbolic")
    raise AttributeError(f"module 'ctrlkit' has no attribute {name!r}")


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
    "DaskExecutor",
    "DivergenceWarning",
    "DoubleIntegratorPlant",
    "EigenaxisPlan",
    "MethodStatistics",
    "MinEnergyPlan",
    "Moments",
    "OpenLoop",
    "OptimalSlew",
    "PVDesign",
    "Plant",
    "RTOCCLIPatch",
    "RigidBodyScenario",
    "Scenario",
    "SecondOrderSpec",
    "SimulationResult",
    "SlewConvergenceError",
    "StepInfo",
    "StepSizeWarning",
    "WorkerError",
    "__version__",
    "compare",
    "compare_rtoc_solvers",
    "control_law_inversion_filter",
    "dask_executor",
    "design_pv",
    "double_integrator",
    "double_integrator_filter",
    "lessons",
    "make_controller",
    "min_energy_plan",
    "nominal_response",
    "optimal_slew",
    "paper",
    "plant_for",
    "plotting",
    "pv_closed_loop",
    "pv_loop",
    "replay",
    "rigid_body",
    "rtoc_determinant",
    "rtoc_matrix",
    "simulate",
    "solve_rtoc",
    "spec_from_gains",
    "sweep",
]
