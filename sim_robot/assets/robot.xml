<!--
  dexgrasp-sim-rm75-g0r: a 7-DoF arm in the spirit of the RealMan RM75 carrying a 6-DoF dexterous hand in the
  spirit of the PsiBot G0-R. Hand-written from data-sheet level facts (joint layout, limits, rough masses);
  no meshes, primitives only. Joint names and ranges must equal sim_robot/spec.py (tests check it).

  Frames: base at the world origin, z up. The hand frame has z = flange axis = palm normal (pointing out of
  the palm, towards the object), x = finger direction, y = across the fingers. grasp_site is on the palm
  surface at its centre with the same axes.
-->
<mujoco model="dexgrasp-sim-rm75-g0r">
  <default>
    <default class="robot">
      <!-- contype 2 / conaffinity 1: robot geoms touch the table and objects (contype 1, conaffinity 1)
           but never each other, which saves contact checks and avoids self-collision jitter. -->
      <geom contype="2" conaffinity="1" group="3" condim="3" friction="1.0 0.02 0.001" density="0"/>
      <joint damping="1" armature="0.01"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" mass="0"/>
      </default>
      <default class="arm_big">
        <joint damping="40" armature="0.2"/>
        <position kp="900" forcerange="-150 150"/>
      </default>
      <default class="arm_mid">
        <joint damping="25" armature="0.1"/>
        <position kp="500" forcerange="-80 80"/>
      </default>
      <default class="arm_small">
        <joint damping="8" armature="0.05"/>
        <position kp="200" forcerange="-30 30"/>
      </default>
      <default class="pad">
        <!-- Rubber-like pads: high friction and torsional friction (condim 4) so grasps hold by friction. -->
        <geom condim="4" friction="1.5 0.02 0.002" solref="0.004 1" solimp="0.95 0.99 0.001"/>
      </default>
      <default class="finger">
        <joint axis="0 -1 0" damping="0.08" armature="0.002" frictionloss="0.002"/>
        <position kp="3" forcerange="-1.2 1.2"/>
      </default>
      <default class="thumb">
        <joint damping="0.15" armature="0.004" frictionloss="0.002"/>
        <position kp="6" forcerange="-2.5 2.5"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="arm_white" rgba="0.92 0.92 0.94 1"/>
    <material name="arm_dark" rgba="0.22 0.23 0.26 1"/>
    <material name="hand_grey" rgba="0.45 0.47 0.5 1"/>
    <material name="pad_black" rgba="0.08 0.08 0.09 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="robot">
      <geom class="visual" type="cylinder" size="0.075 0.06" pos="0 0 0.06" material="arm_dark"/>
      <body name="link1" pos="0 0 0.12" gravcomp="1">
        <inertial pos="0 0 0.06" mass="1.6" diaginertia="0.006 0.006 0.004"/>
        <joint name="arm_joint_1" class="arm_big" axis="0 0 1" range="-3.1 3.1"/>
        <geom class="visual" type="cylinder" size="0.055 0.06" pos="0 0 0.06" material="arm_white"/>
        <body name="link2" pos="0 0 0.12" gravcomp="1">
          <inertial pos="0 0 0.1" mass="1.5" diaginertia="0.02 0.02 0.003"/>
          <joint name="arm_joint_2" class="arm_big" axis="0 1 0" range="-2.268 2.268"/>
          <geom class="visual" type="cylinder" size="0.05 0.05" quat="1 1 0 0" material="arm_dark"/>
          <geom class="visual" type="capsule" size="0.042" fromto="0 0 0.04 0 0 0.2" material="arm_white"/>
          <geom type="capsule" size="0.045" fromto="0 0 0.06 0 0 0.2"/>
          <body name="link3" pos="0 0 0.2" gravcomp="1">
            <inertial pos="0 0 0.1" mass="1.2" diaginertia="0.015 0.015 0.002"/>
            <joint name="arm_joint_3" class="arm_mid" axis="0 0 1" range="-3.1 3.1"/>
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.16" material="arm_white"/>
            <geom type="capsule" size="0.042" fromto="0 0 0 0 0 0.16"/>
            <body name="link4" pos="0 0 0.2" gravcomp="1">
              <inertial pos="0 0 0.09" mass="1.0" diaginertia="0.01 0.01 0.0015"/>
              <joint name="arm_joint_4" class="arm_mid" axis="0 1 0" range="-2.355 2.355"/>
              <geom class="visual" type="cylinder" size="0.045 0.045" quat="1 1 0 0" material="arm_dark"/>
              <geom class="visual" type="capsule" size="0.036" fromto="0 0 0.03 0 0 0.18" material="arm_white"/>
              <geom type="capsule" size="0.038" fromto="0 0 0.05 0 0 0.18"/>
              <body name="link5" pos="0 0 0.18" gravcomp="1">
                <inertial pos="0 0 0.09" mass="0.8" diaginertia="0.007 0.007 0.001"/>
                <joint name="arm_joint_5" class="arm_small" axis="0 0 1" range="-3.1 3.1"/>
                <geom class="visual" type="capsule" size="0.034" fromto="0 0 0 0 0 0.15" material="arm_white"/>
                <geom type="capsule" size="0.035" fromto="0 0 0 0 0 0.15"/>
                <body name="link6" pos="0 0 0.18" gravcomp="1">
                  <inertial pos="0 0 0.03" mass="0.6" diaginertia="0.001 0.001 0.0006"/>
                  <joint name="arm_joint_6" class="arm_small" axis="0 1 0" range="-2.233 2.233"/>
                  <geom class="visual" type="cylinder" size="0.038 0.038" quat="1 1 0 0" material="arm_dark"/>
                  <geom type="sphere" size="0.04"/>
                  <body name="link7" pos="0 0 0.06" gravcomp="1">
                    <inertial pos="0 0 0.02" mass="0.3" diaginertia="0.0004 0.0004 0.0003"/>
                    <joint name="arm_joint_7" class="arm_small" axis="0 0 1" range="-6.28 6.28"/>
                    <geom class="visual" type="cylinder" size="0.035 0.02" pos="0 0 0.02" material="arm_dark"/>
                    <body name="hand" pos="0 0 0.04" gravcomp="1">
                      <inertial pos="0 0 0.015" mass="0.45" diaginertia="0.0006 0.0005 0.0009"/>
                      <geom class="visual" type="box" size="0.06 0.045 0.015" pos="0 0 0.015" material="hand_grey"/>
                      <geom name="palm" class="pad" type="box" size="0.06 0.045 0.015" pos="0 0 0.015"/>
                      <site name="grasp_site" pos="0 0 0.03" size="0.008" rgba="1 0 0 0.5" group="4"/>
                      <camera name="wrist" pos="-0.075 0.035 0.04" xyaxes="0 1 0 0.499 0 -0.8666" fovy="58"/>
                      <geom class="visual" type="box" size="0.012 0.018 0.012" pos="-0.075 0 0.035" material="arm_dark"/>

                      <!-- Four fingers at the front edge of the palm; each curls towards +z (the palm side). The
                           middle and distal phalanges follow the proximal one through equality couplings. -->
                      <body name="index_1" pos="0.06 -0.03 0.02" gravcomp="1">
                        <inertial pos="0.022 0 0" mass="0.025" diaginertia="6e-6 6e-6 1e-6"/>
                        <joint name="index" class="finger" range="0 1.6"/>
                        <geom class="visual" type="capsule" size="0.0095" fromto="0 0 0 0.045 0 0" material="hand_grey"/>
                        <geom name="index_1" class="pad" type="capsule" size="0.0095" fromto="0 0 0 0.045 0 0"/>
                        <body name="index_2" pos="0.045 0 0" gravcomp="1">
                          <inertial pos="0.015 0 0" mass="0.015" diaginertia="2e-6 2e-6 5e-7"/>
                          <joint name="index_2" class="finger" range="0 1.6"/>
                          <geom class="visual" type="capsule" size="0.009" fromto="0 0 0 0.03 0 0" material="hand_grey"/>
                          <geom name="index_2" class="pad" type="capsule" size="0.009" fromto="0 0 0 0.03 0 0"/>
                          <body name="index_3" pos="0.03 0 0" gravcomp="1">
                            <inertial pos="0.012 0 0" mass="0.01" diaginertia="1e-6 1e-6 3e-7"/>
                            <joint name="index_3" class="finger" range="0 1.6"/>
                            <geom class="visual" type="capsule" size="0.0085" fromto="0 0 0 0.024 0 0" material="pad_black"/>
                            <geom name="index_3" class="pad" type="capsule" size="0.0085" fromto="0 0 0 0.024 0 0"/>
                          </body>
                        </body>
                      </body>
                      <body name="middle_1" pos="0.06 -0.01 0.02" gravcomp="1">
                        <inertial pos="0.022 0 0" mass="0.025" diaginertia="6e-6 6e-6 1e-6"/>
                        <joint name="middle" class="finger" range="0 1.6"/>
                        <geom class="visual" type="capsule" size="0.0095" fromto="0 0 0 0.048 0 0" material="hand_grey"/>
                        <geom name="middle_1" class="pad" type="capsule" size="0.0095" fromto="0 0 0 0.048 0 0"/>
                        <body name="middle_2" pos="0.048 0 0" gravcomp="1">
                          <inertial pos="0.015 0 0" mass="0.015" diaginertia="2e-6 2e-6 5e-7"/>
                          <joint name="middle_2" class="finger" range="0 1.6"/>
                          <geom class="visual" type="capsule" size="0.009" fromto="0 0 0 0.032 0 0" material="hand_grey"/>
                          <geom name="middle_2" class="pad" type="capsule" size="0.009" fromto="0 0 0 0.032 0 0"/>
                          <body name="middle_3" pos="0.032 0 0" gravcomp="1">
                            <inertial pos="0.012 0 0" mass="0.01" diaginertia="1e-6 1e-6 3e-7"/>
                            <joint name="middle_3" class="finger" range="0 1.6"/>
                            <geom class="visual" type="capsule" size="0.0085" fromto="0 0 0 0.024 0 0" material="pad_black"/>
                            <geom name="middle_3" class="pad" type="capsule" size="0.0085" fromto="0 0 0 0.024 0 0"/>
                          </body>
                        </body>
                      </body>
                      <body name="ring_1" pos="0.06 0.01 0.02" gravcomp="1">
                        <inertial pos="0.022 0 0" mass="0.025" diaginertia="6e-6 6e-6 1e-6"/>
                        <joint name="ring" class="finger" range="0 1.6"/>
                        <geom class="visual" type="capsule" size="0.0095" fromto="0 0 0 0.045 0 0" material="hand_grey"/>
                        <geom name="ring_1" class="pad" type="capsule" size="0.0095" fromto="0 0 0 0.045 0 0"/>
                        <body name="ring_2" pos="0.045 0 0" gravcomp="1">
                          <inertial pos="0.015 0 0" mass="0.015" diaginertia="2e-6 2e-6 5e-7"/>
                          <joint name="ring_2" class="finger" range="0 1.6"/>
                          <geom class="visual" type="capsule" size="0.009" fromto="0 0 0 0.03 0 0" material="hand_grey"/>
                          <geom name="ring_2" class="pad" type="capsule" size="0.009" fromto="0 0 0 0.03 0 0"/>
                          <body name="ring_3" pos="0.03 0 0" gravcomp="1">
                            <inertial pos="0.012 0 0" mass="0.01" diaginertia="1e-6 1e-6 3e-7"/>
                            <joint name="ring_3" class="finger" range="0 1.6"/>
                            <geom class="visual" type="capsule" size="0.0085" fromto="0 0 0 0.024 0 0" material="pad_black"/>
                            <geom name="ring_3" class="pad" type="capsule" size="0.0085" fromto="0 0 0 0.024 0 0"/>
                          </body>
                        </body>
                      </body>
                      <body name="little_1" pos="0.06 0.03 0.02" gravcomp="1">
                        <inertial pos="0.02 0 0" mass="0.02" diaginertia="5e-6 5e-6 1e-6"/>
                        <joint name="little" class="finger" range="0 1.6"/>
                        <geom class="visual" type="capsule" size="0.009" fromto="0 0 0 0.04 0 0" material="hand_grey"/>
                        <geom name="little_1" class="pad" type="capsule" size="0.009" fromto="0 0 0 0.04 0 0"/>
                        <body name="little_2" pos="0.04 0 0" gravcomp="1">
                          <inertial pos="0.013 0 0" mass="0.012" diaginertia="2e-6 2e-6 5e-7"/>
                          <joint name="little_2" class="finger" range="0 1.6"/>
                          <geom class="visual" type="capsule" size="0.0085" fromto="0 0 0 0.026 0 0" material="hand_grey"/>
                          <geom name="little_2" class="pad" type="capsule" size="0.0085" fromto="0 0 0 0.026 0 0"/>
                          <body name="little_3" pos="0.026 0 0" gravcomp="1">
                            <inertial pos="0.01 0 0" mass="0.008" diaginertia="1e-6 1e-6 3e-7"/>
                            <joint name="little_3" class="finger" range="0 1.6"/>
                            <geom class="visual" type="capsule" size="0.008" fromto="0 0 0 0.022 0 0" material="pad_black"/>
                            <geom name="little_3" class="pad" type="capsule" size="0.008" fromto="0 0 0 0.022 0 0"/>
                          </body>
                        </body>
                      </body>

                      <!-- Thumb at the back edge: rotation swings it from lying beside the palm (pointing -y)
                           to standing out of the palm (+z), opposing the fingers; flexion then drives its tip
                           towards +x, under the palm. -->
                      <body name="thumb_0" pos="-0.058 -0.012 0.024" gravcomp="1">
                        <inertial pos="0 -0.01 0" mass="0.03" diaginertia="4e-6 4e-6 2e-6"/>
                        <joint name="thumb_rotation" class="thumb" axis="-1 0 0" range="0 1.6"/>
                        <geom class="visual" type="capsule" size="0.011" fromto="0 0 0 0 -0.015 0" material="hand_grey"/>
                        <body name="thumb_1" pos="0 -0.015 0" gravcomp="1">
                          <inertial pos="0 -0.025 0" mass="0.025" diaginertia="6e-6 6e-6 1e-6"/>
                          <joint name="thumb_flexion" class="thumb" axis="0 0 1" range="0 1.0"/>
                          <geom class="visual" type="capsule" size="0.0105" fromto="0 0 0 0 -0.045 0" material="hand_grey"/>
                          <geom name="thumb_1" class="pad" type="capsule" size="0.0105" fromto="0 0 0 0 -0.045 0"/>
                          <body name="thumb_2" pos="0 -0.045 0" gravcomp="1">
                            <inertial pos="0 -0.018 0" mass="0.015" diaginertia="3e-6 3e-6 5e-7"/>
                            <joint name="thumb_2" class="thumb" axis="0 0 1" range="0 1.4"/>
                            <geom class="visual" type="capsule" size="0.0095" fromto="0 0 0 0 -0.032 0" material="pad_black"/>
                            <geom name="thumb_2" class="pad" type="capsule" size="0.0095" fromto="0 0 0 0 -0.032 0"/>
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

  <equality>
    <!-- Linkage-like couplings: distal phalanges follow the proximal joint (the actuated, measured one). -->
    <joint joint1="index_2" joint2="index" polycoef="0 0.9 0 0 0" solref="0.005 1"/>
    <joint joint1="index_3" joint2="index" polycoef="0 0.7 0 0 0" solref="0.005 1"/>
    <joint joint1="middle_2" joint2="middle" polycoef="0 0.9 0 0 0" solref="0.005 1"/>
    <joint joint1="middle_3" joint2="middle" polycoef="0 0.7 0 0 0" solref="0.005 1"/>
    <joint joint1="ring_2" joint2="ring" polycoef="0 0.9 0 0 0" solref="0.005 1"/>
    <joint joint1="ring_3" joint2="ring" polycoef="0 0.7 0 0 0" solref="0.005 1"/>
    <joint joint1="little_2" joint2="little" polycoef="0 0.9 0 0 0" solref="0.005 1"/>
    <joint joint1="little_3" joint2="little" polycoef="0 0.7 0 0 0" solref="0.005 1"/>
    <joint joint1="thumb_2" joint2="thumb_flexion" polycoef="0 1.2 0 0 0" solref="0.005 1"/>
  </equality>

  <actuator>
    <position name="arm_joint_1" joint="arm_joint_1" class="arm_big" ctrlrange="-3.1 3.1"/>
    <position name="arm_joint_2" joint="arm_joint_2" class="arm_big" ctrlrange="-2.268 2.268"/>
    <position name="arm_joint_3" joint="arm_joint_3" class="arm_mid" ctrlrange="-3.1 3.1"/>
    <position name="arm_joint_4" joint="arm_joint_4" class="arm_mid" ctrlrange="-2.355 2.355"/>
    <position name="arm_joint_5" joint="arm_joint_5" class="arm_small" ctrlrange="-3.1 3.1"/>
    <position name="arm_joint_6" joint="arm_joint_6" class="arm_small" ctrlrange="-2.233 2.233"/>
    <position name="arm_joint_7" joint="arm_joint_7" class="arm_small" ctrlrange="-6.28 6.28"/>
    <position name="thumb_rotation" joint="thumb_rotation" class="thumb" ctrlrange="0 1.6"/>
    <position name="thumb_flexion" joint="thumb_flexion" class="thumb" ctrlrange="0 1.0"/>
    <position name="index" joint="index" class="finger" ctrlrange="0 1.6"/>
    <position name="middle" joint="middle" class="finger" ctrlrange="0 1.6"/>
    <position name="ring" joint="ring" class="finger" ctrlrange="0 1.6"/>
    <position name="little" joint="little" class="finger" ctrlrange="0 1.6"/>
  </actuator>
</mujoco>
