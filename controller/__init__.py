"""The analytic VKC whole-body controller: pure numpy, scipy, pinocchio and osqp, usable on a real robot.

Wang, Smith, Karayiannidis, Ögren, "Whole body control of a dual-arm mobile robot using a virtual kinematic
chain", Int. J. Humanoid Robotics, 2016.

The names below are imported on first use (PEP 562), so that ``import controller`` is cheap and
``python -m controller.native`` (which backend runs, and why) runs its module exactly once.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: public name → the module that defines it
_EXPORTS = {
    "Admittance": "controller.admittance",
    "AdmittanceParams": "controller.admittance",
    "ConfigError": "controller.errors",
    "InputError": "controller.errors",
    "JointMismatchError": "controller.errors",
    "ModelError": "controller.errors",
    "TaskError": "controller.errors",
    "VKCError": "controller.errors",
    "ControllerConfig": "controller.config",
    "KinematicsState": "controller.kinematics",
    "RobotDescription": "controller.kinematics",
    "RobotKinematics": "controller.kinematics",
    "JOINT_NAMES": "controller.kinematics",  # the default robot's (PR2's) joint names, read from its MJCF
    "MasterSlaveController": "controller.master_slave",
    "AdmittanceTask": "controller.tasks",
    "PoseTask": "controller.tasks",
    "RelativePose": "controller.tasks",
    "VelocityTask": "controller.tasks",
    "ControlCommand": "controller.command",
    "VKCController": "controller.vkc_controller",
}

__all__ = [
    "JOINT_NAMES",
    "Admittance",
    "AdmittanceParams",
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


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from controller.admittance import Admittance, AdmittanceParams
    from controller.command import ControlCommand
    from controller.config import ControllerConfig
    from controller.errors import ConfigError, InputError, JointMismatchError, ModelError, TaskError, VKCError
    from controller.kinematics import JOINT_NAMES, KinematicsState, RobotDescription, RobotKinematics
    from controller.master_slave import MasterSlaveController
    from controller.tasks import AdmittanceTask, PoseTask, RelativePose, VelocityTask
    from controller.vkc_controller import VKCController


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    if name != "JOINT_NAMES":  # JOINT_NAMES is itself computed on first access in controller.kinematics
        globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
