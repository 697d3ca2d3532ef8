"""Task references: shape, finiteness, real numbers and a sane magnitude, each refused with the field named."""

from __future__ import annotations

import re

import numpy as np
import pytest

from controller.errors import InputError, TaskError
from controller.tasks import REFERENCE_MAGNITUDE_MAX, AdmittanceTask, PoseTask, RelativePose, VelocityTask


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda v: VelocityTask([v, 0, 0, 0, 0, 0]), "VelocityTask.V_bv"),
        (lambda v: AdmittanceTask([0, 0, 0, 0, 0, v]), "AdmittanceTask.h_v"),
        (lambda v: PoseTask([0, v, 0], np.eye(3)), "PoseTask.p_wv"),
        (lambda v: PoseTask([0, 0, 0], np.eye(3), v_wv=[v, 0, 0]), "PoseTask.v_wv"),
        (lambda v: RelativePose([0, 0, v], np.eye(3)), "RelativePose.p_e1e2"),
    ],
)
def test_absurd_references_are_refused_naming_field_and_value(make, field):
    """Issue 11, reproducer 2: VelocityTask([1e31, ...]) reached OSQP and raised OSQPException."""
    for value in (1e31, -1e25, 2 * REFERENCE_MAGNITUDE_MAX):
        with pytest.raises(InputError, match=re.escape(f"{field} has the absurd value {value:g}")):
            make(value)
    make(REFERENCE_MAGNITUDE_MAX)  # the bound itself is allowed (the controller clips it)


@pytest.mark.parametrize("bad", [["1"] * 6, [True] * 6, [None] * 6, "abcdef"])
def test_non_numbers_are_refused_naming_the_field(bad):
    with pytest.raises(InputError, match=r"VelocityTask\.V_bv must be"):
        VelocityTask(bad)


def test_shape_and_non_finite_values_are_refused():
    with pytest.raises(InputError, match=r"AdmittanceTask\.h_v must have shape \(6,\)"):
        AdmittanceTask(np.zeros(5))
    with pytest.raises(InputError, match=r"PoseTask\.p_wv has a non-finite value: nan"):
        PoseTask([np.nan, 0, 0], np.eye(3))
    with pytest.raises(InputError, match=r"PoseTask\.R_tv is not a rotation"):
        PoseTask([0, 0, 0], 2 * np.eye(3))


def test_task_arrays_are_frozen_copies():
    v = np.zeros(6)
    task = VelocityTask(v)
    v[0] = 1.0
    assert task.V_bv[0] == 0.0 and not task.V_bv.flags.writeable


def test_check_task_structure_names_the_field_and_the_value_of_a_trusted_task():
    from controller.tasks import check_task_structure, trusted_admittance_task, trusted_pose_task

    check_task_structure(trusted_admittance_task(np.zeros(6, dtype=np.float32)))  # real arrays of the shape pass
    check_task_structure(trusted_admittance_task(np.full(6, np.nan)))  # values: the QP fails on either backend
    with pytest.raises(TaskError, match=r"AdmittanceTask.h_v must be a real array of shape \(6,\).*shape \(5,\)"):
        check_task_structure(trusted_admittance_task(np.zeros(5)))
    with pytest.raises(TaskError, match=r"PoseTask.v_wv .* got None \(NoneType\)"):
        check_task_structure(trusted_pose_task(np.zeros(3), np.eye(3), None, np.zeros(3)))


def test_frozen_task_copies_the_callers_arrays():
    from controller.tasks import frozen_task, trusted_velocity_task

    V = np.ones(6)
    task = trusted_velocity_task(V)
    copy = frozen_task(task)
    V[:] = 7.0
    assert type(copy) is VelocityTask and np.array_equal(copy.V_bv, np.ones(6)) and copy.relative is None


def test_pack_and_unpack_task_round_trip_the_arrays():
    from controller.tasks import pack_task, trusted_admittance_task, trusted_pose_task, unpack_task

    rel = RelativePose(np.array([0.0, -0.4, 0.0]), np.eye(3))
    pose = trusted_pose_task(np.arange(3.0), np.eye(3), np.ones(3), np.full(3, 2.0), rel)
    back = unpack_task(PoseTask, np.concatenate(pack_task(pose)), rel)
    assert type(back) is PoseTask and back.relative is rel
    for name in ("p_wv", "R_tv", "v_wv", "omega_tv"):
        assert np.array_equal(getattr(back, name), getattr(pose, name))
    assert pack_task(trusted_admittance_task(np.zeros(6, dtype=np.float32))) is None  # kept as it is instead


def test_task_arrays_returns_a_tasks_own_float_arrays_or_none():
    """:func:`task_arrays`, the tick's one-pass structure check: a task's arrays as they are (never copies) for the
    three task types with float64 arrays of their shapes; None for everything else, each of which
    :func:`check_task_structure` then passes or refuses, as before."""
    from controller.tasks import (
        TASK_ARRAYS,
        check_task_structure,
        task_arrays,
        trusted_admittance_task,
        trusted_pose_task,
        trusted_velocity_task,
    )

    rel = RelativePose(np.array([0.0, -0.4, 0.0]), np.eye(3))
    tasks = [
        PoseTask(np.arange(3.0), np.eye(3), relative=rel),
        VelocityTask(np.ones(6)),
        AdmittanceTask(np.ones(6), rel),
        trusted_pose_task(np.zeros(3), np.eye(3), np.ones(3), np.ones(3)),
        trusted_velocity_task(np.full(6, np.nan)),  # values are not checked here (the QP fails on either backend)
        trusted_admittance_task(np.eye(4)[:, 1][:3].repeat(2)),
    ]
    for task in tasks:
        got = task_arrays(task)
        assert got is not None and len(got) == len(TASK_ARRAYS[type(task)])
        assert all(a is getattr(task, name) for a, (name, _) in zip(got, TASK_ARRAYS[type(task)], strict=True))
        check_task_structure(task)

    class Sub(VelocityTask):
        pass

    class SubPose(RelativePose):
        pass

    passing = [
        Sub(np.zeros(6)),
        trusted_velocity_task(np.zeros(6, dtype=np.float32)),
        trusted_velocity_task(np.zeros(6, dtype=">f8")),
        trusted_admittance_task(np.zeros(6), SubPose(np.zeros(3), np.eye(3))),
    ]
    refused = [
        trusted_velocity_task(np.zeros(5)),
        trusted_velocity_task([0.0] * 6),
        trusted_pose_task(np.zeros(3), np.eye(3), None, np.zeros(3)),
        trusted_admittance_task(np.zeros(6), "x"),
    ]
    for task in passing + refused:
        assert task_arrays(task) is None
    for task in passing:
        check_task_structure(task)
    for task in refused:
        with pytest.raises(TaskError):
            check_task_structure(task)
