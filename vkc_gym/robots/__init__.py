"""Robot data beside each robot's MJCF: what the environments need that the MJCF does not say.

The MJCF (``vkc_gym/assets/<robot>.xml``) is a robot's single source: kinematics, inertia, limits, frames, the base's
drive and the nominal arm posture (its ``<custom>`` robot description, read by
:class:`controller.kinematics.RobotDescription`). A module here adds only the task numbers that go with it
(:class:`RobotSpec`): the wrist sensors' names, the table and its grasp, the admittance and the controller settings.

Robots: ``"tiago_dual"`` (:mod:`vkc_gym.robots.tiago_dual`). The PR2's numbers are still in ``vkc_gym.scene``,
``vkc_gym.envs`` and ``assets/table_carry.xml``.
"""

from __future__ import annotations

from controller.errors import ConfigError
from vkc_gym.robots import tiago_dual
from vkc_gym.robots.spec import TASKS, RobotSpec, TableSpec

__all__ = ["ROBOTS", "TASKS", "RobotSpec", "TableSpec", "robot_spec"]

#: Every robot with a :class:`RobotSpec`, by name.
ROBOTS: dict[str, RobotSpec] = {tiago_dual.SPEC.name: tiago_dual.SPEC}


def robot_spec(name: str) -> RobotSpec:
    """The :class:`RobotSpec` of the robot ``name``; an unknown name raises :class:`ConfigError` listing the known."""
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown robot {name!r}; robots: {', '.join(sorted(ROBOTS))}") from None
