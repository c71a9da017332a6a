<!--
  ABB IRB 120-3/0.58 as data. Kinematics, limits, speeds and link masses are those of the reference
  table (shared reference section 4, from ROS-Industrial abb_irb120_support irb120_3_58); the shapes are
  primitives drawn here to give the silhouette. Every number's derivation is in README.md beside this file.
-->
<mujoco model="irb120">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast"/>

  <custom>
    <!-- Maximum joint speeds, rad/s, axes 1..6 (README step 4). MJCF has no joint speed field. -->
    <numeric name="irb120/max_joint_speed" data="4.36332 4.36332 4.36332 5.58505 5.58505 7.33038"/>
  </custom>

  <default>
    <default class="irb120">
      <joint damping="0" armature="0.02"/>
      <geom type="capsule" contype="0" conaffinity="0" rgba="0.94 0.94 0.92 1" group="2"/>
      <!-- Position servos, critically damped; kp per axis gives a natural frequency of 500 rad/s, a ramp-following
           lag of 2/500 s = 4 ms (README step 6). -->
      <position dampratio="1"/>
      <default class="irb120/main_axis">
        <joint armature="0.2"/>
      </default>
      <default class="irb120/accent">
        <geom rgba="0.25 0.25 0.27 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" childclass="irb120" gravcomp="1">
      <inertial pos="-0.04 0 0.05" mass="6.215" diaginertia="0.0247 0.0306 0.0325"/>
      <geom name="base_plinth" type="box" size="0.09 0.09 0.035" pos="-0.02 0 0.035"/>
      <geom name="base_drum" type="cylinder" size="0.085 0.045" pos="0 0 0.115"/>

      <body name="link_1" gravcomp="1">
        <inertial pos="0 0 0.23" mass="3.067" diaginertia="0.0142 0.0142 0.0104"/>
        <joint name="joint_1" class="irb120/main_axis" axis="0 0 1" range="-2.87979 2.87979"/>
        <geom name="link_1_column" type="cylinder" size="0.075 0.06" pos="0 0 0.22"/>
        <geom name="link_1_shoulder" type="cylinder" size="0.06 0.075" pos="0 0 0.29" zaxis="0 1 0"/>

        <body name="link_2" gravcomp="1" pos="0 0 0.290">
          <inertial pos="0 0 0.135" mass="3.909" diaginertia="0.0287 0.0297 0.0050"/>
          <joint name="joint_2" class="irb120/main_axis" axis="0 1 0" range="-1.91986 1.91986"/>
          <geom name="link_2_arm" type="box" size="0.035 0.055 0.135" pos="0 0.0 0.135"/>

          <body name="link_3" gravcomp="1" pos="0 0 0.270">
            <inertial pos="0.03 0 0.06" mass="2.944" diaginertia="0.0064 0.0080 0.0064"/>
            <joint name="joint_3" class="irb120/main_axis" axis="0 1 0" range="-1.91986 1.22173"/>
            <geom name="link_3_elbow" type="cylinder" size="0.055 0.07" zaxis="0 1 0"/>
            <geom name="link_3_housing" type="box" size="0.06 0.05 0.045" pos="0.02 0 0.07"/>

            <body name="link_4" gravcomp="1" pos="0 0 0.070">
              <inertial pos="0.15 0 0" mass="1.328" diaginertia="0.0008 0.0105 0.0105"/>
              <joint name="joint_4" axis="1 0 0" range="-2.79253 2.79253"/>
              <geom name="link_4_forearm" type="cylinder" size="0.04 0.11" pos="0.17 0 0" zaxis="1 0 0"/>

              <body name="link_5" gravcomp="1" pos="0.302 0 0">
                <inertial pos="0.01 0 0" mass="0.546" diaginertia="0.0004 0.0004 0.0003"/>
                <joint name="joint_5" axis="0 1 0" range="-2.094395 2.094395"/>
                <geom name="link_5_wrist" type="cylinder" size="0.032 0.04" zaxis="0 1 0"/>

                <body name="link_6" gravcomp="1" pos="0.072 0 0">
                  <inertial pos="-0.005 0 0" mass="0.137" diaginertia="0.00004 0.00003 0.00003"/>
                  <joint name="joint_6" axis="1 0 0" range="-6.98132 6.98132"/>
                  <geom name="link_6_flange" class="irb120/accent" type="cylinder" size="0.02 0.005"
                        pos="-0.005 0 0" zaxis="1 0 0"/>
                  <!-- tool0: the flange turned by pitch pi/2, so that its z axis is the flange normal. -->
                  <site name="tool0" quat="0.7071067811865476 0 0.7071067811865476 0" size="0.005"
                        rgba="1 0.2 0.2 1" group="3"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="servo_1" class="irb120" kp="87000" joint="joint_1" ctrlrange="-2.87979 2.87979"/>
    <position name="servo_2" class="irb120" kp="231000" joint="joint_2" ctrlrange="-1.91986 1.91986"/>
    <position name="servo_3" class="irb120" kp="84000" joint="joint_3" ctrlrange="-1.91986 1.22173"/>
    <position name="servo_4" class="irb120" kp="5450" joint="joint_4" ctrlrange="-2.79253 2.79253"/>
    <position name="servo_5" class="irb120" kp="5270" joint="joint_5" ctrlrange="-2.094395 2.094395"/>
    <position name="servo_6" class="irb120" kp="5010" joint="joint_6" ctrlrange="-6.98132 6.98132"/>
  </actuator>

  <keyframe>
    <!-- pHome of the thesis's RAPID program (README step 7). -->
    <key name="pHome" qpos="-1.0511856959 0.0372526128 0.1363677781 0.0001622365 1.3960249144 0.9375421358"
         ctrl="-1.0511856959 0.0372526128 0.1363677781 0.0001622365 1.3960249144 0.9375421358"/>
  </keyframe>
</mujoco>
