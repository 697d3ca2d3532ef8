"""Shared fixtures: one Pinocchio model of the PR2 and a random generator per test."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from controller import ControllerConfig, VKCController
from controller.kinematics import RobotKinematics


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
