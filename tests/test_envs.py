"""vkc_gym.envs: registration, determinism, the zero action is the analytic controller, bad input, rendering,
pickling, and the behaviour the paper reports (slow: 60 s table carrying per path family, Lissajous convergence)."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import vkc_gym
from controller.errors import InputError
from vkc_gym.person import PATH_FAMILIES

ENV_IDS = vkc_gym.ENV_IDS


def _zeros(env):
    return np.zeros(env.action_space.shape, dtype=np.float32)


def _rollout(env, n, seed, action=None, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    observations, rewards = [obs], []
    for _ in range(n):
        obs, r, term, _trunc, info = env.step(_zeros(env) if action is None else action)
        observations.append(obs)
        rewards.append(r)
        assert not term, info["termination_reason"]
    return np.array(observations), np.array(rewards), info


def test_registration_and_episode_limits():
    steps = {env_id: gym.spec(env_id).max_episode_steps for env_id in ENV_IDS}
    assert steps == {
        "vkc_gym/TableCarry-v0": 1200,
        "vkc_gym/TableCarryJ-v0": 1200,
        "vkc_gym/LissajousTrace-v0": 2400,
        "vkc_gym/VelocityWave-v0": 1200,
    }
    vkc_gym.register_envs()  # idempotent
    env = gym.make("vkc_gym/TableCarry-v0")
    u = env.unwrapped
    assert u.dt == pytest.approx(0.05) and u.control_dt == pytest.approx(0.005) and u.physics_dt == 0.001
    assert steps["vkc_gym/TableCarry-v0"] * u.dt == pytest.approx(60.0)
    env.close()


def test_timing_is_configurable():
    env = gym.make("vkc_gym/VelocityWave-v0", physics_steps_per_control=4, control_ticks_per_action=5).unwrapped
    assert env.control_dt == pytest.approx(0.004) and env.dt == pytest.approx(0.02)
    env.reset(seed=0)
    _, _, _, _, info = env.step(_zeros(env))
    assert info["time_s"] == pytest.approx(0.02)
    with pytest.raises(InputError, match="control_ticks_per_action"):
        gym.make("vkc_gym/VelocityWave-v0", control_ticks_per_action=0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observation_structure_covers_the_observation(env_id):
    env = gym.make(env_id).unwrapped
    obs, info = env.reset(seed=0)
    st = env.observation_structure
    assert list(st) == [
        "tracking_error",
        "relative_pose_error",
        "wrench_v",
        "manipulability",
        "base_velocity",
        "arm_joint_positions",
        "weight_multipliers",
        "reference_phase",
        *env.observation.extra_names,  # the task's own (TableCarry: what a variable admittance needs)
    ]
    covered = np.zeros(obs.shape[0], dtype=int)
    for sl in st.values():
        covered[sl] += 1
    assert np.all(covered == 1)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert st["weight_multipliers"].stop - st["weight_multipliers"].start == env.action_space.shape[0]
    np.testing.assert_array_less(np.abs(obs[st["arm_joint_positions"]]), 1.0 + 1e-6)
    for key in (
        "translation_error",
        "orientation_error",
        "relative_translation_error",
        "relative_orientation_error",
        "manipulability_left",
        "manipulability_right",
        "dual_arm_manipulability",
        "interaction_force",
        "qp1_status",
        "qp2_status",
        "controller_ok",
        "time_s",
        "table_tilt_rad",
        "grasp_drift_m",
        "base_velocity",
        "p_wv",
    ):
        assert key in info, key
    _, _, _, _, step_info = env.step(_zeros(env))
    assert set(step_info) == set(info), set(step_info) ^ set(info)  # reset and step report the same keys


def test_same_seed_same_rollout_over_200_steps():
    env = gym.make("vkc_gym/TableCarry-v0", family="s_curve", speed=0.8)
    o1, r1, i1 = _rollout(env, 200, seed=7)
    controller = env.unwrapped.controller
    o2, r2, _i2 = _rollout(env, 200, seed=7)
    assert env.unwrapped.controller is controller  # one controller: its reset restores the solvers' initial state
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert i1["path_family"] == "s_curve" and i1["time_s"] == pytest.approx(10.0)
    # the person really walked, and the robot followed
    assert np.linalg.norm(i1["p_person"][:2] - env.unwrapped.path.xy[0]) > 4.0
    env.close()


@pytest.mark.parametrize("env_id", ["vkc_gym/LissajousTrace-v0", "vkc_gym/VelocityWave-v0"])
def test_same_seed_same_rollout_other_envs(env_id):
    env = gym.make(env_id)
    o1, r1, _ = _rollout(env, 40, seed=3)
    o2, r2, _ = _rollout(env, 40, seed=3)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)


def test_different_seeds_draw_different_person_paths():
    env = gym.make("vkc_gym/TableCarry-v0").unwrapped
    specs, ends = set(), []
    for seed in range(8):
        env.reset(seed=seed)
        specs.add(env.path.spec)
        ends.append(env.path.xy[-1])
    assert len(specs) == 8
    assert len({spec.family for spec in specs}) >= 3
    assert np.ptp(np.array(ends), axis=0).max() > 1.0
    env.reset(seed=0, options={"family": "turn", "speed": 0.5})
    assert env.path.spec.family == "turn" and env.path.spec.speed == 0.5


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_zero_action_equals_analytic_mode_step_for_step(env_id):
    n = 40
    residual = gym.make(env_id)
    analytic = gym.make(env_id, analytic=True)
    o1, r1, _ = _rollout(residual, n, seed=11)
    # the analytic env ignores its actions: give it a large one to prove it
    o2, r2, _ = _rollout(analytic, n, seed=11, action=np.ones(analytic.action_space.shape, dtype=np.float32))
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    # and the reset option does the same
    o3, _r3, _ = _rollout(
        residual, n, seed=11, action=-np.ones(residual.action_space.shape, dtype=np.float32), options={"analytic": True}
    )
    np.testing.assert_array_equal(o1, o3)


def test_a_nonzero_action_changes_the_controller_weights():
    from vkc_gym.envs.table_carry import TableCarryEnv

    # the class's six groups with absolute actions (the registered env: two groups, a rate-limited action)
    groups = TableCarryEnv.weight_groups
    env = gym.make(
        "vkc_gym/TableCarry-v0", family="straight", speed=0.8, weight_groups=groups, action_rate_limit=None
    ).unwrapped
    env.reset(seed=0)
    a = np.array([1.0, 0.0, 0.0, -1.0, 0.5, -0.5], dtype=np.float32)
    _, _, _, _, info = env.step(a)
    base = env.base_config
    c = env.controller.config
    assert c.manipulability_gain == pytest.approx(base.manipulability_gain / 10)
    np.testing.assert_allclose(c.admittance_damping, np.array(base.admittance_damping) * 3**0.5)
    np.testing.assert_allclose(info["weight_multipliers"], [10, 1, 1, 0.1, 3**0.5, 0.5], rtol=1e-6)
    assert info["admittance_mass_multiplier"] == pytest.approx(0.5)  # the virtual mass: 4**-0.5
    obs = env._obs
    np.testing.assert_allclose(obs[env.observation_structure["weight_multipliers"]], a)


def test_out_of_range_action_is_clipped_as_documented():
    env = gym.make("vkc_gym/LissajousTrace-v0")
    big = np.array([5.0, -7.0, 0.3, 2.0, -1.5], dtype=np.float32)
    o1, _r1, i1 = _rollout(env, 3, seed=2, action=big)
    o2, _r2, i2 = _rollout(env, 3, seed=2, action=np.clip(big, -1, 1))
    np.testing.assert_array_equal(o1, o2)
    assert i1["action_clipped"] and not i2["action_clipped"]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_naming_it(bad):
    env = gym.make("vkc_gym/VelocityWave-v0").unwrapped
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    a[2] = bad
    with pytest.raises(InputError, match=r"action\[2\] \(qp2_slack\) is not finite"):
        env.step(a)


def test_wrong_shape_action_raises():
    env = gym.make("vkc_gym/VelocityWave-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"shape \(4,\).*got \(5,\)"):
        env.step(np.zeros(5))


def test_unknown_options_name_themselves_and_the_valid_choices():
    env = gym.make("vkc_gym/TableCarry-v0").unwrapped
    with pytest.raises(InputError, match=r"'speeed'.*valid options: analytic, family, speed"):
        env.reset(seed=0, options={"speeed": 0.5})
    with pytest.raises(InputError, match=r"'moonwalk'.*straight, turn, s_curve, sidestep, stop_and_go"):
        env.reset(seed=0, options={"family": "moonwalk"})
    with pytest.raises(InputError, match=r"'moonwalk'.*straight"):
        gym.make("vkc_gym/TableCarry-v0", family="moonwalk")
    with pytest.raises(InputError, match=r"controller 'mpc'.*vkc, master_slave"):
        gym.make("vkc_gym/VelocityWave-v0", controller="mpc")
    with pytest.raises(InputError, match=r"amplitude 4.*1, 2, 3"):
        gym.make("vkc_gym/VelocityWave-v0", amplitude=4)
    with pytest.raises(InputError, match=r"render_mode 'video'.*rgb_array, depth_array, human"):
        gym.make("vkc_gym/VelocityWave-v0", render_mode="video")
    env2 = gym.make("vkc_gym/VelocityWave-v0").unwrapped
    with pytest.raises(InputError, match=r"amplitude 0.*1, 2, 3"):
        env2.reset(seed=0, options={"amplitude": 0})


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unknown_constructor_argument_names_itself_and_the_valid_ones(env_id):
    with pytest.raises(InputError, match=r"unknown argument 'colour'.*valid arguments: .*analytic"):
        gym.make(env_id, colour="red")


def test_render_returns_an_image_of_the_configured_size():
    env = gym.make("vkc_gym/TableCarry-v0", render_mode="rgb_array", width=96, height=72)
    env.reset(seed=0)
    env.step(_zeros(env))
    img = env.render()
    assert img.shape == (72, 96, 3) and img.dtype == np.uint8 and img.std() > 5
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_round_trip_gives_the_same_episode(env_id):
    env = gym.make(env_id, control_ticks_per_action=2)
    clone = pickle.loads(pickle.dumps(env))
    o1, r1, _ = _rollout(env, 5, seed=4)
    o2, r2, _ = _rollout(clone, 5, seed=4)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)


def _same(a, b) -> bool:
    """Bitwise equality of step results (arrays with NaN in the same places, nested info dicts)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, float) and a != a:
        return b != b
    return type(a) is type(b) and a == b


