"""controller.command: the fields of a ControlCommand as one VKC tick fills them."""

from __future__ import annotations

import numpy as np
import pytest
from test_vkc_controller import DT, v_pose

from controller import ControllerConfig, PoseTask, VKCController, native
from controller.vkc import relative_pose


def test_command_has_the_contracted_fields(kin, ctrl):
    T_wv, T_tv = v_pose(kin, kin.home)
    cmd = ctrl.step(kin.home, PoseTask(T_wv[:3, 3] + [0.05, 0, 0], T_tv[:3, :3]), DT)
    assert cmd.ok and cmd.status == "ok" and cmd.qp1_status == "ok" and cmd.qp2_status == "ok"
    for name, n in (("base_velocity", 3), ("left_arm_velocity", 7), ("right_arm_velocity", 7)):
        assert getattr(cmd, name).shape == (n,)
    assert cmd.vkc_velocity.shape == (6,) and cmd.qdot.shape == (17,)
    np.testing.assert_array_equal(
        cmd.qdot, np.concatenate((cmd.base_velocity, cmd.left_arm_velocity, cmd.right_arm_velocity))
    )
    assert cmd.solve_time_s > 0
    s = kin.compute(kin.home)
    assert cmd.manipulability_left == pytest.approx(np.sqrt(np.linalg.det(s.J_te1 @ s.J_te1.T)))
    for name in (
        "manipulability_right",
        "vkc_manipulability_left",
        "vkc_manipulability_right",
        "dual_arm_manipulability",
    ):
        assert getattr(cmd, name) > 0
    assert isinstance(ctrl.config, ControllerConfig)
    p12, R12 = relative_pose(s.T_te1, s.T_te2)
    np.testing.assert_allclose(ctrl.relative_pose.p_e1e2, p12)
    np.testing.assert_allclose(ctrl.relative_pose.R_e1e2, R12)


def test_make_command_builds_what_the_constructor_builds(kin, ctrl):
    """The per-tick builder (:func:`controller.command.make_command`) fills every field of a ControlCommand, and
    only those, as ``ControlCommand(...)`` does; a step's command is one."""
    import dataclasses

    from controller.command import ControlCommand, make_command

    names = [f.name for f in dataclasses.fields(ControlCommand)]
    values = [object() for _ in names]
    fast, slow = make_command(*values), ControlCommand(*values)
    assert type(fast) is ControlCommand and vars(fast) == vars(slow) and list(vars(fast)) == names
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.ok = False
    T_wv, T_tv = v_pose(kin, kin.home)
    cmd = ctrl.step(kin.home, PoseTask(T_wv[:3, 3], T_tv[:3, :3]), DT)
    assert type(cmd) is ControlCommand and list(vars(cmd)) == names
    assert dataclasses.replace(cmd, ok=False).qdot is cmd.qdot


@pytest.mark.parametrize("backend", ["python", *(["compiled"] if native.AVAILABLE else [])])
def test_a_commands_arrays_stay_read_only_and_its_own(kin, backend):
    """A command's arrays cannot be written, and the next tick leaves them as they were (each tick has its own
    output), on both backends."""
    ctrl = VKCController(kin, ControllerConfig(backend=backend))
    T_wv, T_tv = v_pose(kin, kin.home)
    cmd = ctrl.step(kin.home, PoseTask(T_wv[:3, 3] + [0.05, 0, 0], T_tv[:3, :3]), DT)
    names = ("qdot", "vkc_velocity", "base_velocity", "p_wv", "R_tv", "translation_error")
    kept = {name: np.array(getattr(cmd, name)) for name in names}
    for name in names:
        with pytest.raises(ValueError):
            getattr(cmd, name)[0] = 1.0
    ctrl.step(kin.home + 0.01, PoseTask(T_wv[:3, 3] - [0.05, 0, 0], T_tv[:3, :3]), DT)
    for name, value in kept.items():
        assert np.array_equal(getattr(cmd, name), value), name
