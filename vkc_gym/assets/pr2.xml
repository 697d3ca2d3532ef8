<!--
  PR2 for whole-body VKC control: holonomic base (x, y, yaw) and two 7-DoF arms.

  This file is the single source of the robot's kinematics and inertia: MuJoCo simulates it and
  Pinocchio (pin.buildModelFromMJCF) computes on it. Every number comes from
  ../shared/docs/pr2-facts.md (PR2/pr2_common pr2_description, source key P):
    joint origins, axes, hard position limits (the joint `range`), masses, COMs and inertias (§2, §4),
    gripper tool frame 0.18 m ahead of wrist_roll_link (§3), velocity limits (§2, §5) as the
    velocity actuators' `ctrlrange`, effort limits as `forcerange`, collision primitives sized from
    the STL extents (§6).
  The torso lift joint is not modelled as a joint: the torso is fixed at TORSO_LIFT_HEIGHT above
  its zero (custom numeric `torso_lift_height`, in metres), so torso_lift_link sits at
  base_link + (-0.05, 0, 0.739675 + 0.2) and base_link at base_footprint + (0, 0, 0.051).
  Units: m, rad, kg, kg m^2, N, N m, s.
  One joint per body, so that Pinocchio keeps every joint a simple 1-DoF joint.
  Arm bodies from shoulder_lift_link outwards have gravcomp="1": the real PR2's arms are spring
  counterbalanced, and velocity servos alone let them sag. shoulder_pan_link has none: its weight is
  vertical and every joint above it (base x, y, yaw, shoulder pan) moves horizontally or turns about a
  vertical axis, so its compensation is exactly zero (tested); dropping it saves two of MuJoCo's
  per-body gravcomp Jacobians per step.
  Collisions: robot geoms have contype=0, conaffinity=0, so MuJoCo's broadphase never looks at them;
  a scene that includes this file lists the robot's contacts explicitly as <contact><pair>
  (table_carry.xml: every robot geom against every table geom). The robot never collides with itself
  (arm primitives of links two steps apart overlap) nor with the floor (the base slides on planar
  joints).