#: per id, arguments that make the copied steps exercise more: VelocityWave hands over to master-slave at 0.9 s,
#: between the copy (0.75 s) and the end of the comparison
_COPY_KWARGS = {"vkc_gym/VelocityWave-v0": {"switch_at_s": 0.9}}


@pytest.mark.parametrize("backend", ["python", "compiled"])
@pytest.mark.parametrize("robot", ["pr2", "tiago_dual"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_mid_episode_copy_steps_bitwise_like_the_original(env_id, robot, backend):
    """deepcopy and pickle of a mid-episode env (wrappers included) give envs whose next steps — same actions —
    equal the original's bit for bit (observation, reward, terminated, truncated, info), and whose next reset with
    a seed does too."""
    from controller import native

    if backend == "compiled" and not native.AVAILABLE:
        pytest.skip(native.UNAVAILABLE_REASON)
    kwargs = {**_COPY_KWARGS.get(env_id, {}), "robot": robot}
    env = gym.make(env_id, **kwargs)
    env = gym.make(env_id, controller_config=env.unwrapped.base_config.replace(backend=backend), **kwargs)
    rng = np.random.default_rng(3)
    env.reset(seed=2)
    for _ in range(15):
        env.step(rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32))
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    assert {c.unwrapped.controller.backend for c in copies} == {backend}
    for _ in range(12):
        action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        expected = env.step(action)
        for c in copies:
            assert _same(c.step(action), expected)
    if env_id == "vkc_gym/VelocityWave-v0":
        assert all(c.unwrapped.controller is not c.unwrapped._first_controller for c in copies)
    expected = env.reset(seed=5)
    for c in copies:
        assert _same(c.reset(seed=5), expected)
    env.close()


def test_reset_restores_the_scene_mid_episode():
    """A reset after a walk puts back the mocap, the welds, the table and the controller: same first steps."""
    env = gym.make("vkc_gym/TableCarry-v0", family="turn", speed=1.0)
    o1, r1, _ = _rollout(env, 10, seed=5)
    _rollout(env, 60, seed=6)  # another path, 3 s of walking
    o2, r2, _ = _rollout(env, 10, seed=5)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)


