<!--
  The lerobot_lfp play desk: a 7-joint arm with a parallel gripper (8 DOF) at a desk with a sliding
  door, a drawer, a shelf, a rectangular block and three buttons that toggle three lights.

  Self-authored. The arm's kinematic chain (link offsets, joint axes and ranges) follows the published
  Franka Panda kinematics, so its reach is that of a real 7-DOF research arm; all geometry here is
  simple capsules and boxes. World frame: x points from the robot into the desk, z up, the desk top
  is the plane z = 0 and the robot base stands at the origin.

  Collision groups: arm geoms have contype 2 / conaffinity 1 (they touch the world, never each
  other); world geoms have contype 1 / conaffinity 3 (they touch the arm and each other).
-->
<mujoco model="lfp_playground">
  <compiler angle="radian" autolimits="true"/>
  <!-- 12 substeps of 1/360 s make one 30 Hz control period exactly; see PlaygroundEnv.SUBSTEPS. -->
  <option timestep="0.0027777778" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <visual>
    <quality shadowsize="0" offsamples="0" numslices="12" numstacks="6"/>
    <global offwidth="640" offheight="640"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>

  <default>
    <default class="arm">
      <joint armature="0.1" damping="1"/>
      <geom type="capsule" contype="2" conaffinity="1" rgba="0.92 0.92 0.94 1"/>
      <general gaintype="fixed" biastype="affine" ctrllimited="true"/>
      <default class="arm_big">
        <general gainprm="4500" biasprm="0 -4500 -450" forcerange="-87 87"/>
      </default>
      <default class="arm_mid">
        <general gainprm="3500" biasprm="0 -3500 -350" forcerange="-87 87"/>
      </default>
      <default class="arm_wrist">
        <general gainprm="2000" biasprm="0 -2000 -200" forcerange="-12 12"/>
      </default>
      <default class="finger">
        <joint type="slide" range="0 0.04" damping="30" armature="0.01"/>
        <geom type="box" rgba="0.2 0.2 0.22 1" friction="1.2 0.02 0.001" solref="0.004 1" condim="4"/>
        <general gainprm="1000" biasprm="0 -1000 0" forcerange="-25 25" ctrlrange="0 0.04"/>
      </default>
    </default>

    <default class="furniture">
      <geom type="box" contype="1" conaffinity="3" rgba="0.55 0.42 0.30 1" friction="0.8 0.01 0.001"/>
      <default class="cabinet">
        <geom rgba="0.82 0.80 0.74 1"/>
      </default>
      <default class="handle">
        <geom type="capsule" size="0.011" rgba="0.25 0.25 0.28 1" friction="1.2 0.02 0.001"/>
      </default>
      <default class="button_cap">
        <joint type="slide" axis="0 0 1" range="-0.012 0" stiffness="60" springref="0.004" damping="2"
               solreflimit="0.004 1"/>
        <geom type="cylinder" size="0.024 0.008"/>
      </default>
      <default class="lamp">
        <geom type="sphere" size="0.018" contype="0" conaffinity="0"/>
      </default>
    </default>
  </default>

  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.30 0.32 0.35" rgb2="0.26 0.28 0.31"
             width="64" height="64"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="4 4"/>
  </asset>

  <worldbody>
    <light name="top" pos="0.5 0 2.0" dir="0 0 -1" castshadow="false" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="2 2 0.1" material="floor_mat" contype="1" conaffinity="3"/>
    <body name="look_target" pos="0.50 0.02 0.05"/>
    <camera name="static" pos="0.10 -0.85 0.75" mode="targetbody" target="look_target" fovy="50"/>

    <!-- Desk: top surface at z = 0, front edge at x = 0.25. -->
    <body name="desk">
      <geom name="desk_top" class="furniture" pos="0.55 0 -0.02" size="0.30 0.60 0.02"/>
      <geom name="desk_leg_fl" class="furniture" pos="0.28 0.57 -0.40" size="0.02 0.02 0.36"/>
      <geom name="desk_leg_fr" class="furniture" pos="0.28 -0.57 -0.40" size="0.02 0.02 0.36"/>
      <geom name="desk_leg_bl" class="furniture" pos="0.82 0.57 -0.40" size="0.02 0.02 0.36"/>
      <geom name="desk_leg_br" class="furniture" pos="0.82 -0.57 -0.40" size="0.02 0.02 0.36"/>
      <!-- Drawer housing under the desk top (y in [-0.44, -0.16]). -->
      <geom name="drawer_housing_bottom" class="furniture" pos="0.47 -0.30 -0.135" size="0.22 0.14 0.005"/>
      <geom name="drawer_housing_left" class="furniture" pos="0.47 -0.165 -0.09" size="0.22 0.005 0.05"/>
      <geom name="drawer_housing_right" class="furniture" pos="0.47 -0.435 -0.09" size="0.22 0.005 0.05"/>
      <geom name="drawer_housing_back" class="furniture" pos="0.685 -0.30 -0.09" size="0.005 0.14 0.05"/>
    </body>

    <!-- Robot pedestal (visual) and the arm. -->
    <geom name="pedestal" type="cylinder" pos="0 0 -0.38" size="0.09 0.37" rgba="0.3 0.3 0.32 1"
          contype="0" conaffinity="0"/>
    <body name="link0" childclass="arm">
      <geom name="link0_geom" fromto="0 0 0 0 0 0.28" size="0.065"/>
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <joint name="joint1" axis="0 0 1" range="-2.8973 2.8973"/>
        <geom name="link1_geom" type="sphere" size="0.065"/>
        <body name="link2" quat="1 -1 0 0" gravcomp="1">
          <joint name="joint2" axis="0 0 1" range="-1.7628 1.7628"/>
          <geom name="link2_geom" fromto="0 0 0 0 -0.25 0" size="0.055"/>
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0" gravcomp="1">
            <joint name="joint3" axis="0 0 1" range="-2.8973 2.8973"/>
            <geom name="link3_geom" fromto="0 0 0 0.0825 0 0" size="0.05"/>
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0" gravcomp="1">
              <joint name="joint4" axis="0 0 1" range="-3.0718 -0.0698"/>
              <geom name="link4_geom" fromto="0 0 0 -0.0825 0.30 0" size="0.05"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0" gravcomp="1">
                <joint name="joint5" axis="0 0 1" range="-2.8973 2.8973"/>
                <geom name="link5_geom" fromto="0 0 -0.12 0 0 -0.02" size="0.045"/>
                <body name="link6" quat="1 1 0 0" gravcomp="1">
                  <joint name="joint6" axis="0 0 1" range="-0.0175 3.7525"/>
                  <geom name="link6_geom" fromto="0 0 0 0.088 0 0" size="0.045"/>
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0" gravcomp="1">
                    <joint name="joint7" axis="0 0 1" range="-2.8973 2.8973"/>
                    <geom name="link7_geom" fromto="0 0 0 0 0 0.06" size="0.04"/>
                    <body name="hand" pos="0 0 0.107" quat="0.9238795 0 0 -0.3826834" gravcomp="1">
                      <geom name="palm" type="box" pos="0 0 0.03" size="0.025 0.062 0.025"/>
                      <site name="tcp" pos="0 0 0.105" size="0.005" rgba="1 0 0 0.5" group="4"/>
                      <camera name="gripper" pos="0.055 0 0.03" quat="0 0 1 0" fovy="75"/>
                      <body name="left_finger" pos="0 0 0.0584" gravcomp="1">
                        <joint name="finger_left" class="finger" axis="0 1 0"/>
                        <geom name="left_pad" class="finger" pos="0 0.008 0.032" size="0.009 0.008 0.035"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" gravcomp="1">
                        <joint name="finger_right" class="finger" axis="0 -1 0"/>
                        <geom name="right_pad" class="finger" pos="0 -0.008 0.032" size="0.009 0.008 0.035"/>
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

    <!-- Cabinet with a sliding door; its top is the shelf. Spans x [0.55, 0.72], y [0.04, 0.50]. -->
    <body name="cabinet" childclass="cabinet">
      <geom name="cabinet_back" pos="0.71 0.27 0.08" size="0.01 0.23 0.08"/>
      <geom name="cabinet_side_left" pos="0.635 0.05 0.08" size="0.085 0.01 0.08"/>
      <geom name="cabinet_side_right" pos="0.635 0.49 0.08" size="0.085 0.01 0.08"/>
      <geom name="shelf_floor" pos="0.635 0.27 0.15" size="0.085 0.23 0.01"/>
      <geom name="shelf_back_rim" pos="0.715 0.27 0.18" size="0.005 0.23 0.02"/>
      <geom name="shelf_side_rim_left" pos="0.635 0.05 0.18" size="0.085 0.01 0.02"/>
      <geom name="shelf_side_rim_right" pos="0.635 0.49 0.18" size="0.085 0.01 0.02"/>
      <site name="shelf_region" type="box" pos="0.635 0.27 0.18" size="0.085 0.22 0.03" rgba="0 1 0 0.1" group="4"/>
    </body>
    <body name="door" pos="0.545 0.17 0.07">
      <joint name="door" type="slide" axis="0 1 0" range="0 0.19" damping="8" frictionloss="0.5"/>
      <geom name="door_panel" class="cabinet" size="0.005 0.11 0.065" rgba="0.60 0.70 0.80 1"/>
      <geom name="door_handle" class="handle" fromto="-0.04 0 -0.03 -0.04 0 0.04"/>
      <geom name="door_handle_top" class="handle" fromto="-0.04 0 0.04 0 0 0.04" size="0.008"/>
      <geom name="door_handle_bottom" class="handle" fromto="-0.04 0 -0.03 0 0 -0.03" size="0.008"/>
    </body>

    <!-- Drawer under the desk top; opens towards the robot (joint value = distance out). -->
    <body name="drawer" pos="0.47 -0.30 -0.09">
      <joint name="drawer" type="slide" axis="-1 0 0" range="0 0.14" damping="8" frictionloss="0.5"/>
      <geom name="drawer_front" class="furniture" pos="-0.215 0 0" size="0.005 0.125 0.04" rgba="0.45 0.60 0.45 1"/>
      <geom name="drawer_bottom" class="furniture" pos="0 0 -0.035" size="0.21 0.12 0.005" rgba="0.45 0.60 0.45 1"/>
      <geom name="drawer_left" class="furniture" pos="0 0.12 -0.01" size="0.21 0.005 0.025" rgba="0.45 0.60 0.45 1"/>
      <geom name="drawer_right" class="furniture" pos="0 -0.12 -0.01" size="0.21 0.005 0.025" rgba="0.45 0.60 0.45 1"/>
      <geom name="drawer_back" class="furniture" pos="0.205 0 -0.01" size="0.005 0.12 0.025" rgba="0.45 0.60 0.45 1"/>
      <geom name="drawer_handle_arm" class="handle" fromto="-0.22 0 -0.01 -0.265 0 -0.01" size="0.009"/>
      <geom name="drawer_handle" class="handle" fromto="-0.27 0 -0.01 -0.27 0 0.12" size="0.012"/>
    </body>

    <!-- Three spring buttons on the desk (red, green, blue) and the lamps they toggle. -->
    <body name="button_red_base" pos="0.36 -0.30 0.004">
      <geom class="furniture" type="cylinder" size="0.032 0.004" rgba="0.2 0.2 0.2 1"/>
      <body name="button_red" pos="0 0 0.012">
        <joint name="button_red" class="button_cap"/>
        <geom name="button_red_cap" class="button_cap" rgba="0.85 0.15 0.15 1"/>
      </body>
    </body>
    <body name="button_green_base" pos="0.45 -0.30 0.004">
      <geom class="furniture" type="cylinder" size="0.032 0.004" rgba="0.2 0.2 0.2 1"/>
      <body name="button_green" pos="0 0 0.012">
        <joint name="button_green" class="button_cap"/>
        <geom name="button_green_cap" class="button_cap" rgba="0.15 0.75 0.2 1"/>
      </body>
    </body>
    <body name="button_blue_base" pos="0.54 -0.30 0.004">
      <geom class="furniture" type="cylinder" size="0.032 0.004" rgba="0.2 0.2 0.2 1"/>
      <body name="button_blue" pos="0 0 0.012">
        <joint name="button_blue" class="button_cap"/>
        <geom name="button_blue_cap" class="button_cap" rgba="0.15 0.3 0.9 1"/>
      </body>
    </body>
    <body name="lamp_panel" pos="0.70 -0.30 0.07">
      <geom name="lamp_panel" class="cabinet" size="0.015 0.13 0.07"/>
      <geom name="lamp_red" class="lamp" pos="-0.02 0.08 0.03"/>
      <geom name="lamp_green" class="lamp" pos="-0.02 0 0.03"/>
      <geom name="lamp_blue" class="lamp" pos="-0.02 -0.08 0.03"/>
    </body>

    <!-- The block: 4 x 4 x 8 cm, long axis along its local z. -->
    <body name="block" pos="0.40 0.10 0.04">
      <freejoint name="block"/>
      <geom name="block" type="box" size="0.02 0.02 0.04" mass="0.1" rgba="0.95 0.55 0.10 1"
            friction="1.0 0.02 0.001" solref="0.004 1" condim="4" contype="1" conaffinity="3"/>
    </body>
  </worldbody>

  <contact>
    <!-- A pressed cap sinks into its housing and the desk: only the arm and the block push it. -->
    <exclude body1="button_red" body2="button_red_base"/>
    <exclude body1="button_green" body2="button_green_base"/>
    <exclude body1="button_blue" body2="button_blue_base"/>
    <exclude body1="button_red" body2="desk"/>
    <exclude body1="button_green" body2="desk"/>
    <exclude body1="button_blue" body2="desk"/>
    <exclude body1="drawer" body2="desk"/>
  </contact>

  <actuator>
    <general name="joint1" joint="joint1" class="arm_big" ctrlrange="-2.8973 2.8973"/>
    <general name="joint2" joint="joint2" class="arm_big" ctrlrange="-1.7628 1.7628"/>
    <general name="joint3" joint="joint3" class="arm_mid" ctrlrange="-2.8973 2.8973"/>
    <general name="joint4" joint="joint4" class="arm_mid" ctrlrange="-3.0718 -0.0698"/>
    <general name="joint5" joint="joint5" class="arm_wrist" ctrlrange="-2.8973 2.8973"/>
    <general name="joint6" joint="joint6" class="arm_wrist" ctrlrange="-0.0175 3.7525"/>
    <general name="joint7" joint="joint7" class="arm_wrist" ctrlrange="-2.8973 2.8973"/>
    <general name="finger_left" joint="finger_left" class="finger"/>
    <general name="finger_right" joint="finger_right" class="finger"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 -0.3 0 -2.3 0 2.0 0.7854 0.04 0.04  0 0  0 0 0  0.40 0.10 0.04 1 0 0 0"/>
  </keyframe>
</mujoco>
