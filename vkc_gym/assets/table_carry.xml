<!--
  Table carrying: the PR2 (pr2.xml, the same file Pinocchio loads) holds one end of a table with both
  grippers; a person holds the far end.

  Table: a free body, 1.2 m long (along the robot's x), 0.8 m wide, 0.03 m thick top of 7 kg plus four
  0.5 m legs of 0.75 kg each: 10 kg in all, a light folding table. Its frame is the centre of the top.
  Two vertical handles on the robot's side (table_handle_left/right sites, 0.4 m apart, matching the
  home posture of the grippers), one bar on the far side for the person (table_handle_person site).

  Grasps: `grasp_left` and `grasp_right` weld each gripper palm to the table, stiff (solref 4 ms,
  critically damped) so the grasp is rigid; `person_grip` welds the person's hands (a mocap body) to
  the far handle with a compliant 50 ms time constant, so moving the mocap body pulls the table.
  All three are active from reset; their relative poses (eq_data) are set at reset from the grasp pose
  by vkc_gym.scene, since the values compiled from qpos0 would be wrong.
  Contacts: each table geom (top, four legs) collides with the floor and with every robot geom; the
  handles and the person never collide (the welds hold them). These are listed as explicit <pair>s
  below, with every geom's contype = conaffinity = 0: the same pairs, with the same (default) contact
  parameters, that contype/conaffinity filtering gave before (a table dropped onto the robot and the
  floor makes the same contacts step for step), without MuJoCo's broadphase over the 20 robot bodies,
  which cost about 3 us of a 45 us physics step. In normal operation nothing touches (ncon = 0 over
  20 s of every path family at 1 m/s).
