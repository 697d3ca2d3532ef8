"""The analytic VKC whole-body controller: pure numpy, scipy, pinocchio and osqp, usable on a real robot.

Wang, Smith, Karayiannidis, Ögren, "Whole body control of a dual-arm mobile robot using a virtual kinematic
chain", Int. J. Humanoid Robotics, 2016.
"""

from controller.errors import ConfigError, InputError, JointMismatchError, ModelError, TaskError, VKCError
from controller.kinematics import JOINT_NAMES, KinematicsState, RobotKinematics

__all__ = [
    "JOINT_NAMES",
    "ConfigError",
    "InputError",
    "JointMismatchError",
    "KinematicsState",
    "ModelError",
    "RobotKinematics",
    "TaskError",
    "VKCError",
]
