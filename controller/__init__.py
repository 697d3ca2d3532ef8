"""The analytic VKC whole-body controller: pure numpy, scipy, pinocchio and osqp, usable on a real robot.

Wang, Smith, Karayiannidis, Ögren, "Whole body control of a dual-arm mobile robot using a virtual kinematic
chain", Int. J. Humanoid Robotics, 2016.
"""

from controller.config import ControllerConfig
from controller.errors import ConfigError, InputError, JointMismatchError, ModelError, TaskError, VKCError
from controller.kinematics import JOINT_NAMES, KinematicsState, RobotKinematics
from controller.master_slave import MasterSlaveController
from controller.tasks import AdmittanceTask, PoseTask, RelativePose, VelocityTask
from controller.vkc_controller import ControlCommand, VKCController

__all__ = [
    "JOINT_NAMES",
    "AdmittanceTask",
    "ConfigError",
    "ControlCommand",
    "ControllerConfig",
    "InputError",
    "JointMismatchError",
    "KinematicsState",
    "MasterSlaveController",
    "ModelError",
    "PoseTask",
    "RelativePose",
    "RobotKinematics",
    "TaskError",
    "VKCController",
    "VKCError",
    "VelocityTask",
]
