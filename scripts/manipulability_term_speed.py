"""How hard the manipulability term alone pushes each controller's arms (issue 12, finding 2; the measurement behind
the default of ``ControllerConfig.manipulability_gain_scaling``).

Both controllers are reset at home and given a zero velocity task; the command of the first tick then comes from
the objective's manipulability term alone. Prints the largest arm and base joint speed for each setting.

    python scripts/manipulability_term_speed.py
"""

from __future__ import annotations

import numpy as np

from controller import ControllerConfig, MasterSlaveController, VelocityTask, VKCController
from controller.kinematics import RobotKinematics

SETTINGS = {
    "paper, λ = 1": ControllerConfig(manipulability_gain=1.0, manipulability_gain_scaling="paper"),
    "reset, λ = 0.1 (default)": ControllerConfig(manipulability_gain=0.1, manipulability_gain_scaling="reset"),
    "reset, λ = 1": ControllerConfig(manipulability_gain=1.0, manipulability_gain_scaling="reset"),
    "λ = 0": ControllerConfig(manipulability_gain=0.0),
}


def main() -> None:
    kin = RobotKinematics.from_mjcf()
    print(f"{'setting':28s} {'VKC arms':>10s} {'MS arms':>10s} {'MS base':>10s}  [rad/s, m/s]")
    for name, cfg in SETTINGS.items():
        row = []
        for cls in (VKCController, MasterSlaveController):
            c = cls(kin, cfg)
            c.reset(kin.home)
            cmd = c.step(kin.home, VelocityTask(np.zeros(6)), 0.005)
            row.append((float(np.abs(cmd.qdot[3:]).max()), float(np.abs(cmd.qdot[:3]).max())))
        print(f"{name:28s} {row[0][0]:10.4f} {row[1][0]:10.4f} {row[1][1]:10.4f}")


if __name__ == "__main__":
    main()
