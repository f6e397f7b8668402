<!--
  Two-link planar arm with four <muscle> actuators: the arm written as MuJoCo users write one
  (MuJoCo's own model/tendon_arm/arm26.xml is the pattern), with MuJoCo's muscle activation
  dynamics. The study studies/tendon_arm reaches with it. Units: SI (m, kg, s, rad, N, N·m).

  FRAME. Shoulder centre at the origin; x to the subject's right, y forward, z up. Both hinges
  have vertical axes (+z): the arm moves in the horizontal plane and gravity (default -9.81 z)
  exerts no torque on them. q_s = "shoulder" is the angle of the upper arm from +x, q_e = "elbow"
  the angle of the forearm relative to the upper arm; positive = flexion (counter-clockwise seen
  from above). Hand (site "hand"): p = l1 (cos q_s, sin q_s) + l2 (cos(q_s+q_e), sin(q_s+q_e)).

  SKELETON: the segments of mjmodels/arm.xml (Van Wouwe, Ting & De Groote 2022, PLoS Comput Biol
  18(6):e1009338, Table 3, from Li & Todorov 2004), so the two arm studies differ in their
  muscles only:
      upper arm  m1 = 1.4 kg, l1 = 0.30 m, centre of mass lc1 = 0.11 m, Izz1 = 0.00806 kg·m²
      forearm    m2 = 1.0 kg, l2 = 0.33 m, centre of mass lc2 = 0.16 m, Izz2 = 0.0194 kg·m²
  (Izz about the centre of mass: Table 3's I1 = 0.025, I2 = 0.045 kg·m² are about the proximal
  joint, minus m lc² by the parallel-axis theorem; the other two principal moments only keep the
  tensor physical: transverse = Izz, long axis 0.001). Joint viscosity B = [0.05 0.025; 0.025 0.05]
  N·m·s/rad (the same paper's code, from Li & Todorov 2004): damping 0.025 on each hinge plus the
  fixed tendon "joint_viscosity" (L = q_s + q_e) with damping 0.025.

  MUSCLES. Four mono-articular <muscle> actuators, each pulling a spatial tendon that wraps one
  cylinder coaxial with the hinge it crosses, on the side a sidesite picks:
      name               crosses    force F0 [N] (Table 3 of the paper above)
      shoulder_flexor    shoulder   700   (ANTDEL)
      shoulder_extensor  shoulder   382   (POSTDEL)
      elbow_flexor       elbow      572   (BRACH)
      elbow_extensor     elbow      445   (LATTRI)
  Everything else is MuJoCo's <muscle> default: activation dynamics dyntype "muscle" with
  timeconst = (0.01, 0.04) s (activation, deactivation), scaled by the activation as
  τ_act (0.5 + 1.5 a) and τ_deact / (0.5 + 1.5 a) (Millard et al. 2013, MuJoCo's
  mju_muscleDynamics); ctrlrange [0, 1], written on each element (MuJoCo 4.0.1 leaves a <muscle>
  unlimited otherwise, although it clamps the ctrl to [0, 1] inside the dynamics); FL/FV/FP curves with range (0.75, 1.05), lmin 0.5,
  lmax 1.6, vmax 1.5 L0/s, fpmax 1.3, fvmax 1.2; length ranges computed by the compiler over the
  joint ranges (<lengthrange mode="muscle">, MuJoCo's default mode).
  One setting is not the default: tausmooth = 0.2 on each <muscle> (a smooth blend of the two time
  constants over |u - a| < 0.1 instead of MuJoCo's default switch at u = a, whose kink in u stops
  a Newton solve; studies/tendon_arm/README.md, "Activation"). MuJoCo 4.0.1 rejects tausmooth in
  <default>, so it is written on every element.

  WRAPPING (the mono-articular crossings of mjmodels/arm.xml, whose header derives them from the
  moment-arm fits of the paper's code, dM_Todorov_FIT.m; R = the fit's value at q = 0). Each
  cylinder of radius R is on the hinge axis; the origin site is at distance dP from the axis on
  the proximal body, the insertion at dQ on the distal body; angles of the sites seen from the
  joint axis, in the proximal body's frame at q = 0:
      muscle             R       origin           insertion       sidesite
      shoulder_flexor    0.032   0.15 @ 180°      0.050 @ 0°       90°  (0.042 m out)
      shoulder_extensor  0.042   0.07 @ -150°     0.060 @ 0°        0°  (0.052 m out)
      elbow_flexor       0.019   0.15 @ 180°      0.042 @ 0°       90°  (0.029 m out)
      elbow_extensor     0.019   0.12 @ 180°      0.030 @ -30°    -30°  (0.029 m out)
  Wrapped, the moment arm is R exactly; the flexors lift off the cylinder with flexion (shoulder
  beyond ≈ 52°, elbow beyond ≈ 34°) and their moment arm rises, as a biceps' does; the extensors
  stay wrapped over the joint ranges. Each muscle runs in its own horizontal plane (z = 0.03,
  0.04) so that no two wraps share a cylinder.

  JOINT RANGES. shoulder [-20°, 150°], elbow [0°, 150°] (those of mjmodels/arm.xml: anatomical
  elbow flexion ends near 150°); hard limits, which the length ranges need.

  POSTURE. Keyframe "reach_start": q_s = 20°, q_e = 128.68° (hand at (0, 0.2742) m, in front of
  the shoulder: the start of the reaching task in the paper's code, OCP_6muscles_FF_FB_final.m).
  Keyframe "reach_end": the hand 20 cm further forward, (0, 0.4742) m, the elbow-flexed
  solution q_s = 46.37°, q_e = 82.48° (inverse kinematics of the formula above).

  Replay settings: Euler (Euler-Maruyama for the activations); timestep 0.5 ms divides the
  studies' collocation steps (5 and 10 ms). Contacts off; the geoms are visual only.
-->
<mujoco model="tendon_arm">
  <compiler angle="degree" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0005" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0"/>
  </visual>

  <!-- How `usooc render` films the model (keys: usooc_mj/render/settings.py). -->
  <custom>
    <text name="usooc_render" data="camera=top site=hand fps=60 headlight=0.1"/>
  </custom>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <site size="0.004" group="4" rgba="0.9 0.9 0.2 1"/>
    <default class="wrap">
      <geom type="cylinder" group="3" rgba="0.5 0.5 0.9 0.25"/>
    </default>
    <default class="side">
      <site size="0.003" group="5" rgba="0.2 0.9 0.9 1"/>
    </default>
    <tendon width="0.003" rgba="0.75 0.15 0.15 1"/>
  </default>

  <asset>
    <material name="skin" rgba="0.87 0.70 0.58 1"/>
    <material name="sleeve" rgba="0.30 0.50 0.40 1"/>
    <material name="torso" rgba="0.45 0.45 0.50 1"/>
    <material name="table" rgba="0.70 0.72 0.70 1"/>
  </asset>

  <worldbody>
    <light pos="0.15 0.2 1.5" dir="0 0 -1" directional="true"/>
    <camera name="top" pos="0.12 0.2 1.2" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="table" type="plane" size="0.8 0.8 0.01" pos="0.12 0.2 -0.06" material="table"/>
    <geom name="trunk" type="box" pos="-0.19 -0.11 -0.01" size="0.2 0.1 0.03" material="torso"/>
    <geom name="shoulder_ball" type="sphere" size="0.045" material="sleeve"/>

    <!-- shoulder crossings: cylinders on the shoulder axis, origins on the trunk -->
    <site name="shoulder_flexor_origin" pos="-0.15 0 0.03"/>
    <geom name="shoulder_flexor_wrap" class="wrap" pos="0 0 0.03" size="0.032 0.006"/>
    <site name="shoulder_flexor_side" class="side" pos="0 0.042 0.03"/>
    <site name="shoulder_extensor_origin" pos="-0.0606218 -0.035 0.04"/>  <!-- 0.07 m @ -150° -->
    <geom name="shoulder_extensor_wrap" class="wrap" pos="0 0 0.04" size="0.042 0.006"/>
    <site name="shoulder_extensor_side" class="side" pos="0.052 0 0.04"/>

    <body name="upper_arm">
      <joint name="shoulder" type="hinge" axis="0 0 1" range="-20 150" damping="0.025"/>
      <inertial pos="0.11 0 0" mass="1.4" diaginertia="0.001 0.00806 0.00806"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" material="sleeve"/>
      <site name="shoulder_flexor_insertion" pos="0.05 0 0.03"/>
      <site name="shoulder_extensor_insertion" pos="0.06 0 0.04"/>

      <!-- elbow crossings: cylinders on the elbow axis, origins on the upper arm -->
      <site name="elbow_flexor_origin" pos="0.15 0 0.03"/>
      <geom name="elbow_flexor_wrap" class="wrap" pos="0.3 0 0.03" size="0.019 0.006"/>
      <site name="elbow_flexor_side" class="side" pos="0.3 0.029 0.03"/>
      <site name="elbow_extensor_origin" pos="0.18 0 0.04"/>
      <geom name="elbow_extensor_wrap" class="wrap" pos="0.3 0 0.04" size="0.019 0.006"/>
      <site name="elbow_extensor_side" class="side" pos="0.3251147 -0.0145 0.04"/>  <!-- 0.029 m @ -30° -->

      <body name="forearm" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" range="0 150" damping="0.025"/>
        <inertial pos="0.16 0 0" mass="1.0" diaginertia="0.001 0.0194 0.0194"/>
        <geom name="elbow_ball" type="sphere" size="0.033" material="sleeve"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0.245 0 0" size="0.025" material="skin"/>
        <geom name="palm" type="ellipsoid" pos="0.28 0 0" size="0.045 0.034 0.016" material="skin"/>
        <geom name="fingers" type="capsule" fromto="0.305 0 0 0.315 0 0" size="0.018" material="skin"/>
        <!-- end effector at l2 = 0.33 m from the elbow -->
        <site name="hand" pos="0.33 0 0" size="0.008" group="1" rgba="0.8 0.1 0.1 1"/>
        <site name="elbow_flexor_insertion" pos="0.042 0 0.03"/>
        <site name="elbow_extensor_insertion" pos="0.0259808 -0.015 0.04"/>  <!-- 0.03 m @ -30° -->
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="shoulder_flexor_tendon">
      <site site="shoulder_flexor_origin"/>
      <geom geom="shoulder_flexor_wrap" sidesite="shoulder_flexor_side"/>
      <site site="shoulder_flexor_insertion"/>
    </spatial>
    <spatial name="shoulder_extensor_tendon">
      <site site="shoulder_extensor_origin"/>
      <geom geom="shoulder_extensor_wrap" sidesite="shoulder_extensor_side"/>
      <site site="shoulder_extensor_insertion"/>
    </spatial>
    <spatial name="elbow_flexor_tendon">
      <site site="elbow_flexor_origin"/>
      <geom geom="elbow_flexor_wrap" sidesite="elbow_flexor_side"/>
      <site site="elbow_flexor_insertion"/>
    </spatial>
    <spatial name="elbow_extensor_tendon">
      <site site="elbow_extensor_origin"/>
      <geom geom="elbow_extensor_wrap" sidesite="elbow_extensor_side"/>
      <site site="elbow_extensor_insertion"/>
    </spatial>
    <!-- off-diagonal joint viscosity B12 = B21 = 0.025 N·m·s/rad (see header); not a muscle -->
    <fixed name="joint_viscosity" damping="0.025">
      <joint joint="shoulder" coef="1"/>
      <joint joint="elbow" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <muscle name="shoulder_flexor" tendon="shoulder_flexor_tendon" force="700" ctrlrange="0 1" tausmooth="0.2"/>
    <muscle name="shoulder_extensor" tendon="shoulder_extensor_tendon" force="382" ctrlrange="0 1" tausmooth="0.2"/>
    <muscle name="elbow_flexor" tendon="elbow_flexor_tendon" force="572" ctrlrange="0 1" tausmooth="0.2"/>
    <muscle name="elbow_extensor" tendon="elbow_extensor_tendon" force="445" ctrlrange="0 1" tausmooth="0.2"/>
  </actuator>

  <keyframe>
    <!-- angle="degree" applies to joint ranges, not to keyframe qpos, which is in radians -->
    <key name="reach_start" qpos="0.34906585 2.24586773"/>
    <key name="reach_end" qpos="0.80932103 1.43951003"/>
  </keyframe>
</mujoco>
