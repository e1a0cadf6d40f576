<mujoco model="abb_yumi">
  <!--
    ABB YuMi (IRB 14000) with two Smart grippers, written for dmg-gym.
    Kinematics: yumi_description joint table (see README.md); every joint rotates about its
    local z; frame orientations are quaternions (w x y z) converted from the table's
    fixed-axis rpy, R = Rz(yaw) Ry(pitch) Rx(roll). Names carry left/ and right/ prefixes.
    Collision filtering (contype/conaffinity bits): 1 = world and objects, 2 = left arm,
    4 = right arm, 8 = torso. An arm collides with objects, the table, the floor and the other
    arm, never with itself or the torso; the torso collides with objects only.
  -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="yumi">
      <joint axis="0 0 1" armature="0.1" damping="1"/>
      <site group="4"/>
      <default class="shoulder">
        <joint/>
        <position kp="400" kv="40" forcerange="-40 40"/>
      </default>
      <default class="wrist">
        <position kp="200" kv="15" forcerange="-15 15"/>
      </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"/>
        <default class="finger_visual">
          <geom type="box" size="0.003 0.01 0.02" pos="-0.007 0.0065 0.0095" material="yumi_dark"/>
        </default>
        <default class="fingertip_visual">
          <geom type="sphere" size="0.004" pos="-0.004 0.0065 0.0235" material="yumi_fingertip"/>
        </default>
      </default>
      <default class="collision">
        <geom type="capsule" group="3" rgba="0.3 0.55 0.85 0.5"/>
      </default>
      <!-- Finger: slide joint (q = half the opening), collision box 6 x 20 x 40 mm (the
           40 mm finger of the paper), and the gripper servo on the opening tendon.
           Owned by the grasp-physics work (H4) after the first "YuMi model:" commit. -->
      <default class="finger">
        <joint type="slide" axis="-1 0 0" range="0 0.025" armature="0.02" damping="10"/>
        <geom type="box" group="3" size="0.003 0.01 0.02" pos="-0.007 0.0065 0.0095" mass="0.02"
          condim="3" friction="0.8 0.005 0.0001" rgba="0.3 0.55 0.85 0.5"/>
        <position kp="2000" kv="10" ctrlrange="0 0.05" forcerange="-20 20"/>
      </default>
      <!-- Fingertip: hemisphere (sphere half out of the finger's inner face), r = 4 mm, whose
           innermost point lies on the finger joint's x = 0 plane, so the gap between the two
           fingertips equals the opening q_r + q_l. condim 4: torsional friction. -->
      <default class="fingertip">
        <geom type="sphere" group="3" size="0.004" pos="-0.004 0.0065 0.0235" mass="0.002"
          condim="4" friction="1 0.005 0.0001" solref="0.004 1" solimp="0.99 0.999 0.001"
          priority="1" rgba="0.9 0.45 0.1 0.5"/>
      </default>
      <default class="tcp">
        <site type="sphere" size="0.004" rgba="0.9 0.1 0.1 1"/>
      </default>
      <!-- Wrist camera (gripper base frame): 50 mm out of the base's -y face, 75 mm up the
           approach axis, aimed at the point 18 mm beyond the TCP on the approach axis (the
           held object); image x = closing axis, image up away from the gripper. -->
      <default class="wrist_cam">
        <camera pos="0 -0.05 0.075" xyaxes="1 0 0 0 -0.707106781187 0.707106781187" fovy="70"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="yumi_white" rgba="0.88 0.88 0.87 1" specular="0.3" shininess="0.4"/>
    <material name="yumi_grey" rgba="0.62 0.63 0.65 1" specular="0.3" shininess="0.4"/>
    <material name="yumi_dark" rgba="0.22 0.22 0.24 1" specular="0.2" shininess="0.3"/>
    <material name="yumi_fingertip" rgba="0.85 0.45 0.12 1"/>
  </asset>

  <worldbody>
    <body name="yumi_base" childclass="yumi">
      <!-- Torso (27.77 kg): base plate, body, chest, head (top at 0.57 m), shoulder mounts. -->
      <geom name="yumi_base_collision" class="collision" contype="8" conaffinity="1" type="box" size="0.2 0.25 0.03" pos="-0.03 0 0.03" mass="10"/>
      <geom name="yumi_body_collision" class="collision" contype="8" conaffinity="1" type="box" size="0.15 0.2 0.09" pos="-0.08 0 0.15" mass="10"/>
      <geom name="yumi_chest_collision" class="collision" contype="8" conaffinity="1" type="box" size="0.12 0.14 0.07" pos="-0.075 0 0.31" mass="5"/>
      <geom name="yumi_head_collision" class="collision" contype="8" conaffinity="1" type="box" size="0.075 0.05 0.095" pos="-0.06 0 0.475" mass="2.77"/>
      <geom class="visual" type="box" material="yumi_grey" size="0.2 0.25 0.03" pos="-0.03 0 0.03"/>
      <geom class="visual" type="box" material="yumi_white" size="0.15 0.2 0.09" pos="-0.08 0 0.15"/>
      <geom class="visual" type="box" material="yumi_white" size="0.12 0.14 0.07" pos="-0.075 0 0.31"/>
      <geom class="visual" type="box" material="yumi_white" size="0.075 0.05 0.095" pos="-0.06 0 0.475"/>
      <geom class="visual" type="cylinder" material="yumi_grey" size="0.05" fromto="-0.01156 0.04514 0.37734 0.05029 0.07113 0.41304"/>
      <geom class="visual" type="cylinder" material="yumi_grey" size="0.05" fromto="-0.01155 -0.04513 0.37733 0.05029 -0.07113 0.41304"/>
      <body name="left/link_1" pos="0.05355 0.0725 0.41492" quat="0.217632359819 0.408480280107 0.313436734369 0.829178768585" gravcomp="1">
        <joint name="left/joint_1" class="shoulder" range="-2.94088 2.94088"/>
        <geom name="left/link_1_collision" class="collision" contype="2" conaffinity="5" size="0.042" fromto="0 0 0 0.03 0 0.1" mass="1.2"/>
        <geom class="visual" material="yumi_white" size="0.042" fromto="0 0 0 0.03 0 0.1"/>
        <geom class="visual" type="cylinder" material="yumi_grey" size="0.045 0.0336"/>
        <body name="left/link_2" pos="0.03 0 0.1" quat="0.707105482511 0.707108079859 0 0" gravcomp="1">
          <joint name="left/joint_2" class="shoulder" range="-2.50455 0.75922"/>
          <geom name="left/link_2_collision" class="collision" contype="2" conaffinity="5" size="0.04" fromto="0 0 0 -0.03 0.17283 0" mass="1.1"/>
          <geom class="visual" material="yumi_white" size="0.04" fromto="0 0 0 -0.03 0.17283 0"/>
          <geom class="visual" type="cylinder" material="yumi_grey" size="0.043 0.0320"/>
          <body name="left/link_3" pos="-0.03 0.17283 0" quat="0.707105482511 -0.707108079859 0 0" gravcomp="1">
            <joint name="left/joint_7" class="shoulder" range="-2.94088 2.94088"/>
            <geom name="left/link_3_collision" class="collision" contype="2" conaffinity="5" size="0.036" fromto="0 0 0 -0.04188 0 0.07873" mass="0.9"/>
            <geom class="visual" material="yumi_white" size="0.036" fromto="0 0 0 -0.04188 0 0.07873"/>
            <geom class="visual" type="cylinder" material="yumi_grey" size="0.039 0.0288"/>
            <body name="left/link_4" pos="-0.04188 0 0.07873" quat="0.499998163397 0.499999999997 -0.499999999997 0.500001836603" gravcomp="1">
              <joint name="left/joint_3" class="shoulder" range="-2.15548 1.39626"/>
              <geom name="left/link_4_collision" class="collision" contype="2" conaffinity="5" size="0.034" fromto="0 0 0 0.0405 0.16461 0" mass="0.8"/>
              <geom class="visual" material="yumi_white" size="0.034" fromto="0 0 0 0.0405 0.16461 0"/>
              <geom class="visual" type="cylinder" material="yumi_grey" size="0.037 0.0272"/>
              <body name="left/link_5" pos="0.0405 0.16461 0" quat="0.707105482511 -0.707108079859 0 0" gravcomp="1">
                <joint name="left/joint_4" class="wrist" range="-5.06145 5.06145"/>
                <geom name="left/link_5_collision" class="collision" contype="2" conaffinity="5" size="0.03" fromto="0 0 0 -0.027 0 0.10039" mass="0.5"/>
                <geom class="visual" material="yumi_white" size="0.03" fromto="0 0 0 -0.027 0 0.10039"/>
                <geom class="visual" type="cylinder" material="yumi_grey" size="0.033 0.0240"/>
                <body name="left/link_6" pos="-0.027 0 0.10039" quat="0.707105482511 0.707108079859 0 0" gravcomp="1">
                  <joint name="left/joint_5" class="wrist" range="-1.53589 2.40855"/>
                  <geom name="left/link_6_collision" class="collision" contype="2" conaffinity="5" size="0.028" fromto="0 0 0 0.027 0.029 0" mass="0.3"/>
                  <geom class="visual" material="yumi_white" size="0.028" fromto="0 0 0 0.027 0.029 0"/>
                  <geom class="visual" type="cylinder" material="yumi_grey" size="0.031 0.0224"/>
                  <body name="left/link_7" pos="0.027 0.029 0" quat="0.707105482511 -0.707108079859 0 0" gravcomp="1">
                    <joint name="left/joint_6" class="wrist" range="-3.9968 3.9968"/>
                    <geom name="left/link_7_collision" class="collision" contype="2" conaffinity="5" type="cylinder" size="0.022 0.0135" pos="0 0 -0.0065" mass="0.1"/>
                    <geom class="visual" type="cylinder" material="yumi_grey" size="0.022 0.0135" pos="0 0 -0.0065"/>
                    <body name="left/gripper_base" pos="0 0 0.007" quat="0 0 0 1" gravcomp="1">
                      <geom name="left/gripper_base_collision" class="collision" contype="2" conaffinity="5" type="box" size="0.04 0.025 0.038" pos="0 0 0.0457" mass="0.171"/>
                      <geom class="visual" type="box" material="yumi_dark" size="0.04 0.025 0.038" pos="0 0 0.0457"/>
                      <geom class="visual" type="cylinder" material="yumi_grey" size="0.024 0.004" pos="0 0 0.004"/>
                      <site name="left/tcp" class="tcp" pos="0 0 0.1072"/>
                      <camera name="left/wrist_cam" class="wrist_cam"/>
                      <body name="left/finger_r" pos="0 -0.0065 0.0837" quat="1 0 0 0" gravcomp="1">
                        <joint name="left/finger_r" class="finger"/>
                        <geom name="left/finger_r_collision" class="finger" contype="2" conaffinity="5"/>
                        <geom name="left/fingertip_r" class="fingertip" contype="2" conaffinity="5"/>
                        <geom class="finger_visual"/>
                        <geom class="fingertip_visual"/>
                      </body>
                      <body name="left/finger_l" pos="0 0.0065 0.0837" quat="0 0 0 1" gravcomp="1">
                        <joint name="left/finger_l" class="finger"/>
                        <geom name="left/finger_l_collision" class="finger" contype="2" conaffinity="5"/>
                        <geom name="left/fingertip_l" class="fingertip" contype="2" conaffinity="5"/>
                        <geom class="finger_visual"/>
                        <geom class="fingertip_visual"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right/link_1" pos="0.05355 -0.0725 0.41492" quat="0.219254576347 -0.407796360394 0.314289828223 -0.828765022836" gravcomp="1">
        <joint name="right/joint_1" class="shoulder" range="-2.94088 2.94088"/>
        <geom name="right/link_1_collision" class="collision" contype="4" conaffinity="3" size="0.042" fromto="0 0 0 0.03 0 0.1" mass="1.2"/>
        <geom class="visual" material="yumi_white" size="0.042" fromto="0 0 0 0.03 0 0.1"/>
        <geom class="visual" type="cylinder" material="yumi_grey" size="0.045 0.0336"/>
        <body name="right/link_2" pos="0.03 0 0.1" quat="0.707105482511 0.707108079859 0 0" gravcomp="1">
          <joint name="right/joint_2" class="shoulder" range="-2.50455 0.75922"/>
          <geom name="right/link_2_collision" class="collision" contype="4" conaffinity="3" size="0.04" fromto="0 0 0 -0.03 0.17283 0" mass="1.1"/>
          <geom class="visual" material="yumi_white" size="0.04" fromto="0 0 0 -0.03 0.17283 0"/>
          <geom class="visual" type="cylinder" material="yumi_grey" size="0.043 0.0320"/>
          <body name="right/link_3" pos="-0.03 0.17283 0" quat="0.707105482511 -0.707108079859 0 0" gravcomp="1">
            <joint name="right/joint_7" class="shoulder" range="-2.94088 2.94088"/>
            <geom name="right/link_3_collision" class="collision" contype="4" conaffinity="3" size="0.036" fromto="0 0 0 -0.04188 0 0.07873" mass="0.9"/>
            <geom class="visual" material="yumi_white" size="0.036" fromto="0 0 0 -0.04188 0 0.07873"/>
            <geom class="visual" type="cylinder" material="yumi_grey" size="0.039 0.0288"/>
            <body name="right/link_4" pos="-0.04188 0 0.07873" quat="0.499998163397 0.499999999997 -0.499999999997 0.500001836603" gravcomp="1">
              <joint name="right/joint_3" class="shoulder" range="-2.15548 1.39626"/>
              <geom name="right/link_4_collision" class="collision" contype="4" conaffinity="3" size="0.034" fromto="0 0 0 0.0405 0.16461 0" mass="0.8"/>
              <geom class="visual" material="yumi_white" size="0.034" fromto="0 0 0 0.0405 0.16461 0"/>
              <geom class="visual" type="cylinder" material="yumi_grey" size="0.037 0.0272"/>
              <body name="right/link_5" pos="0.0405 0.16461 0" quat="0.707105482511 -0.707108079859 0 0" gravcomp="1">
                <joint name="right/joint_4" class="wrist" range="-5.06145 5.06145"/>
                <geom name="right/link_5_collision" class="collision" contype="4" conaffinity="3" size="0.03" fromto="0 0 0 -0.027 0 0.10039" mass="0.5"/>
                <geom class="visual" material="yumi_white" size="0.03" fromto="0 0 0 -0.027 0 0.10039"/>
                <geom class="visual" type="cylinder" material="yumi_grey" size="0.033 0.0240"/>
                <body name="right/link_6" pos="-0.027 0 0.10039" quat="0.707105482511 0.707108079859 0 0" gravcomp="1">
                  <joint name="right/joint_5" class="wrist" range="-1.53589 2.40855"/>
                  <geom name="right/link_6_collision" class="collision" contype="4" conaffinity="3" size="0.028" fromto="0 0 0 0.027 0.029 0" mass="0.3"/>
                  <geom class="visual" material="yumi_white" size="0.028" fromto="0 0 0 0.027 0.029 0"/>
                  <geom class="visual" type="cylinder" material="yumi_grey" size="0.031 0.0224"/>
                  <body name="right/link_7" pos="0.027 0.029 0" quat="0.707105482511 -0.707108079859 0 0" gravcomp="1">
                    <joint name="right/joint_6" class="wrist" range="-3.9968 3.9968"/>
                    <geom name="right/link_7_collision" class="collision" contype="4" conaffinity="3" type="cylinder" size="0.022 0.0135" pos="0 0 -0.0065" mass="0.1"/>
                    <geom class="visual" type="cylinder" material="yumi_grey" size="0.022 0.0135" pos="0 0 -0.0065"/>
                    <body name="right/gripper_base" pos="0 0 0.007" quat="0 0 0 1" gravcomp="1">
                      <geom name="right/gripper_base_collision" class="collision" contype="4" conaffinity="3" type="box" size="0.04 0.025 0.038" pos="0 0 0.0457" mass="0.171"/>
                      <geom class="visual" type="box" material="yumi_dark" size="0.04 0.025 0.038" pos="0 0 0.0457"/>
                      <geom class="visual" type="cylinder" material="yumi_grey" size="0.024 0.004" pos="0 0 0.004"/>
                      <site name="right/tcp" class="tcp" pos="0 0 0.1072"/>
                      <camera name="right/wrist_cam" class="wrist_cam"/>
                      <body name="right/finger_r" pos="0 -0.0065 0.0837" quat="1 0 0 0" gravcomp="1">
                        <joint name="right/finger_r" class="finger"/>
                        <geom name="right/finger_r_collision" class="finger" contype="4" conaffinity="3"/>
                        <geom name="right/fingertip_r" class="fingertip" contype="4" conaffinity="3"/>
                        <geom class="finger_visual"/>
                        <geom class="fingertip_visual"/>
                      </body>
                      <body name="right/finger_l" pos="0 0.0065 0.0837" quat="0 0 0 1" gravcomp="1">
                        <joint name="right/finger_l" class="finger"/>
                        <geom name="right/finger_l_collision" class="finger" contype="4" conaffinity="3"/>
                        <geom name="right/fingertip_l" class="fingertip" contype="4" conaffinity="3"/>
                        <geom class="finger_visual"/>
                        <geom class="fingertip_visual"/>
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

  <tendon>
    <!-- Gripper opening = q_r + q_l (0 .. 0.05 m); a tendon force F squeezes with F per finger. -->
    <fixed name="left/opening">
      <joint joint="left/finger_r" coef="1"/>
      <joint joint="left/finger_l" coef="1"/>
    </fixed>
    <fixed name="right/opening">
      <joint joint="right/finger_r" coef="1"/>
      <joint joint="right/finger_l" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <!-- The fingers move together (one motor in the Smart gripper). -->
    <joint name="left/finger_coupling" joint1="left/finger_l" joint2="left/finger_r" polycoef="0 1 0 0 0"/>
    <joint name="right/finger_coupling" joint1="right/finger_l" joint2="right/finger_r" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <!-- Arm: position servos (ctrl = joint angle, rad). Gripper: position servo on the opening (ctrl = width, m) whose force is limited to forcerange (+-20 N; lower it at run time through model.actuator_forcerange to set the grip force). -->
    <position name="left/joint_1" class="shoulder" joint="left/joint_1" ctrlrange="-2.94088 2.94088"/>
    <position name="left/joint_2" class="shoulder" joint="left/joint_2" ctrlrange="-2.50455 0.75922"/>
    <position name="left/joint_7" class="shoulder" joint="left/joint_7" ctrlrange="-2.94088 2.94088"/>
    <position name="left/joint_3" class="shoulder" joint="left/joint_3" ctrlrange="-2.15548 1.39626"/>
    <position name="left/joint_4" class="wrist" joint="left/joint_4" ctrlrange="-5.06145 5.06145"/>
    <position name="left/joint_5" class="wrist" joint="left/joint_5" ctrlrange="-1.53589 2.40855"/>
    <position name="left/joint_6" class="wrist" joint="left/joint_6" ctrlrange="-3.9968 3.9968"/>
    <position name="left/gripper" class="finger" tendon="left/opening"/>
    <position name="right/joint_1" class="shoulder" joint="right/joint_1" ctrlrange="-2.94088 2.94088"/>
    <position name="right/joint_2" class="shoulder" joint="right/joint_2" ctrlrange="-2.50455 0.75922"/>
    <position name="right/joint_7" class="shoulder" joint="right/joint_7" ctrlrange="-2.94088 2.94088"/>
    <position name="right/joint_3" class="shoulder" joint="right/joint_3" ctrlrange="-2.15548 1.39626"/>
    <position name="right/joint_4" class="wrist" joint="right/joint_4" ctrlrange="-5.06145 5.06145"/>
    <position name="right/joint_5" class="wrist" joint="right/joint_5" ctrlrange="-1.53589 2.40855"/>
    <position name="right/joint_6" class="wrist" joint="right/joint_6" ctrlrange="-3.9968 3.9968"/>
    <position name="right/gripper" class="finger" tendon="right/opening"/>
  </actuator>
</mujoco>
