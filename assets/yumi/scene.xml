<mujoco model="abb_yumi scene">
  <!-- The YuMi on a table: the robot's base frame is the world origin, on the table top
       (z = 0); the work area is 0.35 - 0.45 m in front of the base, 0.1 - 0.2 m above the
       table. -->
  <include file="yumi.xml"/>

  <option timestep="0.002" cone="elliptic" impratio="30" integrator="implicitfast"/>

  <statistic center="0.3 0 0.2" extent="0.9" meansize="0.05"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="150" elevation="-25" offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
    <material name="table" rgba="0.55 0.42 0.3 1" specular="0.1"/>
    <material name="table_leg" rgba="0.3 0.3 0.32 1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0.3 0 1.6" dir="0 0 -1" directional="false" diffuse="0.5 0.5 0.5" castshadow="true"/>
    <light name="front" pos="1.5 -0.8 1.2" dir="-0.75 0.4 -0.5" diffuse="0.35 0.35 0.35" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.75" material="groundplane"/>
    <!-- Table top 1.0 x 1.2 x 0.04 m, top surface at z = 0 (the robot stands on it). -->
    <geom name="table" type="box" size="0.5 0.6 0.02" pos="0.25 0 -0.02" material="table"
      friction="0.6 0.005 0.0001"/>
    <geom name="table_leg_1" type="box" size="0.025 0.025 0.355" pos="0.7 0.55 -0.395" material="table_leg" contype="0" conaffinity="0"/>
    <geom name="table_leg_2" type="box" size="0.025 0.025 0.355" pos="0.7 -0.55 -0.395" material="table_leg" contype="0" conaffinity="0"/>
    <geom name="table_leg_3" type="box" size="0.025 0.025 0.355" pos="-0.2 0.55 -0.395" material="table_leg" contype="0" conaffinity="0"/>
    <geom name="table_leg_4" type="box" size="0.025 0.025 0.355" pos="-0.2 -0.55 -0.395" material="table_leg" contype="0" conaffinity="0"/>
    <camera name="overview" pos="1.3 -0.8 0.8" xyaxes="0.5952 0.8036 0 -0.3366 0.2493 0.9080" fovy="45"/>
    <camera name="grasp" pos="0.88 0 0.4" xyaxes="0.0000 1.0000 0 -0.5171 0.0000 0.8559" fovy="45"/>
  </worldbody>

  <keyframe>
    <!-- qpos: left joint 1, 2, 7, 3, 4, 5, 6, left finger_r, finger_l, then the same for the
         right arm; ctrl: left joints, left gripper width, right joints, right gripper width. -->
    <key name="home"
      qpos="-0.9101 -0.4896 1.4248 0.5834 -0.3153 0.2753 -0.6966 0.02 0.02
            0.9064 -0.4895 -1.4251 0.5834 0.315 0.2752 0.6969 0.02 0.02"
      ctrl="-0.9101 -0.4896 1.4248 0.5834 -0.3153 0.2753 -0.6966 0.04
            0.9064 -0.4895 -1.4251 0.5834 0.315 0.2752 0.6969 0.04"/>
  </keyframe>
</mujoco>
