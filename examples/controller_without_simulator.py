"""The VKC controller alone, no simulator: move the virtual end-effector v 10 cm forward on the PR2's kinematic model.

The controller reads the robot from its MJCF through Pinocchio; the loop integrates the commanded joint velocities
kinematically (q ← q + q̇ dt), as a real robot's velocity interface would execute them.

    python examples/controller_without_simulator.py
"""

from __future__ import annotations

import numpy as np

from controller import ControllerConfig, PoseTask, RobotKinematics, VKCController
from controller.vkc import virtual_end_effector

DT = 0.005  # 200 Hz, the environments' control rate


def v_position(kin: RobotKinematics, q: np.ndarray) -> np.ndarray:
    """v's position in the world [m]."""
    s = kin.compute(q)
    return (s.T_wt @ virtual_end_effector(s.T_te1, s.T_te2))[:3, 3]


def main() -> None:
    kin = RobotKinematics.from_mjcf()  # vkc_gym/assets/pr2.xml
    ctrl = VKCController(kin, ControllerConfig())  # the paper's weights and gains (k = 1 /s)
    q = kin.home.copy()
    ctrl.reset(q)  # holds the hands' relative pose measured here
    s = kin.compute(q)
    T_tv = virtual_end_effector(s.T_te1, s.T_te2)
    start = v_position(kin, q)
    goal = PoseTask(start + np.array([0.10, 0.0, 0.0]), T_tv[:3, :3])  # 10 cm ahead, v's orientation in the torso kept
    for tick in range(1, 801):  # 4 s
        cmd = ctrl.step(q, goal, dt=DT)
        q = q + cmd.qdot * DT
        if tick % 200 == 0:
            moved = v_position(kin, q) - start
            print(f"t = {tick * DT:.1f} s: v moved {100 * moved[0]:5.2f} cm of 10 (first-order, k = 1 /s), "
                  f"base x {q[0]:.3f} m, status {cmd.status!r}")  # fmt: skip
    print(f"backend {ctrl.backend}; last tick: QP 1 {cmd.qp1_status}, QP 2 {cmd.qp2_status}, "
          f"manipulability left {cmd.manipulability_left:.4f}, right {cmd.manipulability_right:.4f}")  # fmt: skip


if __name__ == "__main__":
    main()