-->
<mujoco model="pr2_table_carry">
  <include file="pr2.xml"/>

  <!-- One constraint island (the welds join the robot and the table): MuJoCo's island decomposition only adds
       gather/scatter work here (measured -2.5 us per step; the same trajectory bitwise). -->
  <option>
    <flag island="disable"/>
  </option>

  <statistic center="0.8 0 0.7" extent="2.5"/>
  <visual>
    <global offwidth="1280" offheight="960" azimuth="135" elevation="-25"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
    <map znear="0.01"/>
  </visual>

  <asset>
    <!-- 0.5 m checker squares (texuniform: repeats per metre), contrast enough to see the base move -->
    <texture name="grid" type="2d" builtin="checker" rgb1="0.46 0.48 0.5" rgb2="0.24 0.26 0.28" width="512" height="512" mark="edge" markrgb="0.6 0.62 0.64"/>
    <material name="floor" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/>
    <material name="wood" rgba="0.72 0.55 0.36 1"/>
    <material name="metal" rgba="0.35 0.36 0.4 1"/>
    <material name="person" rgba="0.2 0.45 0.8 0.6"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="0" conaffinity="0"/>
    <!-- cameras for camera_name / camera_id: a fixed overview of the start, and one beside the table that follows
         it (trackcom: the table's centre of mass at a fixed world offset) -->
    <camera name="overview" pos="0.9 -6 5" xyaxes="1 0 0 0 0.64 0.768"/>

    <body name="table" pos="1.23 0 0.74">
      <freejoint name="table_joint"/>
      <camera name="side" mode="trackcom" pos="0 -4 1.5" xyaxes="1 0 0 0 0.351 0.936"/>
      <geom name="table_top" type="box" size="0.6 0.4 0.015" mass="7" material="wood" contype="0" conaffinity="0"/>
      <geom name="table_leg_1" type="box" size="0.02 0.02 0.25" pos="0.55 0.35 -0.265" mass="0.75" material="metal" contype="0" conaffinity="0"/>
      <geom name="table_leg_2" type="box" size="0.02 0.02 0.25" pos="0.55 -0.35 -0.265" mass="0.75" material="metal" contype="0" conaffinity="0"/>
      <geom name="table_leg_3" type="box" size="0.02 0.02 0.25" pos="-0.55 0.35 -0.265" mass="0.75" material="metal" contype="0" conaffinity="0"/>
      <geom name="table_leg_4" type="box" size="0.02 0.02 0.25" pos="-0.55 -0.35 -0.265" mass="0.75" material="metal" contype="0" conaffinity="0"/>
      <!-- robot-side handles: a stem from the edge and a vertical grip between the fingers -->
      <geom name="handle_left_stem" type="capsule" size="0.012" fromto="-0.6 0.2 0 -0.66 0.2 0" mass="0.05" material="metal" contype="0" conaffinity="0"/>
      <geom name="handle_left_grip" type="capsule" size="0.012" fromto="-0.67 0.2 -0.04 -0.67 0.2 0.04" mass="0.05" material="metal" contype="0" conaffinity="0"/>
      <geom name="handle_right_stem" type="capsule" size="0.012" fromto="-0.6 -0.2 0 -0.66 -0.2 0" mass="0.05" material="metal" contype="0" conaffinity="0"/>
      <geom name="handle_right_grip" type="capsule" size="0.012" fromto="-0.67 -0.2 -0.04 -0.67 -0.2 0.04" mass="0.05" material="metal" contype="0" conaffinity="0"/>
      <geom name="handle_person_bar" type="capsule" size="0.015" fromto="0.64 -0.25 0 0.64 0.25 0" mass="0.1" material="metal" contype="0" conaffinity="0"/>
      <site name="table_handle_left" pos="-0.67 0.2 0" size="0.015" group="4"/>
      <site name="table_handle_right" pos="-0.67 -0.2 0" size="0.015" group="4"/>
      <site name="table_handle_person" pos="0.64 0 0" size="0.015" group="4"/>
      <site name="table_center" pos="0 0 0" size="0.015" group="4"/>
    </body>

    <!-- The person's hands: a mocap body, driven by vkc_gym's walking person. -->
    <body name="person_hands" mocap="true" pos="1.87 0 0.74">
      <geom name="person_hands_geom" type="box" size="0.04 0.2 0.03" material="person" contype="0" conaffinity="0"/>
      <geom name="person_torso" type="capsule" size="0.18" fromto="0.35 0 -0.55 0.35 0 0.6" material="person" contype="0" conaffinity="0"/>
      <geom name="person_head" type="sphere" size="0.12" pos="0.35 0 0.8" material="person" contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <equality>
    <weld name="grasp_left" body1="l_gripper_palm_link" body2="table" solref="0.004 1" solimp="0.95 0.99 0.001"/>
    <weld name="grasp_right" body1="r_gripper_palm_link" body2="table" solref="0.004 1" solimp="0.95 0.99 0.001"/>
    <weld name="person_grip" body1="person_hands" body2="table" solref="0.05 1" solimp="0.9 0.95 0.001"/>
  </equality>

  <contact>
    <!-- the table against the floor and the robot (pr2.xml's 27 geoms) -->
    <pair geom1="table_top" geom2="floor"/>
    <pair geom1="table_top" geom2="base_slab"/>
    <pair geom1="table_top" geom2="base_deck"/>
    <pair geom1="table_top" geom2="base_spine"/>
    <pair geom1="table_top" geom2="caster_fl"/>
    <pair geom1="table_top" geom2="caster_fr"/>
    <pair geom1="table_top" geom2="caster_rl"/>
    <pair geom1="table_top" geom2="caster_rr"/>
    <pair geom1="table_top" geom2="torso_body"/>
    <pair geom1="table_top" geom2="torso_column"/>
    <pair geom1="table_top" geom2="l_shoulder_pan_geom"/>
    <pair geom1="table_top" geom2="l_shoulder_lift_geom"/>
    <pair geom1="table_top" geom2="l_upper_arm_geom"/>
    <pair geom1="table_top" geom2="l_elbow_flex_geom"/>
    <pair geom1="table_top" geom2="l_forearm_geom"/>
    <pair geom1="table_top" geom2="l_wrist_flex_geom"/>
    <pair geom1="table_top" geom2="l_palm_geom"/>
    <pair geom1="table_top" geom2="l_finger_l_geom"/>
    <pair geom1="table_top" geom2="l_finger_r_geom"/>
    <pair geom1="table_top" geom2="r_shoulder_pan_geom"/>
    <pair geom1="table_top" geom2="r_shoulder_lift_geom"/>
    <pair geom1="table_top" geom2="r_upper_arm_geom"/>
    <pair geom1="table_top" geom2="r_elbow_flex_geom"/>
    <pair geom1="table_top" geom2="r_forearm_geom"/>
    <pair geom1="table_top" geom2="r_wrist_flex_geom"/>
    <pair geom1="table_top" geom2="r_palm_geom"/>
    <pair geom1="table_top" geom2="r_finger_l_geom"/>
    <pair geom1="table_top" geom2="r_finger_r_geom"/>
    <pair geom1="table_leg_1" geom2="floor"/>
    <pair geom1="table_leg_1" geom2="base_slab"/>
    <pair geom1="table_leg_1" geom2="base_deck"/>
    <pair geom1="table_leg_1" geom2="base_spine"/>
    <pair geom1="table_leg_1" geom2="caster_fl"/>
    <pair geom1="table_leg_1" geom2="caster_fr"/>
    <pair geom1="table_leg_1" geom2="caster_rl"/>
    <pair geom1="table_leg_1" geom2="caster_rr"/>
    <pair geom1="table_leg_1" geom2="torso_body"/>
    <pair geom1="table_leg_1" geom2="torso_column"/>
    <pair geom1="table_leg_1" geom2="l_shoulder_pan_geom"/>
    <pair geom1="table_leg_1" geom2="l_shoulder_lift_geom"/>
    <pair geom1="table_leg_1" geom2="l_upper_arm_geom"/>
    <pair geom1="table_leg_1" geom2="l_elbow_flex_geom"/>
    <pair geom1="table_leg_1" geom2="l_forearm_geom"/>
    <pair geom1="table_leg_1" geom2="l_wrist_flex_geom"/>
    <pair geom1="table_leg_1" geom2="l_palm_geom"/>
    <pair geom1="table_leg_1" geom2="l_finger_l_geom"/>
    <pair geom1="table_leg_1" geom2="l_finger_r_geom"/>
    <pair geom1="table_leg_1" geom2="r_shoulder_pan_geom"/>
    <pair geom1="table_leg_1" geom2="r_shoulder_lift_geom"/>
    <pair geom1="table_leg_1" geom2="r_upper_arm_geom"/>
    <pair geom1="table_leg_1" geom2="r_elbow_flex_geom"/>
    <pair geom1="table_leg_1" geom2="r_forearm_geom"/>
    <pair geom1="table_leg_1" geom2="r_wrist_flex_geom"/>
    <pair geom1="table_leg_1" geom2="r_palm_geom"/>
    <pair geom1="table_leg_1" geom2="r_finger_l_geom"/>
    <pair geom1="table_leg_1" geom2="r_finger_r_geom"/>
    <pair geom1="table_leg_2" geom2="floor"/>
    <pair geom1="table_leg_2" geom2="base_slab"/>
    <pair geom1="table_leg_2" geom2="base_deck"/>
    <pair geom1="table_leg_2" geom2="base_spine"/>
    <pair geom1="table_leg_2" geom2="caster_fl"/>
    <pair geom1="table_leg_2" geom2="caster_fr"/>
    <pair geom1="table_leg_2" geom2="caster_rl"/>
    <pair geom1="table_leg_2" geom2="caster_rr"/>
    <pair geom1="table_leg_2" geom2="torso_body"/>
    <pair geom1="table_leg_2" geom2="torso_column"/>
    <pair geom1="table_leg_2" geom2="l_shoulder_pan_geom"/>
    <pair geom1="table_leg_2" geom2="l_shoulder_lift_geom"/>
    <pair geom1="table_leg_2" geom2="l_upper_arm_geom"/>
    <pair geom1="table_leg_2" geom2="l_elbow_flex_geom"/>
    <pair geom1="table_leg_2" geom2="l_forearm_geom"/>
    <pair geom1="table_leg_2" geom2="l_wrist_flex_geom"/>
    <pair geom1="table_leg_2" geom2="l_palm_geom"/>
    <pair geom1="table_leg_2" geom2="l_finger_l_geom"/>
    <pair geom1="table_leg_2" geom2="l_finger_r_geom"/>
    <pair geom1="table_leg_2" geom2="r_shoulder_pan_geom"/>
    <pair geom1="table_leg_2" geom2="r_shoulder_lift_geom"/>
    <pair geom1="table_leg_2" geom2="r_upper_arm_geom"/>
    <pair geom1="table_leg_2" geom2="r_elbow_flex_geom"/>
    <pair geom1="table_leg_2" geom2="r_forearm_geom"/>
    <pair geom1="table_leg_2" geom2="r_wrist_flex_geom"/>
    <pair geom1="table_leg_2" geom2="r_palm_geom"/>
    <pair geom1="table_leg_2" geom2="r_finger_l_geom"/>
    <pair geom1="table_leg_2" geom2="r_finger_r_geom"/>
    <pair geom1="table_leg_3" geom2="floor"/>
    <pair geom1="table_leg_3" geom2="base_slab"/>
    <pair geom1="table_leg_3" geom2="base_deck"/>
    <pair geom1="table_leg_3" geom2="base_spine"/>
    <pair geom1="table_leg_3" geom2="caster_fl"/>
    <pair geom1="table_leg_3" geom2="caster_fr"/>
    <pair geom1="table_leg_3" geom2="caster_rl"/>
    <pair geom1="table_leg_3" geom2="caster_rr"/>
    <pair geom1="table_leg_3" geom2="torso_body"/>
    <pair geom1="table_leg_3" geom2="torso_column"/>
    <pair geom1="table_leg_3" geom2="l_shoulder_pan_geom"/>
    <pair geom1="table_leg_3" geom2="l_shoulder_lift_geom"/>
    <pair geom1="table_leg_3" geom2="l_upper_arm_geom"/>
    <pair geom1="table_leg_3" geom2="l_elbow_flex_geom"/>
    <pair geom1="table_leg_3" geom2="l_forearm_geom"/>
    <pair geom1="table_leg_3" geom2="l_wrist_flex_geom"/>
    <pair geom1="table_leg_3" geom2="l_palm_geom"/>
    <pair geom1="table_leg_3" geom2="l_finger_l_geom"/>
    <pair geom1="table_leg_3" geom2="l_finger_r_geom"/>
    <pair geom1="table_leg_3" geom2="r_shoulder_pan_geom"/>
    <pair geom1="table_leg_3" geom2="r_shoulder_lift_geom"/>
    <pair geom1="table_leg_3" geom2="r_upper_arm_geom"/>
    <pair geom1="table_leg_3" geom2="r_elbow_flex_geom"/>
    <pair geom1="table_leg_3" geom2="r_forearm_geom"/>
    <pair geom1="table_leg_3" geom2="r_wrist_flex_geom"/>
    <pair geom1="table_leg_3" geom2="r_palm_geom"/>
    <pair geom1="table_leg_3" geom2="r_finger_l_geom"/>
    <pair geom1="table_leg_3" geom2="r_finger_r_geom"/>
    <pair geom1="table_leg_4" geom2="floor"/>
    <pair geom1="table_leg_4" geom2="base_slab"/>
    <pair geom1="table_leg_4" geom2="base_deck"/>
    <pair geom1="table_leg_4" geom2="base_spine"/>
    <pair geom1="table_leg_4" geom2="caster_fl"/>
    <pair geom1="table_leg_4" geom2="caster_fr"/>
    <pair geom1="table_leg_4" geom2="caster_rl"/>
    <pair geom1="table_leg_4" geom2="caster_rr"/>
    <pair geom1="table_leg_4" geom2="torso_body"/>
    <pair geom1="table_leg_4" geom2="torso_column"/>
    <pair geom1="table_leg_4" geom2="l_shoulder_pan_geom"/>
    <pair geom1="table_leg_4" geom2="l_shoulder_lift_geom"/>
    <pair geom1="table_leg_4" geom2="l_upper_arm_geom"/>
    <pair geom1="table_leg_4" geom2="l_elbow_flex_geom"/>
    <pair geom1="table_leg_4" geom2="l_forearm_geom"/>
    <pair geom1="table_leg_4" geom2="l_wrist_flex_geom"/>
    <pair geom1="table_leg_4" geom2="l_palm_geom"/>
    <pair geom1="table_leg_4" geom2="l_finger_l_geom"/>
    <pair geom1="table_leg_4" geom2="l_finger_r_geom"/>
    <pair geom1="table_leg_4" geom2="r_shoulder_pan_geom"/>
    <pair geom1="table_leg_4" geom2="r_shoulder_lift_geom"/>
    <pair geom1="table_leg_4" geom2="r_upper_arm_geom"/>
    <pair geom1="table_leg_4" geom2="r_elbow_flex_geom"/>
    <pair geom1="table_leg_4" geom2="r_forearm_geom"/>
    <pair geom1="table_leg_4" geom2="r_wrist_flex_geom"/>
    <pair geom1="table_leg_4" geom2="r_palm_geom"/>
    <pair geom1="table_leg_4" geom2="r_finger_l_geom"/>
    <pair geom1="table_leg_4" geom2="r_finger_r_geom"/>
  </contact>
</mujoco>