# ------------------------------------------------------------------------------------------------ behaviour (slow)
@pytest.mark.slow
@pytest.mark.parametrize("family", PATH_FAMILIES)
def test_table_carry_completes_60_s_on_every_family_at_0_8_m_s(family):
    # the default (realistic) conditions; a randomised draw can be harder than the best constant survives (seed 1
    # draws a 3-tick delay and a 1.07 m/s² base limit: sidestep reaches the force limit at 6.9 s; docs/table_carry.md)
    env = gym.make("vkc_gym/TableCarry-v0", family=family, speed=0.8, randomize_conditions=False)
    env.reset(seed=1)
    forces, tilts = [], []
    while True:
        _, _, term, trunc, info = env.step(_zeros(env))
        forces.append(info["interaction_force"])
        tilts.append(info["table_tilt_rad"])
        assert not term, f"{family}: {info['termination_reason']} at {info['time_s']:.2f} s"
        if trunc:
            break
    assert info["time_s"] == pytest.approx(60.0)
    print(f"{family}: mean force {np.mean(forces):.1f} N, mean tilt {np.degrees(np.mean(tilts)):.2f} deg")
    assert info["grasp_drift_m"] < 0.01
    assert np.mean(forces) < 80.0  # D·v = 5 N to walk at 0.8 m/s through D = 6.4 N·s/m, plus the table's inertia


@pytest.mark.slow
def test_table_carry_person_stopping_abruptly_at_1_m_s_never_freezes_the_controller():
    """Issue 11: the person walks straight at 1.0 m/s (the base's top speed) and stops dead at t = 5 s (the end of
    its path, ``path_duration_s``). The robot must walk with the person, brake with it and keep answering the
    person's arm afterwards (it rocks back and forth against the arm's compliance, decaying): no termination, at
    most 1 % of controller ticks not ok and never 5 agent steps in a row with one. (A stop_and_go walk whose stops
    take 0.3-0.6 s ends on the 300 N force limit with the controller ok on every tick: a physical outcome.)"""
    env = gym.make("vkc_gym/TableCarry-v0", family="straight", speed=1.0, path_duration_s=5.0)
    env.reset(seed=2)
    speeds, not_ok, bad_steps, ticks = [], 0, 0, 0
    for _ in range(200):  # 10 s
        _, _, term, _, info = env.step(_zeros(env))
        assert not term, f"{info['termination_reason']} at {info['time_s']:.2f} s"
        speeds.append(float(info["base_velocity"][0]))  # the path runs along the world x axis
        not_ok += info["controller_ticks_not_ok"]
        bad_steps = bad_steps + 1 if info["controller_ticks_not_ok"] else 0
        assert bad_steps < 5
        ticks += env.unwrapped.control_ticks_per_action
    assert not_ok <= 0.01 * ticks
    speeds = np.array(speeds)
    assert speeds[:100].max() >= 0.9  # it walks with the person at (nearly) 1 m/s
    after = speeds[110:]  # from 0.5 s after the stop
    assert after.min() < 0.1  # it braked with the person
    assert np.ptp(after) > 0.05 and np.abs(np.diff(after)).max() > 1e-3  # and keeps answering: not frozen
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("feedforward", [False, True])
def test_lissajous_converges_from_its_offset(feedforward):
    env = gym.make("vkc_gym/LissajousTrace-v0", feedforward=feedforward)
    _, info = env.reset(seed=0)
    assert info["translation_error"] == pytest.approx(0.8, abs=1e-6)
    errors = []
    for _ in range(600):  # 30 s
        _, _, term, _, info = env.step(_zeros(env))
        assert not term, info["termination_reason"]
        errors.append((info["time_s"], info["translation_error"], info["relative_translation_error"]))
    e = np.array(errors)
    after = e[e[:, 0] > 10.0]
    print(f"feedforward={feedforward}: mean error after 10 s {after[:, 1].mean():.4f} m")
    assert after[:, 1].mean() < (0.03 if not feedforward else 0.01)
    assert after[:, 2].mean() < 0.005


@pytest.mark.parametrize("controller", ["vkc", "master_slave"])
def test_velocity_wave_realises_the_desired_twist(controller):
    """The realised twist of v (from the simulated tool frames) follows *V_bv, and v stays on the integrated
    reference pose: the wave, the controller and the metric agree on the frame of V_bv (world twist, base axes)."""
    env = gym.make("vkc_gym/VelocityWave-v0", amplitude=3, controller=controller)
    env.reset(seed=0)
    errors, speeds = [], []
    for _ in range(60):  # 3 s
        _, _, term, _, info = env.step(_zeros(env))
        assert not term, info["termination_reason"]
        errors.append((info["velocity_error_linear"], info["velocity_error_angular"], info["translation_error"]))
        speeds.append(np.linalg.norm(info["V_bv_desired"][:3]))
    e = np.array(errors)
    assert max(speeds) > 0.1  # a real wave: 0.1 m/s and more
    assert e[:, 0].max() < 0.1 * max(speeds) and e[:, 1].max() < 0.01  # [m/s], [rad/s]
    assert e[:, 2].max() < 0.02  # [m]


def test_quaternion_orientation_error_equals_the_matrix_one(rng):
    """quat_error_vector (TableCarry's stretch rotation, the hands' relative error) and orientation_error equal the
    vector part of the quaternion of the error matrix ``R_desᵀ R`` (scalar part ≥ 0), the readable reference."""
    from controller.rotations import matrix_from_quat, quat_from_matrix
    from vkc_gym.envs.base import orientation_error, quat_error_vector

    for _ in range(50):
        Q, Q_des = (q / np.linalg.norm(q) for q in rng.normal(size=(2, 4)))
        R, R_des = matrix_from_quat(Q), matrix_from_quat(Q_des)
        expected = quat_from_matrix(R_des.T @ R)[1:]
        np.testing.assert_allclose(orientation_error(R, R_des), expected, atol=1e-12)
        np.testing.assert_allclose(quat_error_vector(Q_des.tolist(), Q.tolist()), expected, atol=1e-12)


def test_the_wrench_read_at_a_steps_end_is_the_next_first_ticks():
    """The cached end-of-step reading equals a fresh one (nothing moves between steps)."""
    env = gym.make("vkc_gym/TableCarry-v0", disable_env_checker=True)
    u = env.unwrapped
    env.reset(seed=2)
    for _ in range(3):
        env.step(_zeros(env))
        assert u._h_v is not None
        np.testing.assert_array_equal(u._h_v, u.sensing.wrench_v())


def test_the_quaternion_between_two_rotations_is_that_of_the_relative_rotation(rng):
    """_quat_between (the hands' relative orientation in info) == quat_from_matrix(R_1ᵀ R_2), scalar part ≥ 0."""
    from controller.rotations import matrix_from_quat, quat_from_matrix
    from vkc_gym.envs.base import _quat_between

    for _ in range(50):
        R1, R2 = (matrix_from_quat(q) for q in rng.normal(size=(2, 4)))
        Q = _quat_between(R1.ravel().tolist(), R2.ravel().tolist())
        assert Q[0] >= 0.0
        np.testing.assert_allclose(Q, quat_from_matrix(R1.T @ R2), atol=1e-12)


