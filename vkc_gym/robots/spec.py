"""The task numbers that go with one robot's MJCF: :class:`RobotSpec` and the table it carries, :class:`TableSpec`.

What the robot *is* (kinematics, inertia, limits, frames, the base's drive, the nominal arm posture) the MJCF says,
and :class:`controller.kinematics.RobotDescription` reads it; a :class:`RobotSpec` adds only what an environment
needs beyond that: the names of the wrist sensors, the table and how the hands grip it, the admittance filter and
the controller settings each environment starts from. Every value has its unit in the field's description and is
checked on construction; a bad one raises :class:`~controller.errors.ConfigError` naming it.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.config import ControllerConfig
from controller.errors import ConfigError, ModelError
from controller.kinematics import RobotDescription, RobotKinematics
from controller.manipulability import yoshikawa

#: The environments a :class:`RobotSpec` gives controller settings for (:meth:`RobotSpec.controller_config`).
TASKS = ("table_carry", "lissajous", "velocity_wave")


def _positive(owner: str, name: str, value, n: int | None = None) -> None:
    values = (value,) if n is None else tuple(value)
    ok = (n is None or len(values) == n) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0 for v in values
    )
    if not ok:
        what = "a positive finite number" if n is None else f"{n} positive finite numbers"
        raise ConfigError(f"{owner}.{name} must be {what}, got {value!r}")


@dataclass(frozen=True)
class TableSpec:
    """A table with two vertical robot-side handles, like ``assets/table_carry.xml``'s.

    Attributes:
        length: top along the robot's x (from the robot's handles to the person's) [m].
        width: top along the robot's y [m].
        top_thickness: [m].
        top_mass: [kg].
        leg_length: each of the four legs [m].
        leg_mass: each leg [kg].
        handle_separation: distance between the two robot-side handles [m]: the distance between the robot's
            tool frames in the home posture, so that the hands close on the handles without moving.
    """

    length: float
    width: float
    top_thickness: float
    top_mass: float
    leg_length: float
    leg_mass: float
    handle_separation: float

    def __post_init__(self):
        for name in ("length", "width", "top_thickness", "top_mass", "leg_length", "leg_mass", "handle_separation"):
            _positive("TableSpec", name, getattr(self, name))
        if self.handle_separation >= self.width:
            raise ConfigError(
                f"TableSpec.handle_separation {self.handle_separation!r} m must be less than the width {self.width!r} m"
            )

    @property
    def mass(self) -> float:
        """Top and four legs [kg]."""
        return self.top_mass + 4 * self.leg_mass


@dataclass(frozen=True)
class RobotSpec:
    """One robot's environment data, beside its MJCF.

    Attributes:
        name: the robot's name, as ``gym.make(..., robot=name)`` would take it.
        model_path: the robot's MJCF (the file MuJoCo simulates and Pinocchio loads).
        ft_sites: the left and right wrist force/torque sensor sites.
        ft_sensors: ``((force, torque), (force, torque))`` sensor names of the left and right wrists.
        table: the table this robot carries (:class:`TableSpec`).
        grasp_offset_tool: where a handle's grip axis passes through, in each tool frame [m] (3,); the axis is
            the tool frame's z axis.
        admittance_mass: ``M`` of the mass-damper admittance ``M V̇ + D V = h^v`` [kg ×3, kg·m² ×3]
            (``ControllerConfig.admittance_mass`` in TableCarry, :mod:`controller.admittance`).
        admittance_damping: ``D`` of the admittance (19) [N·s/m ×3, N·m·s/rad ×3].
        table_carry_posture_gain: ``ControllerConfig.vkc_posture_gain`` in TableCarry [1/s].
        lissajous_posture_gain: ``ControllerConfig.vkc_posture_gain`` in LissajousTrace [1/s].
        scene_path: the environments' scene MJCF: it includes ``model_path`` and adds the table, the person, the
            grasp welds ``grasp_left`` / ``grasp_right`` and the contact pairs (as ``assets/table_carry.xml`` does
            for the PR2); None: the robot has no scene yet (``gym.make(..., robot=name)`` refuses it).
    """

    name: str
    model_path: Path
    ft_sites: tuple[str, str]
    ft_sensors: tuple[tuple[str, str], tuple[str, str]]
    table: TableSpec
    grasp_offset_tool: tuple[float, float, float]
    admittance_mass: tuple[float, ...]
    admittance_damping: tuple[float, ...]
    table_carry_posture_gain: float
    lissajous_posture_gain: float
    scene_path: Path | None = None

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name):
            raise ConfigError(f"RobotSpec.name must be a non-empty string, got {self.name!r}")
        if not Path(self.model_path).is_file():
            raise ConfigError(f"RobotSpec.model_path {self.model_path} is not a file")
        if len(self.ft_sites) != 2 or len(self.ft_sensors) != 2 or any(len(p) != 2 for p in self.ft_sensors):
            raise ConfigError(
                f"RobotSpec needs two F/T sites and two (force, torque) sensor pairs, got {self.ft_sites!r} "
                f"and {self.ft_sensors!r}"
            )
        if not isinstance(self.table, TableSpec):
            raise ConfigError(f"RobotSpec.table must be a TableSpec, got {type(self.table).__name__}")
        offset = np.asarray(self.grasp_offset_tool, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ConfigError(f"RobotSpec.grasp_offset_tool must be 3 finite numbers, got {self.grasp_offset_tool!r}")
        _positive("RobotSpec", "admittance_damping", self.admittance_damping, 6)
        mass = tuple(self.admittance_mass)
        if len(mass) != 6 or not all(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0 for v in mass):
            raise ConfigError(f"RobotSpec.admittance_mass must be 6 non-negative numbers, got {self.admittance_mass!r}")
        _positive("RobotSpec", "table_carry_posture_gain", self.table_carry_posture_gain)
        _positive("RobotSpec", "lissajous_posture_gain", self.lissajous_posture_gain)
        if self.scene_path is not None and not Path(self.scene_path).is_file():
            raise ConfigError(f"RobotSpec.scene_path {self.scene_path} is not a file")

    # ------------------------------------------------------------------ read from the MJCF
    @functools.cached_property
    def description(self) -> RobotDescription:
        """The MJCF's robot description: joints, base type, frames, home posture."""
        path = Path(self.model_path)
        try:
            root = ET.parse(path).getroot()
        except (ET.ParseError, OSError) as exc:
            raise ModelError(f"robot model file {path} is not readable MJCF: {exc}") from exc
        return RobotDescription.from_mjcf(root, path)

    @property
    def tool_sites(self) -> tuple[str, str]:
        """The left and right tool frames (sites of the MJCF), from its robot description."""
        return self.description.left_tool_frame, self.description.right_tool_frame

    def kinematics(self) -> RobotKinematics:
        """A new :class:`~controller.kinematics.RobotKinematics` of this robot's MJCF."""
        return RobotKinematics.from_mjcf(self.model_path)

    @functools.cached_property
    def home_manipulability(self) -> float:
        """Yoshikawa's measure ``det(J Jᵀ)^½`` of the torso-relative arm Jacobians at home, the mean of both arms
        (the environments' normalisation of manipulability)."""
        kin = self.kinematics()
        s = kin.compute(kin.home)
        return 0.5 * (abs(yoshikawa(s.J_te1)) + abs(yoshikawa(s.J_te2)))

    # ------------------------------------------------------------------ per environment
    def controller_config(self, task: str) -> ControllerConfig:
        """The :class:`~controller.config.ControllerConfig` the environment ``task`` (one of :data:`TASKS`) starts
        from for this robot."""
        if task == "table_carry":
            return ControllerConfig(
                vkc_posture_gain=self.table_carry_posture_gain,
                admittance_damping=self.admittance_damping,
                admittance_mass=self.admittance_mass,
            )
        if task == "lissajous":
            return ControllerConfig(vkc_posture_gain=self.lissajous_posture_gain)
        if task == "velocity_wave":
            return ControllerConfig()
        raise ConfigError(f"unknown task {task!r}; tasks: {', '.join(TASKS)}")
