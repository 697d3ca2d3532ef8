"""Rendering of the vkc-gym environments: Gymnasium's :class:`MujocoRenderer` with CPU-friendly settings.

``render_mode``: ``"rgb_array"`` (H×W×3 uint8), ``"depth_array"`` (H×W float32, MuJoCo's depth buffer in [0, 1]),
or ``"human"`` (a window; where there is no display it draws nothing and warns once, instead of aborting the
process as GLFW would). Offscreen rendering needs an OpenGL backend: headless, set ``MUJOCO_GL=egl`` (the Makefile
does) or ``osmesa``. Shadows, reflections and multisampling are off (software rendering on the CPU).

The camera: ``camera_id`` or ``camera_name`` (a camera of the MJCF), else a free camera set by
``default_camera_config`` (keys of ``mujoco.MjvCamera``: ``distance``, ``azimuth``, ``elevation``, ``lookat``;
``trackbodyid``, a body id or name: the look-at point follows that body horizontally, at ``lookat``'s height).
The default follows the table from 4.5 m, so the floor's checker grid shows the base's motion.
"""

from __future__ import annotations

import os
import sys

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

from controller.errors import InputError

RENDER_MODES = ("rgb_array", "depth_array", "human")
#: The default free camera: looks at a point 0.6 m above the table (between the robot and the person), from 4.5 m.
DEFAULT_CAMERA_CONFIG = {
    "trackbodyid": "table",
    "lookat": np.array([0.0, 0.0, 0.6]),
    "distance": 4.5,
    "azimuth": 120.0,
    "elevation": -25.0,
}


def display_available() -> bool:
    """Whether an on-screen window can be opened (Linux: an X11 or Wayland display; macOS/Windows: yes)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def resolve_camera_config(model: mujoco.MjModel, config: dict | None) -> dict:
    """``config`` (default :data:`DEFAULT_CAMERA_CONFIG`) with a body name in ``trackbodyid`` replaced by its id;
    unknown keys or bodies raise :class:`InputError`."""
    config = dict(DEFAULT_CAMERA_CONFIG if config is None else config)
    cam = mujoco.MjvCamera()
    for key in config:
        if not hasattr(cam, key):
            raise InputError(
                f"unknown default_camera_config key {key!r}; valid keys: distance, azimuth, elevation, lookat, "
                "trackbodyid"
            )
    body = config.get("trackbodyid")
    if isinstance(body, str):
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if bid < 0:
            raise InputError(f"default_camera_config trackbodyid {body!r} is not a body of the model")
        config["trackbodyid"] = bid
    return config


class VKCRenderer(MujocoRenderer):
    """:class:`MujocoRenderer` with shadows, reflections and multisampling off, and a hook that adds the task's
    markers (e.g. a reference curve) to each frame: ``markers()`` returns a list of ``add_marker`` keyword dicts."""

    def __init__(self, model, data, *, default_cam_config=None, markers=None, **kwargs):
        model.vis.quality.offsamples = 0  # no multisampling: the CPU renders every sample
        config = dict(default_cam_config or {})
        body = config.pop("trackbodyid", -1)
        self._follow_body = int(body) if body is not None else -1
        super().__init__(model, data, default_cam_config=config, **kwargs)
        self._marker_source = markers

    def _get_viewer(self, render_mode):
        fresh = render_mode not in self._viewers
        viewer = super()._get_viewer(render_mode)
        if fresh:
            viewer.scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            viewer.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        if self._follow_body >= 0 and self.camera_id == -1:
            viewer.cam.lookat[:2] = self.data.xpos[self._follow_body, :2]
        if self._marker_source is not None:
            for marker in self._marker_source():
                viewer.add_marker(**marker)
        return viewer


def check_render_mode(render_mode) -> None:
    if render_mode is not None and (not isinstance(render_mode, str) or render_mode not in RENDER_MODES):
        raise InputError(f"unknown render_mode {render_mode!r}; valid choices: {', '.join(RENDER_MODES)}")


def warn_no_display_once(env) -> None:
    if not getattr(env, "_warned_no_display", False):
        gym.logger.warn("render_mode='human' needs a display (no DISPLAY/WAYLAND_DISPLAY); not drawing")
        env._warned_no_display = True