def test_the_manipulability_scale_is_the_home_postures_measure():
    """HOME_MANIPULABILITY, the fixed scale of the manipulability observation and reward, is each arm's Yoshikawa
    measure at the home posture (rounded to two digits)."""
    from controller.manipulability import yoshikawa
    from vkc_gym.envs.base import HOME_MANIPULABILITY, _kinematics

    kin = _kinematics()
    s = kin.compute(kin.home)
    for J in (s.J_te1, s.J_te2):
        assert -yoshikawa(J) == pytest.approx(HOME_MANIPULABILITY, abs=1e-3)


# ------------------------------------------------------------------------------------------------ v5 conventions
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reset_noise_scale_seeds_differ_and_one_seed_repeats(env_id):
    env = gym.make(env_id, reset_noise_scale=0.01).unwrapped
    o1, _ = env.reset(seed=1)
    o1b, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    np.testing.assert_array_equal(o1, o1b)
    assert (
        np.abs(
            o1[env.observation_structure["arm_joint_positions"]] - o2[env.observation_structure["arm_joint_positions"]]
        ).max()
        > 1e-4
    )
    # TableCarry's interaction conditions (the table's mass…) change the settled start per seed: fix them here
    fixed = {"randomize_conditions": False} if env_id.startswith("vkc_gym/TableCarry") else {}
    quiet = gym.make(env_id, reset_noise_scale=0.0, **fixed).unwrapped
    q1, _ = quiet.reset(seed=1)
    q2, _ = quiet.reset(seed=2)
    st = quiet.observation_structure["arm_joint_positions"]
    np.testing.assert_array_equal(q1[st], q2[st])  # no noise: the same start whatever the seed
    with pytest.raises(InputError, match="reset_noise_scale"):
        gym.make(env_id, reset_noise_scale=-1.0)


def test_v5_arguments_and_attributes():
    from vkc_gym.scene import TABLE_CARRY_XML

    env = gym.make(
        "vkc_gym/VelocityWave-v0", xml_file=str(TABLE_CARRY_XML), frame_skip=20, reset_noise_scale=0.0,
        render_mode="depth_array", width=48, height=40,
    ).unwrapped  # fmt: skip
    assert env.frame_skip == 20 and env.dt == pytest.approx(0.02) and env.control_ticks_per_action == 4
    assert env.model is env.scene.model and env.data is env.scene.data
    env.reset(seed=0)
    depth = env.render()
    assert depth.shape == (40, 48) and depth.dtype == np.float32 and 0 <= depth.min() < depth.max() <= 1
    env.close()
    with pytest.raises(InputError, match=r"frame_skip.*multiple of physics_steps_per_control"):
        gym.make("vkc_gym/VelocityWave-v0", frame_skip=12)
    with pytest.raises(InputError, match="unknown camera_name 'nope'"):
        gym.make("vkc_gym/VelocityWave-v0", camera_name="nope")
    with pytest.warns(DeprecationWarning, match="scene_path"):
        gym.make("vkc_gym/VelocityWave-v0", scene_path=str(TABLE_CARRY_XML))
    assert gym.make("vkc_gym/TableCarry-v0").unwrapped.width == 480


def test_default_info_has_no_wall_clock_and_timing_is_opt_in():
    env = gym.make("vkc_gym/VelocityWave-v0").unwrapped
    _, info = env.reset(seed=0)
    assert "solve_time_s" not in info
    timed = gym.make("vkc_gym/VelocityWave-v0", timing_in_info=True).unwrapped
    timed.reset(seed=0)
    _, _, _, _, info = timed.step(_zeros(timed))
    assert info["solve_time_s"] > 0


