"""Shared fixtures: one Pinocchio model of the PR2 and a random generator per test."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from controller import ControllerConfig, VKCController
from controller.kinematics import RobotKinematics, default_model_path


@pytest.fixture(scope="session")
def kin() -> RobotKinematics:
    return RobotKinematics.from_mjcf()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def ctrl(kin) -> VKCController:
    """A VKC controller with the default configuration, reset at the home configuration."""
    c = VKCController(kin, ControllerConfig())
    c.reset(kin.home)
    return c


def six_joint_arm_text() -> str:
    """The PR2 MJCF with both wrist roll joints removed (their bodies welded on): a second robot, 6-joint arms, that
    the controller must load from its description alone."""
    text = default_model_path().read_text()
    for side in "lr":
        text = text.replace(
            f'<joint name="{side}_wrist_roll_joint" class="arm_joint" axis="1 0 0" limited="false"/>', ""
        )
        text = "\n".join(line for line in text.splitlines() if f'joint="{side}_wrist_roll_joint"' not in line)
        text = text.replace(f" {side}_wrist_roll_joint", "")
    home = "0.699 0.343 2.132 -1.874 -2.503 -1.392 1.159 -0.699 0.343 -2.132 -1.874 2.503 -1.392 -1.159"
    assert home in text
    return text.replace(home, "0.699 0.343 2.132 -1.874 -2.503 -1.392 -0.699 0.343 -2.132 -1.874 2.503 -1.392")


@pytest.fixture(scope="session")
def kin6(tmp_path_factory) -> RobotKinematics:
    path = tmp_path_factory.mktemp("robot6") / "pr2_six_joint_arms.xml"
    path.write_text(six_joint_arm_text())
    return RobotKinematics.from_mjcf(path)


@pytest.fixture(scope="session")
def kin_differential(tmp_path_factory) -> RobotKinematics:
    """The PR2 described as having a differential-drive base (no sideways motion)."""
    text = default_model_path().read_text()
    old = '<text name="vkc_base_type" data="holonomic"/>'
    assert old in text
    path = tmp_path_factory.mktemp("robot_dd") / "pr2_differential.xml"
    wheels = (
        '<text name="vkc_base_type" data="differential"/>'
        '<numeric name="vkc_base_wheel_radius" data="0.1"/>'
        '<numeric name="vkc_base_wheel_separation" data="0.5"/>'
        '<numeric name="vkc_base_wheel_velocity_limit" data="5.0"/>'
    )
    path.write_text(text.replace(old, wheels))
    return RobotKinematics.from_mjcf(path)