-->
<mujoco model="pr2">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <custom>
    <numeric name="torso_lift_height" data="0.2"/>
    <!-- What the whole-body controller needs to know about this robot (controller/kinematics.py,
         RobotDescription): its joints in controller order (base x, y, yaw, then each arm from shoulder to
         wrist), the base's drive, the base, torso and tool frames. vkc_home_arm_configuration is the
         nominal table-carrying posture of the arms [rad], left arm then right arm: tool frames 0.60 m ahead
         of, 0.25 m below and ±0.20 m beside the torso lift link, grippers level and pointing forward, joints
         away from their limits (found once by an offline IK that also maximised Yoshikawa's measure,
         sqrt det JJ^T = 0.082 per arm; the right arm is the left arm mirrored in the x-z plane). -->
    <text name="vkc_base_joints" data="base_x_joint base_y_joint base_yaw_joint"/>
    <text name="vkc_base_type" data="holonomic"/>
    <text name="vkc_base_frame" data="base_footprint"/>
    <text name="vkc_torso_frame" data="torso_lift_link"/>
    <text name="vkc_left_arm_joints" data="l_shoulder_pan_joint l_shoulder_lift_joint l_upper_arm_roll_joint l_elbow_flex_joint l_forearm_roll_joint l_wrist_flex_joint l_wrist_roll_joint"/>
    <text name="vkc_right_arm_joints" data="r_shoulder_pan_joint r_shoulder_lift_joint r_upper_arm_roll_joint r_elbow_flex_joint r_forearm_roll_joint r_wrist_flex_joint r_wrist_roll_joint"/>
    <text name="vkc_left_tool_frame" data="l_gripper_tool_frame"/>
    <text name="vkc_right_tool_frame" data="r_gripper_tool_frame"/>
    <numeric name="vkc_home_arm_configuration" data="0.699 0.343 2.132 -1.874 -2.503 -1.392 1.159 -0.699 0.343 -2.132 -1.874 2.503 -1.392 -1.159"/>
  </custom>

  <default>
    <default class="pr2">
      <geom contype="0" conaffinity="0" condim="3" density="0" rgba="0.55 0.57 0.6 1"/>
      <site group="4" size="0.01"/>
      <default class="base_joint">
        <joint damping="0" armature="0"/>
      </default>
      <default class="arm_joint">
        <joint damping="0.1" armature="0.02"/>
      </default>
      <default class="dark">
        <geom rgba="0.15 0.15 0.17 1"/>
      </default>
      <default class="light">
        <geom rgba="0.82 0.83 0.85 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_x" childclass="pr2">
      <joint name="base_x_joint" class="base_joint" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>
      <body name="base_y">
        <joint name="base_y_joint" class="base_joint" type="slide" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>
        <body name="base_footprint">
          <joint name="base_yaw_joint" class="base_joint" type="hinge" axis="0 0 1"/>
          <inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>
          <site name="base_footprint_site"/>
          <body name="base_link" pos="0 0 0.051">
            <inertial pos="-0.061 0 0.1465" mass="116.0"
                      fullinertia="5.652232699207 5.669473158652 3.683196351726 -0.009719934438 1.293988226423 -0.007379583694"/>
            <geom name="base_slab" class="dark" type="box" size="0.334 0.334 0.115" pos="0 0 0.115"/>
            <geom name="base_deck" class="light" type="box" size="0.3 0.3 0.0325" pos="0 0 0.2625"/>
            <geom name="base_spine" class="dark" type="box" size="0.135 0.2 0.18" pos="-0.152 0 0.476"/>
            <geom name="caster_fl" class="dark" type="cylinder" size="0.074792 0.017" pos="0.2246 0.2246 -0.0228" zaxis="0 1 0"/>
            <geom name="caster_fr" class="dark" type="cylinder" size="0.074792 0.017" pos="0.2246 -0.2246 -0.0228" zaxis="0 1 0"/>
            <geom name="caster_rl" class="dark" type="cylinder" size="0.074792 0.017" pos="-0.2246 0.2246 -0.0228" zaxis="0 1 0"/>
            <geom name="caster_rr" class="dark" type="cylinder" size="0.074792 0.017" pos="-0.2246 -0.2246 -0.0228" zaxis="0 1 0"/>
            <body name="torso_lift_link" pos="-0.05 0 0.939675">
              <inertial pos="-0.1 0 -0.0885" mass="36.248046"
                        fullinertia="2.771653750257 2.510019507959 0.526432355569 0.004284522609 -0.160418504506 0.029664468704"/>
              <site name="torso_lift_site"/>
              <geom name="torso_body" class="light" type="box" size="0.2 0.264 0.1795" pos="-0.088 0 0.1345"/>
              <geom name="torso_column" class="dark" type="box" size="0.135 0.208 0.2305" pos="-0.152 0 -0.2755"/>

              <!-- ============================ left arm ============================ -->
              <body name="l_shoulder_pan_link" pos="0 0.188 0">
                <joint name="l_shoulder_pan_joint" class="arm_joint" axis="0 0 1" range="-0.7146 2.2854" damping="10"/>
                <inertial pos="-0.001201 0.024513 -0.098231" mass="25.799322"
                          fullinertia="0.86617914248 0.87421714893 0.27353821674 -0.06086507933 -0.12118061183 -0.05886609911"/>
                <geom name="l_shoulder_pan_geom" class="light" type="box" size="0.178 0.127 0.2" pos="0.051 0 -0.16"/>
                <body name="l_shoulder_lift_link" pos="0.1 0 0" gravcomp="1">
                  <joint name="l_shoulder_lift_joint" class="arm_joint" axis="0 1 0" range="-0.5236 1.3963" damping="10"/>
                  <inertial pos="0.02195 -0.02664 -0.03127" mass="2.74988"
                            fullinertia="0.02105584615 0.02127223737 0.01975753814 0.00496704022 -0.00194808955 0.0011042549"/>
                  <geom name="l_shoulder_lift_geom" class="dark" type="sphere" size="0.12"/>
                  <body name="l_upper_arm_roll_link" gravcomp="1">
                    <joint name="l_upper_arm_roll_joint" class="arm_joint" axis="1 0 0" range="-0.8 3.9"/>
                    <inertial pos="0 0 0" mass="0.1" diaginertia="0.01 0.01 0.01"/>
                    <body name="l_upper_arm_link" gravcomp="1">
                      <inertial pos="0.21405 0.01658 -0.00057" mass="6.01769"
                                fullinertia="0.01530603856 0.07473694455 0.07601594191 -0.00339324862 0.00060765455 -0.00019953729"/>
                      <geom name="l_upper_arm_geom" class="light" type="capsule" size="0.09" fromto="0.1 0 0 0.39 0 0"/>
                      <body name="l_elbow_flex_link" pos="0.4 0 0" gravcomp="1">
                        <joint name="l_elbow_flex_joint" class="arm_joint" axis="0 1 0" range="-2.3213 0" damping="1"/>
                        <inertial pos="0.01014 0.00032 -0.01211" mass="1.90327"
                                  fullinertia="0.00346541989 0.00441606455 0.00359156824 0.00004066825 0.00043171614 -0.00003968914"/>
                        <geom name="l_elbow_flex_geom" class="dark" type="sphere" size="0.075"/>
                        <body name="l_forearm_roll_link" gravcomp="1">
                          <joint name="l_forearm_roll_joint" class="arm_joint" axis="1 0 0" limited="false"/>
                          <inertial pos="0 0 0" mass="0.1" diaginertia="0.01 0.01 0.01"/>
                          <body name="l_forearm_link" gravcomp="1">
                            <inertial pos="0.18791 -0.00017 -0.00912" mass="2.57968"
                                      fullinertia="0.00364857222 0.01507736897 0.01659310749 0.00005215877 0.00071534842 -0.0000131077"/>
                            <geom name="l_forearm_geom" class="light" type="capsule" size="0.065" fromto="0.1 0 0 0.27 0 0"/>
                            <body name="l_wrist_flex_link" pos="0.321 0 0" gravcomp="1">
                              <joint name="l_wrist_flex_joint" class="arm_joint" axis="0 1 0" range="-2.18 0"/>
                              <inertial pos="-0.00157 0 -0.00075" mass="0.61402"
                                        fullinertia="0.00065165722 0.00019824443 0.00064450498 0.00000028864 0.00000303477 -0.00000022645"/>
                              <geom name="l_wrist_flex_geom" class="dark" type="sphere" size="0.04"/>
                              <body name="l_wrist_roll_link" gravcomp="1">
                                <joint name="l_wrist_roll_joint" class="arm_joint" axis="1 0 0" limited="false"/>
                                <inertial pos="0 0 0" mass="0.1" diaginertia="0.01 0.01 0.01"/>
                                <body name="l_gripper_palm_link" gravcomp="1">
                                  <inertial pos="0.06623 0.00053 -0.00119" mass="0.58007"
                                            fullinertia="0.00035223921 0.00067741312 0.00086563316 -0.00001580476 -0.0000009175 -0.00000059554"/>
                                  <site name="l_wrist_ft_site"/>
                                  <geom name="l_palm_geom" class="dark" type="box" size="0.048 0.05 0.024" pos="0.077 0 0"/>
                                  <geom name="l_finger_l_geom" class="light" type="box" size="0.037 0.008 0.012" pos="0.162 0.04 0"/>
                                  <geom name="l_finger_r_geom" class="light" type="box" size="0.037 0.008 0.012" pos="0.162 -0.04 0"/>
                                  <site name="l_gripper_tool_frame" pos="0.18 0 0"/>
                                </body>
                              </body>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>

              <!-- ============================ right arm =========================== -->
              <body name="r_shoulder_pan_link" pos="0 -0.188 0">
                <joint name="r_shoulder_pan_joint" class="arm_joint" axis="0 0 1" range="-2.2854 0.7146" damping="10"/>
                <inertial pos="-0.001201 0.024513 -0.098231" mass="25.799322"
                          fullinertia="0.86617914248 0.87421714893 0.27353821674 -0.06086507933 -0.12118061183 -0.05886609911"/>
                <geom name="r_shoulder_pan_geom" class="light" type="box" size="0.178 0.127 0.2" pos="0.051 0 -0.16"/>
                <body name="r_shoulder_lift_link" pos="0.1 0 0" gravcomp="1">
                  <joint name="r_shoulder_lift_joint" class="arm_joint" axis="0 1 0" range="-0.5236 1.3963" damping="10"/>
                  <inertial pos="0.02195 -0.02664 -0.03127" mass="2.74988"
                            fullinertia="0.02105584615 0.02127223737 0.01975753814 0.00496704022 -0.00194808955 0.0011042549"/>
                  <geom name="r_shoulder_lift_geom" class="dark" type="sphere" size="0.12"/>
                  <body name="r_upper_arm_roll_link" gravcomp="1">
                    <joint name="r_upper_arm_roll_joint" class="arm_joint" axis="1 0 0" range="-3.9 0.8"/>
                    <inertial pos="0 0 0" mass="0.1" diaginertia="0.01 0.01 0.01"/>
                    <body name="r_upper_arm_link" gravcomp="1">
                      <inertial pos="0.21398 -0.01621 -0.0002" mass="6.01769"
                                fullinertia="0.01537748957 0.0747367044 0.07608763307 0.00375711247 -0.00070852914 -0.0001793645"/>
                      <geom name="r_upper_arm_geom" class="light" type="capsule" size="0.09" fromto="0.1 0 0 0.39 0 0"/>
                      <body name="r_elbow_flex_link" pos="0.4 0 0" gravcomp="1">
                        <joint name="r_elbow_flex_joint" class="arm_joint" axis="0 1 0" range="-2.3213 0" damping="1"/>
                        <inertial pos="0.01014 0.00032 -0.01211" mass="1.90327"
                                  fullinertia="0.00346541989 0.00441606455 0.00359156824 0.00004066825 0.00043171614 -0.00003968914"/>
                        <geom name="r_elbow_flex_geom" class="dark" type="sphere" size="0.075"/>
                        <body name="r_forearm_roll_link" gravcomp="1">
                          <joint name="r_forearm_roll_joint" class="arm_joint" axis="1 0 0" limited="false"/>
                          <inertial pos="0 0 0" mass="0.1" diaginertia="0.01 0.01 0.01"/>
                          <body name="r_forearm_link" gravcomp="1">
                            <inertial pos="0.18791 -0.00017 -0.00912" mass="2.57968"
                                      fullinertia="0.00364857222 0.01507736897 0.01659310749 0.00005215877 0.00071534842 -0.0000131077"/>
                            <geom name="r_forearm_geom" class="light" type="capsule" size="0.065" fromto="0.1 0 0 0.27 0 0"/>
                            <body name="r_wrist_flex_link" pos="0.321 0 0" gravcomp="1">
                              <joint name="r_wrist_flex_joint" class="arm_joint" axis="0 1 0" range="-2.18 0"/>
                              <inertial pos="-0.00157 0 -0.00075" mass="0.61402"
                                        fullinertia="0.00065165722 0.00019824443 0.00064450498 0.00000028864 0.00000303477 -0.00000022645"/>
                              <geom name="r_wrist_flex_geom" class="dark" type="sphere" size="0.04"/>
                              <body name="r_wrist_roll_link" gravcomp="1">
                                <joint name="r_wrist_roll_joint" class="arm_joint" axis="1 0 0" limited="false"/>
                                <inertial pos="0 0 0" mass="0.1" diaginertia="0.01 0.01 0.01"/>
                                <body name="r_gripper_palm_link" gravcomp="1">
                                  <inertial pos="0.06623 0.00053 -0.00119" mass="0.58007"
                                            fullinertia="0.00035223921 0.00067741312 0.00086563316 -0.00001580476 -0.0000009175 -0.00000059554"/>
                                  <site name="r_wrist_ft_site"/>
                                  <geom name="r_palm_geom" class="dark" type="box" size="0.048 0.05 0.024" pos="0.077 0 0"/>
                                  <geom name="r_finger_l_geom" class="light" type="box" size="0.037 0.008 0.012" pos="0.162 0.04 0"/>
                                  <geom name="r_finger_r_geom" class="light" type="box" size="0.037 0.008 0.012" pos="0.162 -0.04 0"/>
                                  <site name="r_gripper_tool_frame" pos="0.18 0 0"/>
                                </body>
                              </body>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Velocity servos on all 17 joints. ctrlrange = velocity limit (m/s, rad/s): base 1.0 m/s and
       2.0 rad/s (§5, source C); arms 0.6 x the alpha-tested limits (§2). forcerange = effort limit. -->
  <actuator>
    <velocity name="base_x_vel" joint="base_x_joint" kv="20000" ctrlrange="-1.0 1.0"/>
    <velocity name="base_y_vel" joint="base_y_joint" kv="20000" ctrlrange="-1.0 1.0"/>
    <velocity name="base_yaw_vel" joint="base_yaw_joint" kv="5000" ctrlrange="-2.0 2.0"/>
    <velocity name="l_shoulder_pan_vel" joint="l_shoulder_pan_joint" kv="1000" ctrlrange="-2.088 2.088" forcerange="-30 30"/>
    <velocity name="l_shoulder_lift_vel" joint="l_shoulder_lift_joint" kv="1000" ctrlrange="-2.082 2.082" forcerange="-30 30"/>
    <velocity name="l_upper_arm_roll_vel" joint="l_upper_arm_roll_joint" kv="300" ctrlrange="-3.27 3.27" forcerange="-30 30"/>
    <velocity name="l_elbow_flex_vel" joint="l_elbow_flex_joint" kv="300" ctrlrange="-3.3 3.3" forcerange="-30 30"/>
    <velocity name="l_forearm_roll_vel" joint="l_forearm_roll_joint" kv="100" ctrlrange="-3.6 3.6" forcerange="-30 30"/>
    <velocity name="l_wrist_flex_vel" joint="l_wrist_flex_joint" kv="100" ctrlrange="-3.078 3.078" forcerange="-10 10"/>
    <velocity name="l_wrist_roll_vel" joint="l_wrist_roll_joint" kv="100" ctrlrange="-3.6 3.6" forcerange="-10 10"/>
    <velocity name="r_shoulder_pan_vel" joint="r_shoulder_pan_joint" kv="1000" ctrlrange="-2.088 2.088" forcerange="-30 30"/>
    <velocity name="r_shoulder_lift_vel" joint="r_shoulder_lift_joint" kv="1000" ctrlrange="-2.082 2.082" forcerange="-30 30"/>
    <velocity name="r_upper_arm_roll_vel" joint="r_upper_arm_roll_joint" kv="300" ctrlrange="-3.27 3.27" forcerange="-30 30"/>
    <velocity name="r_elbow_flex_vel" joint="r_elbow_flex_joint" kv="300" ctrlrange="-3.3 3.3" forcerange="-30 30"/>
    <velocity name="r_forearm_roll_vel" joint="r_forearm_roll_joint" kv="100" ctrlrange="-3.6 3.6" forcerange="-30 30"/>
    <velocity name="r_wrist_flex_vel" joint="r_wrist_flex_joint" kv="100" ctrlrange="-3.078 3.078" forcerange="-10 10"/>
    <velocity name="r_wrist_roll_vel" joint="r_wrist_roll_joint" kv="100" ctrlrange="-3.6 3.6" forcerange="-10 10"/>
  </actuator>

  <!-- Wrist force/torque sensors: the wrench that wrist_roll_link exerts on the gripper subtree,
       measured at the palm origin, expressed in the palm (= wrist_roll_link) frame. -->
  <sensor>
    <force name="l_wrist_force" site="l_wrist_ft_site"/>
    <torque name="l_wrist_torque" site="l_wrist_ft_site"/>
    <force name="r_wrist_force" site="r_wrist_ft_site"/>
    <torque name="r_wrist_torque" site="r_wrist_ft_site"/>
  </sensor>
</mujoco>
