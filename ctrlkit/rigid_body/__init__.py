"""The three-axis rigid body of ``RIGID_BODY.md``: kinematics, plan, scenario, controllers, engine.

The python-control view (:mod:`ctrlkit.rigid_body.nlsys`) imports python-control when it is called.
"""

from ctrlkit._engine import StepSizeWarning
from ctrlkit.rigid_body.controllers import (
    METHODS,
    PV,
    RTOC,
    CLIPatch,
    DIPatch,
    DIPatchTuned,
    OpenLoop,
    RigidBodyController,
    make_controller,
)
from ctrlkit.rigid_body.engine import (
    METRICS,
    PLANT,
    RigidBodyDraws,
    RigidBodyPlant,
    check_step,
    divergence,
    draw_blocks,
    integrate,
)
from ctrlkit.rigid_body.kinematics import (
    dcm_to_mrp,
    dcm_to_quaternion,
    dcm_to_rotvec,
    mrp_b_matrix,
    mrp_error_angle,
    mrp_shadow,
    mrp_to_dcm,
    mrp_to_rotvec,
    relative_mrp,
    rotvec_to_dcm,
    rotvec_to_mrp,
    skew,
)
from ctrlkit.rigid_body.nlsys import controller_system, nominal_response, rigid_body_system
from ctrlkit.rigid_body.plan import EigenaxisPlan, RigidBodyPlan
from ctrlkit.rigid_body.scenario import RigidBodyGains, RigidBodyScenario

__all__ = [
    "METHODS",
    "METRICS",
    "PLANT",
    "PV",
    "RTOC",
    "CLIPatch",
    "DIPatch",
    "DIPatchTuned",
    "EigenaxisPlan",
    "OpenLoop",
    "RigidBodyController",
    "RigidBodyDraws",
    "RigidBodyGains",
    "RigidBodyPlan",
    "RigidBodyPlant",
    "RigidBodyScenario",
    "StepSizeWarning",
    "check_step",
    "controller_system",
    "dcm_to_mrp",
    "dcm_to_quaternion",
    "dcm_to_rotvec",
    "divergence",
    "draw_blocks",
    "integrate",
    "make_controller",
    "mrp_b_matrix",
    "mrp_error_angle",
    "mrp_shadow",
    "mrp_to_dcm",
    "mrp_to_rotvec",
    "nominal_response",
    "relative_mrp",
    "rigid_body_system",
    "rotvec_to_dcm",
    "rotvec_to_mrp",
    "skew",
]