def test_the_sb3_predict_tuple_is_refused_naming_the_action():
    env = gym.make("vkc_gym/VelocityWave-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"action is a 2-tuple .*model\.predict returns \(action, state\)"):
        env.step((_zeros(env), None))
    with pytest.raises(InputError, match=r"action 'abc' is not an array of numbers"):
        env.step("abc")
    env.step(_zeros(env))  # and the env goes on


# ------------------------------------------------------------------------------------------------ TableCarry's person
def test_table_carry_takes_a_custom_path_as_samples_csv_or_person_path(tmp_path):
    from vkc_gym.person import PersonPath

    t = np.linspace(0.0, 3.0, 31)
    walk = np.column_stack([t, 0.3 * t, 0.05 * t, 0.0 * t])  # 0.3 m/s, a little to the left
    f = tmp_path / "walk.csv"
    f.write_text("t,x,y,yaw\n" + "\n".join(",".join(f"{v:.6f}" for v in row) for row in walk) + "\n")
    env = gym.make("vkc_gym/TableCarry-v0").unwrapped
    finals = []
    for path in (walk, str(f), PersonPath.from_samples(walk)):
        _, info0 = env.reset(seed=3, options={"path": path})
        assert env.path.spec.family == "custom" and info0["path_family"] == "custom"
        np.testing.assert_allclose(env.path.xy[0], info0["p_person"][:2])
        for _ in range(10):
            _, _, term, _, info = env.step(_zeros(env))
            assert not term
        finals.append(info["p_person"])
    np.testing.assert_allclose(finals[0], finals[1], atol=1e-5)
    np.testing.assert_allclose(finals[0], finals[2], atol=1e-12)
    # the person walked 0.5 s of it: 0.15 m forward of where they started (the table's yaw at reset is 0)
    assert finals[0][0] - env.path.xy[0, 0] == pytest.approx(0.3 * 0.5, abs=0.01)
    bad = walk.copy()
    bad[5, 0] = bad[4, 0]
    with pytest.raises(InputError, match="time must increase strictly"):
        env.reset(seed=3, options={"path": bad})


def test_table_carry_conditions_are_drawn_per_seed_reported_and_can_be_fixed():
    from vkc_gym.interaction import InteractionConditions

    env = gym.make("vkc_gym/TableCarry-v0").unwrapped
    _, a = env.reset(seed=5)
    _, a2 = env.reset(seed=5)
    _, b = env.reset(seed=6)
    keys = ("delay_ticks", "arm_stiffness_n_per_m", "table_mass_scale", "ft_noise_force_n", "base_accel_limit_mps2")
    assert [a[k] for k in keys] == [a2[k] for k in keys]
    assert [a[k] for k in keys] != [b[k] for k in keys]
    fixed = InteractionConditions(delay_ticks=3, table_mass_scale=2.0)
    _, c = env.reset(seed=5, options={"conditions": fixed})
    assert c["delay_ticks"] == 3 and c["table_mass_scale"] == 2.0
    assert env.scene.model.body_mass[env.scene.table_body] == pytest.approx(2.0 * env._table_mass0)
    _, _, _, _, info = env.step(_zeros(env))
    for k in ("force_oscillation_n", "base_jerk", "person_force_n", "admittance_mass_multiplier"):
        assert np.isfinite(info[k])
    with pytest.raises(InputError, match="conditions"):
        env.reset(seed=5, options={"conditions": {"delay_ticks": 1}})
    plain = gym.make("vkc_gym/TableCarry-v0", randomize_conditions=False).unwrapped
    _, d = plain.reset(seed=6)
    assert d["delay_ticks"] == InteractionConditions().delay_ticks


def test_table_carry_delay_shifts_what_the_admittance_receives():
    from vkc_gym.interaction import InteractionConditions

    def filtered(delay):
        env = gym.make("vkc_gym/TableCarry-v0", family="straight", speed=0.8).unwrapped
        c = InteractionConditions.ideal().replace(delay_ticks=delay)
        env.reset(seed=1, options={"conditions": c})
        out = []
        for _ in range(20):
            _, _, _, _, info = env.step(_zeros(env))
            out.append(info["wrench_v_filtered"][0])
        return np.array(out)

    # the person starts walking: the delayed admittance sees the pull later (its filtered force lags behind)
    assert not np.allclose(filtered(0), filtered(3))


def test_the_base_velocity_command_is_acceleration_limited():
    from vkc_gym.interaction import InteractionConditions

    env = gym.make("vkc_gym/TableCarry-v0", family="straight", speed=1.0).unwrapped
    c = InteractionConditions.ideal().replace(base_accel_limit_mps2=0.5)
    env.reset(seed=2, options={"conditions": c})
    d = env.scene.data
    prev = np.zeros(2)
    worst = 0.0
    for _ in range(40):
        env.step(_zeros(env))
        v = d.ctrl[env._base_act[:2]].copy()
        worst = max(worst, float(np.hypot(*(v - prev))))
        prev = v
    # per agent step (10 ticks of 5 ms) the command changes by at most 0.5 m/s² × 50 ms
    assert worst <= 0.5 * env.dt + 1e-9


# ----------------------------------------------------------------------------------- TableCarry's trainable residual
def test_the_registered_table_carry_is_a_rate_limited_residual_over_d_and_m():
    """Registered defaults: two groups (D, M), action a rate of 0.025 per step; ``u`` moves the applied residual
    by at most that, ``u = 0`` holds it, out-of-range ``u`` is clipped, and ``action_rate_limit=None`` gives the
    class's absolute action."""
    env = gym.make("vkc_gym/TableCarry-v0", family="straight", speed=0.5).unwrapped
    assert env.residual.groups == ("admittance_damping", "admittance_mass") and env.action_rate_limit == 0.025
    where = env.observation_structure["weight_multipliers"]
    obs, _ = env.reset(seed=3)
    assert np.array_equal(obs[where], [0.0, 0.0])
    for k in (1, 2):
        obs, *_, info = env.step(np.array([1.0, -1.0], np.float32))
        np.testing.assert_allclose(obs[where], [0.025 * k, -0.025 * k], rtol=1e-6)
    obs, *_, info = env.step(np.array([0.0, 4.0], np.float32))
    np.testing.assert_allclose(obs[where], [0.05, -0.025], rtol=1e-6)
    assert info["action_clipped"]
    np.testing.assert_allclose(info["weight_multipliers"], [3**0.05, 4**-0.025], rtol=1e-6)
    absolute = gym.make("vkc_gym/TableCarry-v0", action_rate_limit=None).unwrapped
    absolute.reset(seed=3)
    obs, *_ = absolute.step(np.array([0.5, 0.0], np.float32))
    np.testing.assert_allclose(obs[absolute.observation_structure["weight_multipliers"]], [0.5, 0.0])
    with pytest.raises(InputError, match=r"action_rate_limit must be None or a number in \(0, 2\], got -1"):
        gym.make("vkc_gym/TableCarry-v0", action_rate_limit=-1)
    with pytest.raises(InputError, match="not finite"):
        env.step(np.array([np.nan, 0.0], np.float32))


def test_table_carry_target_mode_approaches_the_wanted_residual_at_the_rate_limit():
    """``action_mode="target"``: the action is the residual wanted, reached by at most ``action_rate_limit`` per
    step; a constant action then holds a constant residual. A bad mode is refused by name."""
    env = gym.make("vkc_gym/TableCarry-v0", family="straight", speed=0.5, action_mode="target").unwrapped
    where = env.observation_structure["weight_multipliers"]
    env.reset(seed=3)
    for k in (1, 2, 3):
        obs, *_ = env.step(np.array([0.06, -0.5], np.float32))
        np.testing.assert_allclose(obs[where], [min(0.025 * k, 0.06), -0.025 * k], rtol=1e-6)
    obs, *_ = env.step(np.array([0.06, -0.5], np.float32))
    np.testing.assert_allclose(obs[where], [0.06, -0.1], rtol=1e-6)  # held at 0.06
    with pytest.raises(InputError, match="unknown action_mode 'absolute'"):
        gym.make("vkc_gym/TableCarry-v0", action_mode="absolute")
    filtered = gym.make("vkc_gym/TableCarry-v0", action_mode="target", action_filter_s=1.0).unwrapped
    filtered.reset(seed=3)
    obs, *_ = filtered.step(np.array([0.1, -0.1], np.float32))
    gain = filtered.dt / (1.0 + filtered.dt)
    np.testing.assert_allclose(obs[where], [0.1 * gain, -0.1 * gain], rtol=1e-5)
    with pytest.raises(InputError, match=r"action_filter_s must be a number ≥ 0 \[s\], got -1"):
        gym.make("vkc_gym/TableCarry-v0", action_filter_s=-1)


def test_table_carry_observes_what_a_variable_admittance_needs():
    """The filtered wrench (the admittance's input) and its rate, v's velocity, the last 4 ticks' base commands and
    the force oscillation: each slice matches its source."""
    env = gym.make("vkc_gym/TableCarry-v0", family="straight", speed=0.8).unwrapped
    st = env.observation_structure
    assert [st[k].stop - st[k].start for k in env.observation.extra_names] == [6, 6, 3, 12, 1]
    obs0, _ = env.reset(seed=4)
    assert not np.any(obs0[st["wrench_rate"]]) and not np.any(obs0[st["v_velocity"]])
    info = {}
    for _ in range(20):
        prev, p_prev = obs0, info.get("p_wv")
        obs0, *_, info = env.step(np.zeros(2, np.float32))
    scale = np.array([100.0] * 3 + [10.0] * 3)
    np.testing.assert_allclose(obs0[st["wrench_v_filtered"]], np.array(env._h_filtered) / scale, rtol=1e-5, atol=1e-6)
    rate = (obs0[st["wrench_v_filtered"]] - prev[st["wrench_v_filtered"]]) / env.dt
    np.testing.assert_allclose(obs0[st["wrench_rate"]], rate, rtol=1e-3, atol=1e-4)
    hist = obs0[st["base_command_history"]]
    np.testing.assert_allclose(hist[:3], env.scene.data.ctrl[env._base_act], rtol=1e-5, atol=1e-7)
    d = (info["p_wv"] - p_prev) / env.dt
    yaw = info["base_pose"][2]
    v_base = [np.cos(yaw) * d[0] + np.sin(yaw) * d[1], -np.sin(yaw) * d[0] + np.cos(yaw) * d[1], d[2]]
    np.testing.assert_allclose(obs0[st["v_velocity"]], v_base, rtol=1e-4, atol=1e-6)
    assert obs0[st["v_velocity"]][0] > 0.1  # following the person forwards (0.8 m/s, ramping up)
    assert obs0[st["force_oscillation"]][0] == pytest.approx(info["force_oscillation_n"] / 10.0, rel=1e-5)


@pytest.mark.slow
def test_random_actions_keep_registered_table_carry_episodes_alive():
    """Issue 14: without the rate limit random actions ended episodes after 11–20 steps (force_limit); with the
    registered parametrisation they last (here: 3 episodes of 100 steps, all alive)."""
    env = gym.make("vkc_gym/TableCarry-v0", max_episode_steps=100)
    env.action_space.seed(0)
    for seed in range(3):
        env.reset(seed=seed)
        for _ in range(100):
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            assert not terminated, info["termination_reason"]
            if truncated:
                break
        assert truncated


def test_velocity_wave_switches_to_master_slave_at_switch_at_s():
    """Fig. 3's layout (issue 12): the baseline takes over at ``switch_at_s`` from where the VKC left the robot,
    the wave restarts from zero velocity, and a reset gives the episode back to the VKC."""
    from controller import MasterSlaveController, VKCController

    env = gym.make("vkc_gym/VelocityWave-v0", switch_at_s=0.5).unwrapped
    _, info = env.reset(seed=0)
    assert info["master_slave_active"] == 0.0 and isinstance(env.controller, VKCController)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    active = []
    for _ in range(15):
        _, _, terminated, _, info = env.step(a)
        active.append(info["master_slave_active"])
        assert not terminated
    assert active[:10] == [0.0] * 10 and active[10:] == [1.0] * 5
    assert isinstance(env.controller, MasterSlaveController)
    np.testing.assert_allclose(env.desired_twist(env.switch_at_s), 0.0)  # the wave restarted at the switch
    _, info = env.reset(seed=0)
    assert info["master_slave_active"] == 0.0 and isinstance(env.controller, VKCController)
    with pytest.raises(InputError, match="switch_at_s"):
        gym.make("vkc_gym/VelocityWave-v0", switch_at_s=-1.0)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -0.5, True, "2"])
