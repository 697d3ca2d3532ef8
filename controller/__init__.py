"""The analytic VKC whole-body controller: pure numpy, scipy, pinocchio and osqp, usable on a real robot.

Wang, Smith, Karayiannidis, Ögren, "Whole body control of a dual-arm mobile robot using a virtual kinematic
chain", Int. J. Humanoid Robotics, 2016.
"""

from controller.config import ControllerConfig
from controller.errors import ConfigError, InputError, JointMismatchError, ModelError, TaskError, VKCError
from controller.kinematics import KinematicsState, RobotDescription, RobotKinematics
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
    "RobotDescription",
    "RobotKinematics",
    "TaskError",
    "VKCController",
    "VKCError",
    "VelocityTask",
]


def __getattr__(name: str):
    if name == "JOINT_NAMES":  # the default robot's (PR2's) joint names, read from its MJCF on first access
        from controller import kinematics

        return kinematics.JOINT_NAMES
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
