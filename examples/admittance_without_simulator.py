"""The admittance law M V̇ + D V = h on the controller alone, no simulator: push v forward with a steady 20 N.

What a robot runs every control tick: its F/T pipeline's wrench at the virtual end-effector v (static load removed,
v's frame) goes through :class:`controller.admittance.Admittance` (the virtual mass M and damping D of the
configuration), whose output is the :class:`~controller.tasks.AdmittanceTask` the controller realises (19). Here the
wrench is a constant push along v's x axis, so v's speed follows ``V(t) = h/D (1 − e^{−t D/M})``: 0.5 m/s after a
time constant M/D = 0.5 s. The loop integrates the commanded joint velocities kinematically (q ← q + q̇ dt).

    python examples/admittance_without_simulator.py
"""

from __future__ import annotations

import math

import numpy as np

from controller import ControllerConfig, RobotKinematics, VKCController
from controller.admittance import Admittance
from controller.vkc import virtual_end_effector

DT = 0.005  # 200 Hz, the environments' control rate
PUSH_N = 20.0  # the push along v's x axis [N]


def v_pose(kin: RobotKinematics, q: np.ndarray) -> np.ndarray:
    """v's pose in the world (4×4)."""
    s = kin.compute(q)
    return s.T_wt @ virtual_end_effector(s.T_te1, s.T_te2)


def main() -> None:
    kin = RobotKinematics.from_mjcf()  # vkc_gym/assets/pr2.xml
    # D = 40 N·s/m (the paper's), M = 20 kg: τ = M/D = 0.5 s; the torques' axes alike (10 N·m·s/rad, 5 kg·m²)
    # (vkc_posture_gain: the pull back to the arms' pose that makes the base, not the arms, carry a sustained push)
    config = ControllerConfig(admittance_mass=(20.0, 20.0, 20.0, 5.0, 5.0, 5.0), vkc_posture_gain=20.0)
    ctrl = VKCController(kin, config)
    admittance = Admittance.from_config(config, DT)
    q = kin.home.copy()
    ctrl.reset(q)
    h_v = [PUSH_N, 0.0, 0.0, 0.0, 0.0, 0.0]  # what the F/T pipeline would give, every tick
    D, tau = config.admittance_damping[0], config.admittance_mass[0] / config.admittance_damping[0]
    T = v_pose(kin, q)
    for tick in range(1, 401):  # 2 s
        cmd = ctrl.step(q, admittance.task(h_v), dt=DT)
        q = q + cmd.qdot * DT
        T_new = v_pose(kin, q)
        speed = float(T[:3, 0] @ (T_new[:3, 3] - T[:3, 3])) / DT  # along v's x axis
        T = T_new
        if tick in (50, 100, 200, 400):
            t = tick * DT
            law = PUSH_N / D * (1.0 - math.exp(-t / tau))
            print(f"t = {t:.2f} s: v's speed {speed:.3f} m/s, the law's {law:.3f} m/s (M V̇ + D V = h, "
                  f"h = {PUSH_N:g} N), status {cmd.status!r}")  # fmt: skip
    print(f"backend {ctrl.backend}; filtered wrench h_f = D V: {admittance.wrench[0]:.2f} N of {PUSH_N:g} N")


if __name__ == "__main__":
    main()