def test_table_carry_refuses_a_bad_oscillation_weight_by_value(bad):
    with pytest.raises(InputError, match=rf"oscillation_weight must be None or a finite number ≥ 0, got {bad!r}"):
        gym.make("vkc_gym/TableCarry-v0", oscillation_weight=bad)


def test_table_carry_refuses_action_settings_it_would_ignore():
    """A target without a rate limit (silently absolute actions) and a filter in rate mode (silently ignored)."""
    with pytest.raises(InputError, match=r"action_mode='target' needs an action_rate_limit.*None"):
        gym.make("vkc_gym/TableCarry-v0", action_mode="target", action_rate_limit=None)
    with pytest.raises(InputError, match=r"action_filter_s=0\.5 .*ignored with action_mode='rate'"):
        gym.make("vkc_gym/TableCarry-v0", action_filter_s=0.5)


# ------------------------------------------------------------------------------------------------ controller_config
@pytest.mark.parametrize("robot", ["pr2", "tiago_dual"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_switching_only_the_backend_changes_nothing_else(env_id, robot):
    """controller_config=ControllerConfig(backend=...) keeps every other field of the task's own configuration
    (TableCarry's posture gain and damping were replaced by the class defaults), in the env and its controller."""
    import dataclasses

    from controller import ControllerConfig

    task = gym.make(env_id, robot=robot).unwrapped
    for backend in ("python", "auto"):
        env = gym.make(env_id, robot=robot, controller_config=ControllerConfig(backend=backend)).unwrapped
        for f in dataclasses.fields(ControllerConfig):
            want = backend if f.name == "backend" else getattr(task.base_config, f.name)
            assert getattr(env.base_config, f.name) == want, f.name
            assert getattr(env.controller.config, f.name) == want, f.name
    assert task.base_config == task.default_config()


def test_controller_config_changes_the_fields_it_gives_and_a_derived_one_whole():
    from controller import ControllerConfig
    from vkc_gym.envs.table_carry import TABLE_CARRY_DAMPING, TABLE_CARRY_POSTURE_GAIN

    env = gym.make("vkc_gym/TableCarry-v0", controller_config=ControllerConfig(admittance_damping=40.0)).unwrapped
    assert env.base_config.admittance_damping == (40.0,) * 6
    assert env.base_config.vkc_posture_gain == TABLE_CARRY_POSTURE_GAIN
    whole = ControllerConfig().replace(admittance_damping=TABLE_CARRY_DAMPING)  # derived: every field given
    env = gym.make("vkc_gym/TableCarry-v0", controller_config=whole).unwrapped
    assert env.base_config == whole and env.base_config.vkc_posture_gain == 0.0
    # LissajousTrace: the paper's QP 1 by giving the posture gain; the feedforward argument decides
    env = gym.make(
        "vkc_gym/LissajousTrace-v0", feedforward=True, controller_config=ControllerConfig(vkc_posture_gain=0.0)
    )
    assert env.unwrapped.base_config == ControllerConfig(vkc_posture_gain=0.0, feedforward=True)
    with pytest.raises(InputError, match=r"controller_config must be a ControllerConfig or None, got \{'backend'"):
        gym.make("vkc_gym/TableCarry-v0", controller_config={"backend": "python"})


def test_table_carry_s_admittance_mass_is_the_config_s_and_the_controller_side_law_runs_it():
    """The admittance_mass argument feeds ControllerConfig.admittance_mass (and wins over controller_config's);
    controller.admittance.Admittance runs M and D of the configuration in use, residual included."""
    from controller import ControllerConfig
    from controller.admittance import Admittance, AdmittanceParams
    from vkc_gym.envs.table_carry import TABLE_CARRY_MASS

    env = gym.make("vkc_gym/TableCarry-v0", family="turn", speed=0.8).unwrapped
    assert env.base_config.admittance_mass == TABLE_CARRY_MASS
    np.testing.assert_array_equal(env.admittance_mass, TABLE_CARRY_MASS)
    assert isinstance(env.admittance, Admittance)
    assert env.admittance.params == AdmittanceParams.from_config(env.base_config, env.control_dt)
    env.reset(seed=2)
    a = np.array([0.8, -0.6], dtype=np.float32)  # rate mode: the residual moves 0.025 × a per step
    for _ in range(3):
        _, _, _, _, info = env.step(a)
    c = env.controller.config
    m = info["admittance_mass_multiplier"]
    assert m == pytest.approx(4.0 ** (-0.6 * 0.025 * 3))
    np.testing.assert_allclose(c.admittance_mass, np.array(TABLE_CARRY_MASS) * m, rtol=1e-12)
    assert env.admittance.params == AdmittanceParams.from_config(c, env.control_dt)
    assert env.admittance.wrench == tuple(info["wrench_v_filtered"])
    # the argument feeds the config; controller_config's mass counts when the argument is not given
    damper = gym.make("vkc_gym/TableCarry-v0", admittance_mass=0.0).unwrapped
    assert damper.base_config.admittance_mass == damper.default_config().admittance_mass == (0.0,) * 6
    given = ControllerConfig(admittance_mass=7.0)
    assert gym.make("vkc_gym/TableCarry-v0", controller_config=given).unwrapped.admittance.params.mass == (7.0,) * 6
    both = gym.make("vkc_gym/TableCarry-v0", controller_config=given, admittance_mass=(1, 2, 3, 4, 5, 6)).unwrapped
    assert both.base_config.admittance_mass == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


# ------------------------------------------------------------------------------------------------ named errors
_OBJ = object()
_NONNEG = ["a", float("nan"), float("inf"), -1.0, [1, 2], True, _OBJ]  # a finite number ≥ 0
_POS = [*_NONNEG, 0.0]  # a finite number > 0
_BOOL = ["a", float("nan"), 1.0, [1, 2], None, _OBJ]
_POS_INT = [0, -1, 1.5, "a", True, float("nan")]
_COMMON_BAD = {
    "robot": ["nao", 1, None],
    "xml_file": [1.0, "no/such/scene.xml", [1]],
    "frame_skip": _POS_INT,
    "physics_steps_per_control": _POS_INT,
    "physics_timestep": [float("nan"), -1.0, 0.0, "a", float("inf")],
    "control_ticks_per_action": _POS_INT,
    "reset_noise_scale": _NONNEG,
    "settle_time_s": _NONNEG,
    "controller": ["mpc", 1, None],
    "controller_config": ["a", {"backend": "python"}, 1],
    "analytic": _BOOL,
    "weight_groups": ["base_vs_vkc", 1.0, [1]],
    "episode_duration_s": _POS,
    **{k: _NONNEG for k in ("alive_weight", "tracking_weight", "interaction_weight", "relative_pose_weight")},
    **{k: _NONNEG for k in ("manipulability_weight", "effort_weight", "oscillation_weight")},
    **{k: _POS for k in ("tracking_scale_m", "tracking_scale_rot", "relative_scale_m", "relative_scale_rot")},
    "interaction_scale_n": _POS,
    "limits": ["a", 1.0, {"grasp_drift_m": 1.0}],
    "render_mode": ["video", 1, True],
    "width": _POS_INT,
    "height": _POS_INT,
    "camera_id": ["a", 1.5, True, 99],
    "camera_name": [1, "no_such_camera"],
    "default_camera_config": ["a", 1, [1]],
    "timing_in_info": _BOOL,
}
_BAD_ARGUMENTS = {
    "vkc_gym/TableCarry-v0": {
        **_COMMON_BAD,
        "family": ["moonwalk", 1],
        "speed": [0.05, 1.5, float("nan"), "a", True, -1.0],
        "ramp_time_s": _POS,
        "admittance_mass": ["a", -1.0, float("nan"), [1, 2], (1.0,) * 5],
        "path_duration_s": _POS,
        "variation": _BOOL,
        "conditions": ["a", 1],
        "randomize_conditions": _BOOL,
        "condition_ranges": ["a", 1],
        "action_rate_limit": [0.0, -1.0, 3.0, float("nan"), "a", True],
        "action_mode": ["absolute", 1],
        "action_filter_s": _NONNEG,
        "weight_ranges": ["a", 1.0, [1]],
    },
    "vkc_gym/LissajousTrace-v0": {
        **_COMMON_BAD,
        "feedforward": _BOOL,
        "start_offset_m": _NONNEG,
        "offset_angle_rad": [float("nan"), float("inf"), "a", [1], True],
        "curve": ["a", 1.0],
    },
    "vkc_gym/VelocityWave-v0": {
        **_COMMON_BAD,
        "amplitude": [0, 4, 1.5, "a", True, None],
        "switch_at_s": [0.0, -1.0, float("nan"), float("inf"), "a", True],
    },
}
#: TableCarryJ-v0 is TableCarry-v0 registered with other defaults: the same arguments
_BAD_ARGUMENTS["vkc_gym/TableCarryJ-v0"] = _BAD_ARGUMENTS["vkc_gym/TableCarry-v0"]


def _env_class(env_id):
    import importlib

    module, name = gym.spec(env_id).entry_point.split(":")
    return getattr(importlib.import_module(module), name)


def _declared_arguments(cls) -> set[str]:
    import inspect

    from vkc_gym.envs.base import VKCEnv

    return {
        name
        for c in cls.__mro__
        if issubclass(c, VKCEnv) and "__init__" in c.__dict__
        for name, p in inspect.signature(c.__dict__["__init__"]).parameters.items()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and name != "self"
    }


def _named(exc: Exception, name: str, value) -> bool:
    text = str(exc)
    return name in text and (repr(value) in text or str(value) in text)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_sweep_covers_every_constructor_argument(env_id):
    assert set(_BAD_ARGUMENTS[env_id]) == _declared_arguments(_env_class(env_id))


@pytest.mark.parametrize(
    ("env_id", "argument"), [(e, a) for e in ENV_IDS for a in _BAD_ARGUMENTS[e]], ids=lambda x: str(x).split("/")[-1]
)
def test_every_bad_constructor_argument_is_refused_by_name(env_id, argument):
    """Each bad value (wrong type, NaN, inf, negative or zero where meaningless, unknown choice) raises InputError
    (a VKCError) whose message names the argument and the value."""
    from controller.errors import VKCError

    cls = _env_class(env_id)
    for bad in _BAD_ARGUMENTS[env_id][argument]:
        with pytest.raises(VKCError) as info:
            cls(**{argument: bad})
        assert _named(info.value, argument, bad), f"{argument}={bad!r}: {info.value}"


_BAD_OPTIONS = {
    "vkc_gym/TableCarry-v0": {
        "analytic": _BOOL,
        "family": ["moonwalk", 1],
        "speed": [0.05, 1.5, float("nan"), "a", True],
        "path": [1.0, "no_such_path.csv", [[0.0, 0.0, 0.0, 0.0]]],
        "conditions": ["a", 1],
    },
    "vkc_gym/LissajousTrace-v0": {"analytic": _BOOL, "offset_angle_rad": [float("nan"), float("inf"), "a", [1], True]},
    "vkc_gym/VelocityWave-v0": {"analytic": _BOOL, "amplitude": [0, 4, "a", True]},
}
_BAD_OPTIONS["vkc_gym/TableCarryJ-v0"] = _BAD_OPTIONS["vkc_gym/TableCarry-v0"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_bad_reset_option_is_refused_by_name_and_changes_nothing(env_id):
    env = gym.make(env_id)
    assert set(_BAD_OPTIONS[env_id]) == set(env.unwrapped.reset_option_names)
    env.reset(seed=3)
    env.step(_zeros(env))
    twin = copy.deepcopy(env)
    for option, values in _BAD_OPTIONS[env_id].items():
        for bad in values:
            with pytest.raises(InputError) as info:
                env.reset(seed=9, options={option: bad})
            assert _named(info.value, option, bad), f"{option}={bad!r}: {info.value}"
    with pytest.raises(InputError, match=r"unknown reset option 'speeed'"):
        env.reset(options={"speeed": 0.5})
    with pytest.raises(InputError, match=r"reset options must be a dict or None, got 'speed'"):
        env.reset(options="speed")
    assert _same(env.step(_zeros(env)), twin.step(_zeros(twin)))  # the refused resets left the episode as it was


def test_table_carry_names_sb3s_predict_tuple():
    """TableCarry's rate-limited action checked the residual's shape first: a raw numpy ValueError."""
    env = gym.make("vkc_gym/TableCarry-v0")
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"2-tuple .*model.predict returns \(action, state\)"):
        env.step((_zeros(env), None))


def test_limits_and_the_curve_name_a_bad_field():
    from vkc_gym.envs.base import Limits
    from vkc_gym.envs.lissajous import LissajousCurve

    with pytest.raises(InputError, match=r"Limits.grasp_drift_m must be a number > 0 .*got -1"):
        Limits(grasp_drift_m=-1)
    assert Limits(interaction_force_n=float("inf")).interaction_force_n == float("inf")  # no limit
    with pytest.raises(InputError, match=r"LissajousCurve.w_x must be a finite number .*got nan"):
        LissajousCurve(w_x=float("nan"))


def test_the_walking_speed_range_is_the_clis():
    """One range for the env's speed (argument, reset option) and vkc-eval --speed: vkc_gym.person.SPEED_RANGE."""
    from vkc_gym.person import SPEED_RANGE, check_walking_speed

    lo, hi = SPEED_RANGE
    assert check_walking_speed(lo) == lo and check_walking_speed(hi) == hi
    env = gym.make("vkc_gym/TableCarry-v0", speed=lo).unwrapped
    env.reset(seed=0, options={"speed": hi})
    for bad in (lo - 0.01, hi + 0.01):
        with pytest.raises(InputError, match=rf"walking speed in \[{lo:g}, {hi:g}\]"):
            env.reset(seed=0, options={"speed": bad})


def test_table_carry_j_is_table_carry_with_the_reward_and_action_mode_that_train_what_j_scores():
    """TableCarryJ-v0 (vkc_gym's docstring): J's per-step form as the reward, the recipe's target mode; v0 kept."""
    from vkc_gym.baselines import OSCILLATION_WEIGHT

    u = gym.make("vkc_gym/TableCarryJ-v0").unwrapped
    w = u.reward_weights
    assert (w.alive, w.interaction, w.oscillation) == (1.0, 1.0, OSCILLATION_WEIGHT)
    assert w.tracking == w.relative_pose == w.manipulability == w.effort == 0.0
    assert (u.action_mode, u.action_rate_limit, u.action_filter_s) == ("target", 0.01, 1.0)
    v0 = gym.make("vkc_gym/TableCarry-v0").unwrapped
    assert (v0.action_mode, v0.action_rate_limit, v0.reward_weights.tracking) == ("rate", 0.025, 0.25)
    assert u.observation_space == v0.observation_space and u.action_space == v0.action_space


@pytest.mark.slow
def test_table_carry_j_default_reward_ranks_the_best_constant_above_low_damping_and_mass():
    """Over 12 s episodes on tuning seeds, the registered reward of TableCarryJ-v0 prefers the search's best
    constant to D × 1/3, M × 1/4 (the cell v0's tracking reward preferred over 200 steps, issue 23)."""
    import json
    from pathlib import Path

    from vkc_gym.baselines import REFERENCE_DAMPING, REFERENCE_MASS, TUNING_SEED_BASE

    env = gym.make("vkc_gym/TableCarryJ-v0")
    u = env.unwrapped
    best = json.loads((Path(vkc_gym.__file__).parent / "data" / "table_carry_search.json").read_text())["best"]
    d_now = np.mean(np.asarray(REFERENCE_DAMPING) / np.asarray(u.base_config.admittance_damping))
    m_now = np.mean(np.asarray(REFERENCE_MASS) / np.asarray(u.admittance_mass))
    constant = u.residual.action_for(
        {
            "admittance_damping": best["damping_multiplier"] * d_now,
            "admittance_mass": best["mass_multiplier"] * m_now,
        }
    )
    low = u.residual.action_for({"admittance_damping": 1 / 3, "admittance_mass": 1 / 4})
    steps = round(12.0 / u.dt)

    def episode_return(action, seed):
        env.reset(seed=seed)
        total = 0.0
        for _ in range(steps):
            _, r, term, trunc, _ = env.step(action.astype(np.float32))
            total += r
            if term or trunc:
                break
        return total

    seeds = [TUNING_SEED_BASE + i for i in range(3)]
    best_return = sum(episode_return(constant, s) for s in seeds)
    low_return = sum(episode_return(low, s) for s in seeds)
    assert best_return > low_return
    env.close()
