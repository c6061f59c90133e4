"""The three-axis rigid body of ``RIGID_BODY.md``: kinematics, plan, scenario, controllers, engine."""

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
from ctrlkit.rigid_body.plan import EigenaxisPlan, RigidBodyPlan
from ctrlkit.rigid_body.scenario import RigidBodyGains, RigidBodyScenario

__all__ = [
    "EigenaxisPlan",
    "RigidBodyGains",
    "RigidBodyPlan",
    "RigidBodyScenario",
    "dcm_to_mrp",
    "dcm_to_quaternion",
    "dcm_to_rotvec",
    "mrp_b_matrix",
    "mrp_error_angle",
    "mrp_shadow",
    "mrp_to_dcm",
    "mrp_to_rotvec",
    "relative_mrp",
    "rotvec_to_dcm",
    "rotvec_to_mrp",
    "skew",
]
