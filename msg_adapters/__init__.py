"""ROS message <-> plain typed sample (SI units, SNAME body frame FRD / NED).

See :mod:`msg_adapters.convert` for every topic's fields, frames and units, and
:mod:`msg_adapters.validate` for the validating, counting adapters of the live node.
"""
from __future__ import annotations

from msg_adapters.convert import (
    BODY_FRAME,
    DEFAULT_SIGMAS,
    DVL_FRAME,
    FIN_JOINTS,
    FLOAT64_ARRAY,
    FRAMES,
    IMU,
    JOINT_STATE,
    ODOMETRY,
    PROPELLER_JOINT,
    TWIST_COV_STAMPED,
    TWIST_STAMPED,
    TYPESTORE,
    WORLD_FRAME,
    AdapterError,
    LengthError,
    MissingJointError,
    NoOrientationError,
    Sigmas,
    UnknownJointError,
    ahrs_to_imu,
    array_to_fin_command,
    array_to_fin_current,
    array_to_propeller,
    dvl_to_twist,
    fin_command_to_joint_state,
    fin_current_to_joint_state,
    fin_permutation,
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
from msg_adapters.validate import (
    DROP_REASONS,
    INPUT_TYPES,
    AdapterCounters,
    AdapterOptions,
    InputAdapter,
    TimeBase,
)

__all__ = [
    'BODY_FRAME', 'DEFAULT_SIGMAS', 'DROP_REASONS', 'DVL_FRAME', 'FIN_JOINTS', 'FLOAT64_ARRAY',
    'FRAMES', 'IMU', 'INPUT_TYPES', 'JOINT_STATE', 'ODOMETRY', 'PROPELLER_JOINT',
    'TWIST_COV_STAMPED', 'TWIST_STAMPED', 'TYPESTORE', 'WORLD_FRAME',
    'AdapterCounters', 'AdapterError', 'AdapterOptions', 'InputAdapter', 'LengthError',
    'MissingJointError', 'NoOrientationError', 'Sigmas', 'TimeBase', 'UnknownJointError',
    'ahrs_to_imu', 'array_to_fin_command', 'array_to_fin_current', 'array_to_propeller',
    'dvl_to_twist', 'fin_command_to_joint_state', 'fin_current_to_joint_state',
    'fin_permutation', 'imu_to_ahrs', 'joint_state_to_fin_angles',
    'joint_state_to_fin_command', 'joint_state_to_fin_current', 'joint_state_to_propeller',
    'odometry_to_truth', 'propeller_to_joint_state', 'stamp_ns', 'truth_to_blade_state',
    'truth_to_odometry', 'twist_to_dvl',
]
