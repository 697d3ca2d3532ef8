"""PAL Robotics' TIAGo++ (``assets/tiago_dual.xml``): the environment data beside its MJCF.

The MJCF holds the robot (built from example-robot-data's ``tiago_dual.urdf`` by
``scripts/build_tiago_dual_mjcf.py``): a differential-drive base, the torso fixed at 0.15 m of lift, two 7-DoF arms
with Hey5 hands, grasp frames ``hand_{left,right}_grasping_frame`` and its nominal posture: grasp frames 0.50 m
ahead of, 0.30 m below and ±0.20 m beside ``torso_lift_link``, i.e. 0.739 m above the floor, hand z axes vertical.

The numbers below, and why:

- Table: the PR2's (``assets/table_carry.xml``: 1.2 × 0.8 m, 10 kg). Its handles are 0.40 m apart and at the top's
  height, which match TIAGo++'s home grasp frames (0.40 m apart, 0.739 m up; the PR2 table's top is at 0.74 m), so
  one table serves both robots. Its weight is within the arms' joint efforts at home: the robot's share, 2.5 kg per
  hand (24.5 N), loads the most loaded joint (arm joint 3) to 0.42 of its effort limit.
- Grasp: a handle is a vertical bar whose axis passes through the grasp frame's origin along its z axis (the Hey5
  fingers close around it); the hand's yaw about the bar is the home posture's, whatever it is.
- Admittance: the PR2's ``D`` and ``M``. At 0.8 m/s the person pulls with ``D v`` = 32 N at ``v``, 16 N per hand
  along x, which loads arm joint 6 (the most loaded for a horizontal pull) to 0.38 of its effort limit at home.
- Controller: the PR2 environments' VKC posture gains (TableCarry 20 /s, LissajousTrace 1 /s).

These are starting values with the static reasons above, not yet tuned in simulation for TIAGo++ (that belongs to
the environments' work on this robot); ``tests/test_robots.py`` checks the reasons against the model.
"""

from __future__ import annotations

from pathlib import Path

from vkc_gym.robots.spec import RobotSpec, TableSpec

MODEL_PATH = Path(__file__).resolve().parent.parent / "assets" / "tiago_dual.xml"

TABLE = TableSpec(
    length=1.2,
    width=0.8,
    top_thickness=0.03,
    top_mass=7.0,
    leg_length=0.5,
    leg_mass=0.75,
    handle_separation=0.40,
)

SPEC = RobotSpec(
    name="tiago_dual",
    model_path=MODEL_PATH,
    ft_sites=("wrist_left_ft_site", "wrist_right_ft_site"),
    ft_sensors=(("wrist_left_force", "wrist_left_torque"), ("wrist_right_force", "wrist_right_torque")),
    table=TABLE,
    grasp_offset_tool=(0.0, 0.0, 0.0),
    admittance_mass=(20.0, 20.0, 20.0, 5.0, 5.0, 5.0),
    admittance_damping=(40.0, 40.0, 40.0, 10.0, 10.0, 10.0),
    table_carry_posture_gain=20.0,
    lissajous_posture_gain=1.0,
)
