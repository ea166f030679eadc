"""ROS message <-> plain typed sample (SI units, SNAME body frame FRD / NED).

See :mod:`msg_adapters.convert` for every topic's fields, frames and units.
"""
from __future__ import annotations

from msg_adapters.convert import (
    BODY_FRAME,
    DEFAULT_SIGMAS,
    DVL_FRAME,
    FIN_JOINTS,
    FRAMES,
    IMU,
    JOINT_STATE,
    ODOMETRY,
    PROPELLER_JOINT,
    TWIST_COV_STAMPED,
    TYPESTORE,
    WORLD_FRAME,
    AdapterError,
    Sigmas,
    ahrs_to_imu,
    dvl_to_twist,
    fin_command_to_joint_state,
    fin_current_to_joint_state,
    imu_to_ahrs,
    joint_state_to_fin_angles,
    joint_state_to_fin_command,
    joint_state_to_fin_current,
    joint_state_to_propeller,
    odometry_to_truth,
    propeller_to_joint_state,
    stamp_ns,
    truth_to_blade_state,
    truth_to_odometry,
    twist_to_dvl,
)

__all__ = [
    'BODY_FRAME', 'DEFAULT_SIGMAS', 'DVL_FRAME', 'FIN_JOINTS', 'FRAMES', 'IMU', 'JOINT_STATE',
    'ODOMETRY', 'PROPELLER_JOINT', 'TWIST_COV_STAMPED', 'TYPESTORE', 'WORLD_FRAME',
    'AdapterError', 'Sigmas', 'ahrs_to_imu', 'dvl_to_twist', 'fin_command_to_joint_state',
    'fin_current_to_joint_state', 'imu_to_ahrs', 'joint_state_to_fin_angles',
    'joint_state_to_fin_command', 'joint_state_to_fin_current', 'joint_state_to_propeller',
    'odometry_to_truth', 'propeller_to_joint_state', 'stamp_ns', 'truth_to_blade_state',
    'truth_to_odometry', 'twist_to_dvl',
]
