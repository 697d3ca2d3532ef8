"""The environments with ``robot="tiago_dual"``: TIAGo++'s MJCF, scene and RobotSpec through the same envs, the
checkers, a same-seed determinism check, the differential drive's zero lateral command, and the scene file."""

from __future__ import annotations

import importlib.util
import math
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import vkc_gym  # noqa: F401  (registers the envs)
from controller.errors import InputError
from vkc_gym.person import PATH_FAMILIES
from vkc_gym.robots import tiago_dual

TIAGO_ENV_IDS = ("vkc_gym/TableCarry-v0", "vkc_gym/LissajousTrace-v0", "vkc_gym/VelocityWave-v0")
SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "build_tiago_dual_table_carry.py"


@pytest.mark.parametrize("env_id", TIAGO_ENV_IDS)
def test_gymnasium_and_sb3_checkers_pass_for_tiago(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, robot="tiago_dual").unwrapped
    check_env(env)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB3 warns about anything it dislikes: treat that as a failure
        sb3_check_env(env, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", TIAGO_ENV_IDS)
def test_same_seed_same_rollout_for_tiago(env_id):
    def rollout():
        env = gym.make(env_id, robot="tiago_dual")
        env.action_space.seed(5)
        obs, _ = env.reset(seed=11)
        out = [obs]
        for _ in range(4):
            obs, rew, term, trunc, info = env.step(env.action_space.sample())
            out += [obs, np.array([rew, term, trunc]), info["p_wv"], info["base_pose"]]
        env.close()
        return out

    a, b = rollout(), rollout()
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_tiago_env_uses_its_model_scene_and_numbers():
    env = gym.make("vkc_gym/LissajousTrace-v0", robot="tiago_dual").unwrapped
    assert env.kin.base_type == "differential"
    assert env.kin.path == tiago_dual.MODEL_PATH
    assert Path(env.fullpath) == tiago_dual.SCENE_PATH
    assert env.reward_scales.home_manipulability == tiago_dual.SPEC.home_manipulability
    assert env.base_config.vkc_posture_gain == tiago_dual.SPEC.lissajous_posture_gain
    names = {env.model.site(i).name for i in env.scene.tool_sites}
    assert names == set(tiago_dual.SPEC.tool_sites)
    env.close()


def test_differential_base_never_commands_a_lateral_velocity():
    # one controller tick per step, so the yaw read before a step is the one its command is for
    env = gym.make("vkc_gym/LissajousTrace-v0", robot="tiago_dual", frame_skip=5).unwrapped
    env.reset(seed=0, options={"offset_angle_rad": 0.5 * math.pi})  # start beside the curve: v must move sideways
    lateral, speed = [], []
    for _ in range(40):
        yaw = float(env.data.qpos[env._qpos_idx[2]])
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        xdot, ydot = env._cmd.qdot[:2]
        lateral.append(-math.sin(yaw) * xdot + math.cos(yaw) * ydot)
        speed.append(math.hypot(xdot, ydot))
    assert max(speed) > 1e-3  # the base does move
    assert np.max(np.abs(lateral)) < 1e-9
    env.close()


def test_unknown_robot_is_refused_by_name():
    with pytest.raises(InputError, match=r"'atlas'.*pr2, tiago_dual"):
        gym.make("vkc_gym/VelocityWave-v0", robot="atlas")


def test_scene_file_is_the_build_script_output_and_pairs_every_robot_geom():
    spec = importlib.util.spec_from_file_location("build_tiago_dual_table_carry", SCRIPT)
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    assert tiago_dual.SCENE_PATH.read_text() == build.build(), "rerun scripts/build_tiago_dual_table_carry.py"
    m = mujoco.MjModel.from_xml_path(str(tiago_dual.SCENE_PATH))
    pairs = {frozenset((m.geom(int(a)).name, m.geom(int(b)).name)) for a, b in zip(m.pair_geom1, m.pair_geom2)}
    robot = mujoco.MjModel.from_xml_path(str(tiago_dual.MODEL_PATH))
    for table_geom in build.TABLE_GEOMS:
        for g in ["floor", *(robot.geom(i).name for i in range(robot.ngeom))]:
            assert frozenset((table_geom, g)) in pairs


def test_tiago_reset_holds_the_table_without_contacts():
    env = gym.make("vkc_gym/VelocityWave-v0", robot="tiago_dual").unwrapped
    _, info = env.reset(seed=0)
    assert env.data.ncon == 0
    assert info["grasp_drift_m"] < 1e-3 and info["table_tilt_rad"] < 0.05
    env.close()


def test_tiago_table_carry_takes_the_robots_numbers():
    env = gym.make("vkc_gym/TableCarry-v0", robot="tiago_dual").unwrapped
    assert env.base_config == tiago_dual.SPEC.controller_config("table_carry")
    assert np.array_equal(env.admittance_mass, tiago_dual.SPEC.admittance_mass)
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("family", PATH_FAMILIES)
def test_tiago_table_carry_completes_60_s_on_every_family_at_0_8_m_s(family):
    # as the PR2's test (tests/test_envs.py): the default conditions, seed 1, zero action
    env = gym.make("vkc_gym/TableCarry-v0", robot="tiago_dual", family=family, speed=0.8, randomize_conditions=False)
    env.reset(seed=1)
    forces, lateral = [], []
    while True:
        _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        forces.append(info["interaction_force"])
        lateral.append(abs(info["base_velocity"][1]))
        assert not term, f"{family}: {info['termination_reason']} at {info['time_s']:.2f} s"
        if trunc:
            break
    assert info["time_s"] == pytest.approx(60.0)
    assert info["grasp_drift_m"] < 0.01
    assert np.mean(forces) < 80.0
    assert max(lateral) < 0.01  # the simulated base's sideways velocity (servo lag only: none is commanded)
