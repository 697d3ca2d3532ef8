"""vkc_gym.envs.rendering: every env renders in each mode, Gymnasium's RecordVideo writes a playable mp4 from it,
the camera options and the Lissajous reference curve."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import vkc_gym
from controller.errors import InputError

ENV_IDS = vkc_gym.ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_video_writes_a_playable_mp4(env_id, tmp_path):
    moviepy = pytest.importorskip("moviepy", reason="the 'video' extra provides moviepy")
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=64)
    env = gym.wrappers.RecordVideo(env, str(tmp_path), name_prefix="clip", episode_trigger=lambda e: True)
    env.reset(seed=0)
    for _ in range(6):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    env.close()  # writes the episode's video
    (path,) = tmp_path.glob("clip*.mp4")
    clip = moviepy.VideoFileClip(str(path))
    try:
        frames = list(clip.iter_frames())
        assert clip.size == [64, 64] and clip.fps == pytest.approx(20)
        assert len(frames) >= 6 and frames[-1].std() > 5  # decodable, and not a blank picture
    finally:
        clip.close()


def test_depth_rgb_and_a_named_camera():
    env = gym.make("vkc_gym/TableCarry-v0", render_mode="depth_array", width=40, height=30).unwrapped
    env.reset(seed=0)
    depth = env.render()
    assert depth.shape == (30, 40) and depth.dtype == np.float32 and np.ptp(depth) > 0
    env.close()
    with pytest.raises(InputError, match="camera_id or camera_name, not both"):
        gym.make("vkc_gym/TableCarry-v0", camera_id=0, camera_name="x")
    with pytest.raises(InputError, match="unknown default_camera_config key 'zoom'"):
        gym.make("vkc_gym/TableCarry-v0", default_camera_config={"zoom": 2})


def test_the_camera_follows_the_table():
    env = gym.make("vkc_gym/TableCarry-v0", render_mode="rgb_array", width=32, height=32, family="straight", speed=1.0)
    u = env.unwrapped
    env.reset(seed=0)
    env.render()
    viewer = u.mujoco_renderer.viewer
    first = viewer.cam.lookat.copy()
    for _ in range(40):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    env.render()
    np.testing.assert_allclose(viewer.cam.lookat[:2], u.data.xpos[u.scene.table_body, :2])
    assert np.linalg.norm(viewer.cam.lookat[:2] - first[:2]) > 0.5  # the person walked, the camera followed
    env.close()


def test_lissajous_draws_its_reference_curve():
    env = gym.make("vkc_gym/LissajousTrace-v0", render_mode="rgb_array", width=96, height=96).unwrapped
    env.reset(seed=0)
    markers = env._markers()
    pos = np.array([m["pos"] for m in markers])
    assert len(markers) > 100
    np.testing.assert_allclose(np.ptp(pos[:, :2], axis=0), [2 * env.curve.a, 2 * env.curve.b], rtol=0.02)
    plain = gym.make("vkc_gym/LissajousTrace-v0", render_mode="rgb_array", width=96, height=96).unwrapped
    plain.reset(seed=0)
    plain.mujoco_renderer._marker_source = None  # no curve
    assert not np.array_equal(env.render(), plain.render())


def test_the_v5_construction_with_a_named_camera():
    from vkc_gym.scene import TABLE_CARRY_XML

    frames = {}
    for cam in (None, "overview", "side"):
        env = gym.make(
            "vkc_gym/TableCarry-v0", xml_file=str(TABLE_CARRY_XML), frame_skip=25, reset_noise_scale=0.01,
            camera_name=cam, width=480, height=480, render_mode="rgb_array",
        )  # fmt: skip
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        frames[cam] = env.render()
        assert frames[cam].shape == (480, 480, 3) and env.unwrapped.dt == pytest.approx(0.025)
        env.close()
    assert not np.array_equal(frames[None], frames["overview"]) and not np.array_equal(frames["side"], frames[None])
    by_id = gym.make("vkc_gym/TableCarry-v0", camera_id=0, render_mode="rgb_array", width=48, height=48)
    by_id.reset(seed=0)
    assert by_id.render().shape == (48, 48, 3)
