"""PAL Robotics' TIAGo++ (``assets/tiago_dual.xml``): the environment data beside its MJCF.

The MJCF holds the robot (built from example-robot-data's ``tiago_dual.urdf`` by
``scripts/build_tiago_dual_mjcf.py``): a differential-drive base, the torso fixed at 0.15 m of lift, two 7-DoF arms
with Hey5 hands, grasp frames ``hand_{left,right}_grasping_frame`` and its nominal posture: grasp frames 0.50 m
ahead of, 0.30 m below and ±0.20 m beside ``torso_lift_link``, i.e. 0.739 m above the floor, hand z axes vertical.
The controller's tool frames ``hand_{left,right}_tool_frame`` are the grasp frames with the right one turned π
about its x axis: the mirrored grasp frames are 180° apart at home, where v's half-way rotation flips by 180°
under any perturbation (that flip made the straight walk of held-out seed 10002 hit the force limit at 1.7 s).

The numbers below, and why:

- Table: the PR2's (``assets/table_carry.xml``: 1.2 × 0.8 m, 10 kg). Its handles are 0.40 m apart and at the top's
  height, which match TIAGo++'s home grasp frames (0.40 m apart, 0.739 m up; the PR2 table's top is at 0.74 m), so
  one table serves both robots. Its weight is within the arms' joint efforts at home: the robot's share, 2.5 kg per
  hand (24.5 N), loads the most loaded joint (arm joint 3) to 0.42 of its effort limit.
- Grasp: a handle is a vertical bar whose axis passes through the grasp frame's origin along its z axis (the Hey5
  fingers close around it); the hand's yaw about the bar is the home posture's, whatever it is.
- Admittance: the PR2's TableCarry ``D`` (``vkc_gym.envs.table_carry.TABLE_CARRY_DAMPING``, the search's best
  constant) and translational ``M`` (``TABLE_CARRY_MASS``). At 0.8 m/s the person pulls with ``D v`` = 5.1 N at ``v``,
  2.6 N per hand along x, which loads arm joint 6 (the most loaded for a horizontal pull) to 0.06 of its effort
  limit at home (the table's inertia and the person's arm add to that in motion).
- Virtual mass: the PR2's 20 kg in translation, 20 kg·m² in rotation (the PR2's 5 kg·m² is below the table's own
  inertia about v: 7.2 kg·m² in yaw and 6.7 in pitch, up to ~16 under the randomised mass and inertia scales; the
  wrist sensors feed that inertia back, ``h ≈ −I α``, as they feed the table's mass back in translation, where M is
  already its randomised maximum). On the tuning seeds (2 per family from ``TUNING_SEED_BASE``, 12 s, randomised
  conditions) the mean J is 42.8 N at 5, 31.2 at 10, 32.5 at 20 and 29.5 at 40 kg·m²; each loses the same one
  episode of ten (sidestep, seed 2000001: 3 ticks of delay, a 1335 N/m arm, a 1.83× table).
- Controller: VKC posture gain 5 /s in TableCarry (the PR2's 20 /s holds the VKC so stiffly that the differential
  base, which cannot move sideways, must turn v with it: at 0.8 m/s, seed 1, default conditions, the s_curve walk
  reaches the 300 N force limit at 38 s, measured with the tool frames above; with the former grasp-frame tool
  frames the turn, s_curve and sidestep walks did at 19, 41 and 12 s; at 5 /s every family completes 60 s), 1 /s
  in LissajousTrace (the PR2's).

``tests/test_robots.py`` checks the static reasons against the model; ``tests/test_tiago_envs.py`` the 60 s walks.
"""

from __future__ import annotations

from pathlib import Path

from vkc_gym.robots.spec import RobotSpec, TableSpec

MODEL_PATH = Path(__file__).resolve().parent.parent / "assets" / "tiago_dual.xml"
#: the environments' scene: TIAGo++ holding the PR2 scene's table (scripts/build_tiago_dual_table_carry.py)
SCENE_PATH = MODEL_PATH.parent / "tiago_dual_table_carry.xml"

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
    admittance_mass=(20.0, 20.0, 20.0, 20.0, 20.0, 20.0),
    admittance_damping=(6.4, 6.4, 6.4, 1.6, 1.6, 1.6),
    table_carry_posture_gain=5.0,
    lissajous_posture_gain=1.0,
    scene_path=SCENE_PATH,
)
