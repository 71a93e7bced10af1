<?xml version="1.0"?>
<!--
  humotion's default model: a 7-DoF right human arm (3 shoulder, 2 elbow, 2 wrist).

  Frame: the base link `chest` is the centre of the chest, the frame of the planners' basis
  (x anterior, y to the subject's left, z up; metres, radians). In the zero posture the arm
  hangs straight down (-z) with the palm facing the body (+y) and the thumb forward.

  Segment parameters: de Leva P. (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia
  parameters", J. Biomechanics 29(9):1223-1230, Table 4, male reference subject (stature
  1.741 m, body mass 73.0 kg):
    segment    length (joint centre to joint centre)  mass %  CoM % from proximal  r_sag r_trans r_long (% length)
    upper arm  0.2817 m (shoulder - elbow)            2.71    57.72                28.5  26.9    15.8
    forearm    0.2689 m (elbow - wrist)               1.62    45.74                27.6  26.5    12.1
    hand       0.0862 m (wrist - 3rd metacarpale)     0.61    79.00                62.8  51.3    40.1
  giving masses 1.978 / 1.183 / 0.445 kg, CoMs 0.1626 / 0.1230 / 0.0681 m below the proximal
  joint, and principal inertias m (r L)^2 about the sagittal (x), transverse (y) and long (z)
  axes. The hand frame (the end effector) is the 3rd metacarpale head, de Leva's hand endpoint,
  with x along the palm normal (out of the palm), y towards the thumb and z along the
  fingers. Roll-pitch-yaw, the convention of the planners' angle DoFs, is singular when the
  frame's x axis is vertical; with x on the palm normal that is a palm facing up or down,
  which none of the paper's daily-living gestures needs (the rest pose is at pitch 0).

  Shoulder joint centre: 0.18 m to the right of and 0.10 m above the chest centre (assumed:
  half a 0.41 m biacromial breadth less 2.5 cm to the joint centre; the chest centre at mid
  sternum). Joint limits: the normal active ranges of motion of the American Academy of
  Orthopaedic Surgeons, "Joint Motion: Method of Measuring and Recording" (AAOS, 1965), as
  tabulated with measured adult values by Soucie J.M. et al. (2011), "Range of motion
  measurements: reference values and a database for comparison studies", Haemophilia
  17(3):500-507. Mapped onto this model's joints (positive angles: shoulder flexion,
  abduction, internal rotation; elbow flexion; pronation; wrist flexion; radial deviation):
    shoulder_flexion    extension 60, flexion 180 deg        -> -60 .. 180
    shoulder_abduction  adduction 30, abduction 180          -> -30 .. 180
    shoulder_rotation   external 90, internal 70             -> -90 .. 70
    elbow_flexion       0 .. 150                             ->   0 .. 150
    pronation           supination 80, pronation 80          -> -80 .. 80
    wrist_flexion       extension 70, flexion 80             -> -70 .. 80
    wrist_deviation     ulnar 30, radial 20                  -> -30 .. 20
  (adduction past the midline is not in the AAOS table; 30 deg is its common clinical value).
  No joint damping: the simulator adds none unless a model says so.
  The massless intermediate links of the shoulder, elbow and wrist (a ball joint modelled as
  revolute joints in series) carry a rotor-like 1e-4 kg m^2 so that the mass matrix stays
  positive definite when two of their axes align (gimbal lock); that is 8 % of the hand's
  smallest principal inertia and 1 % of the upper arm's.
-->
<robot name="humotion_human_arm_right">
  <link name="chest"/>

  <joint name="shoulder_flexion" type="revolute">
    <parent link="chest"/>
    <child link="shoulder_flexion_link"/>
    <origin xyz="0 -0.18 0.10" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0472" upper="3.1416" effort="90" velocity="6"/>
  </joint>
  <link name="shoulder_flexion_link"><inertial><mass value="0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>

  <joint name="shoulder_abduction" type="revolute">
    <parent link="shoulder_flexion_link"/>
    <child link="shoulder_abduction_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.5236" upper="3.1416" effort="90" velocity="6"/>
  </joint>
  <link name="shoulder_abduction_link"><inertial><mass value="0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>

  <joint name="shoulder_rotation" type="revolute">
    <parent link="shoulder_abduction_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.2217" effort="60" velocity="8"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 -0.1626" rpy="0 0 0"/>
      <mass value="1.9783"/>
      <inertia ixx="0.012751" ixy="0" ixz="0" iyy="0.011360" iyz="0" izz="0.003919"/>
    </inertial>
  </link>

  <joint name="elbow_flexion" type="revolute">
    <parent link="upper_arm"/>
    <child link="elbow_link"/>
    <origin xyz="0 0 -0.2817" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="2.6180" effort="70" velocity="8"/>
  </joint>
  <link name="elbow_link"><inertial><mass value="0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>

  <joint name="pronation" type="revolute">
    <parent link="elbow_link"/>
    <child link="forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3963" upper="1.3963" effort="10" velocity="10"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.1230" rpy="0 0 0"/>
      <mass value="1.1826"/>
      <inertia ixx="0.006514" ixy="0" ixz="0" iyy="0.006005" iyz="0" izz="0.001252"/>
    </inertial>
  </link>

  <joint name="wrist_flexion" type="revolute">
    <parent link="forearm"/>
    <child link="wrist_link"/>
    <origin xyz="0 0 -0.2689" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2217" upper="1.3963" effort="10" velocity="10"/>
  </joint>
  <link name="wrist_link"><inertial><mass value="0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>

  <joint name="wrist_deviation" type="revolute">
    <parent link="wrist_link"/>
    <child link="hand_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5236" upper="0.3491" effort="10" velocity="10"/>
  </joint>
  <link name="hand_link">
    <inertial>
      <origin xyz="0 0 -0.0681" rpy="0 0 0"/>
      <mass value="0.4453"/>
      <inertia ixx="0.001305" ixy="0" ixz="0" iyy="0.000871" iyz="0" izz="0.000532"/>
    </inertial>
  </link>

  <joint name="hand_frame" type="fixed">
    <parent link="hand_link"/>
    <child link="hand"/>
    <origin xyz="0 0 -0.0862" rpy="3.141592653589793 0 1.5707963267948966"/>
  </joint>
  <link name="hand"/>
</robot>
