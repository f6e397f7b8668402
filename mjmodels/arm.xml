<!--
  Two-link planar arm with six muscles: the reaching model of Van Wouwe, Ting & De Groote (2022),
  "paper 001" (PLoS Comput Biol 18(6):e1009338, Methods "Goal-directed reaching", Table 3), which
  takes its skeleton and muscles from Li & Todorov (2004) ([20] of paper 001). The arm of the
  USOOC reaching study (Berret et al. 2024, Fig 3-4). Units: SI (m, kg, s, rad, N, N·m).

  FRAME. Shoulder centre at the origin; x to the subject's right, y forward, z up. Both hinges
  have vertical axes (+z), so the arm moves in the horizontal plane and gravity (left at its
  default, -9.81 z) exerts no torque: the arm is supported as on a KINARM/table. q_s = "shoulder"
  is the angle of the upper arm from +x, q_e = "elbow" the angle of the forearm relative to the
  upper arm; positive = flexion (counter-clockwise seen from above). Hand (end effector, site
  "hand"): p = l1 (cos q_s, sin q_s) + l2 (cos(q_s+q_e), sin(q_s+q_e))   (paper 001 code,
  EndEffectorPos.m, in github.com/tomvanwouwe1992/SOC_Paper).

  SKELETON (paper 001 Table 3; lc from the authors' code initializeModelParameters.m):
      m1 = 1.4 kg, l1 = 0.30 m, I1 = 0.025 kg·m²     upper arm
      m2 = 1.0 kg, l2 = 0.33 m, I2 = 0.045 kg·m²     forearm + hand
      lc1 = 0.11 m, lc2 = 0.16 m                      centre of mass from the proximal joint
  I1, I2 are moments of inertia about the PROXIMAL joint: the authors' mass matrix
  (armForwardDynamics.m, the Li & Todorov 2004 form) is
      M(q) = [a1 + 2 a2 cos q_e,  a3 + a2 cos q_e;  a3 + a2 cos q_e,  a3],
      a1 = I1 + I2 + m2 l1²,  a2 = m2 l1 lc2,  a3 = I2,
  which is rigid-body dynamics only with I_i about the proximal joint (m1, lc1 do not appear).
  MuJoCo takes inertia about the centre of mass, hence (parallel-axis theorem)
      Izz1 = I1 - m1 lc1² = 0.025 - 1.4·0.11² = 0.00806 kg·m²
      Izz2 = I2 - m2 lc2² = 0.045 - 1.0·0.16² = 0.0194  kg·m²
  The other two principal moments do not enter planar motion about z; they are set equal to Izz
  (transverse axis of a rod) and 0.001 (long axis), which only keeps the tensor physical.
  Joint viscosity (authors' armForwardDynamics.m, "joint friction matrix", from Li & Todorov
  2004): τ_visc = -B q', B = [0.05 0.025; 0.025 0.05] N·m·s/rad, written here exactly as joint
  damping 0.025 on each hinge plus the fixed tendon "joint_viscosity" (L = q_s + q_e) with
  damping 0.025: 0.025·I + 0.025·[1 1; 1 1] = B. (Eq. 21 of paper 001 omits it; its code has it.)

  MUSCLES. MuJoCo's own muscle force (gaintype and biastype "muscle": rigid tendon, MuJoCo's
  Hill-type FL/FV/FP curves, exactly the parameters a <muscle> element sets), each pulling a
  spatial tendon, with the first-order activation of the USOOC paper (Berret et al. 2024, Eq. 27:
  a' = (u - a)/ρ, ρ = 0.04 s; dyntype "filter"; class "muscle" below). Actuator length L = tendon length; joint torque τ_j = (∂L/∂q_j)·F with
  F ≤ 0 (MuJoCo sign), so the moment arm is r_j = -∂L/∂q_j (> 0: the muscle flexes joint j).
      name                  paper 001   F_ISO [N] (Table 3)
      shoulder_flexor       ANTDEL      700
      shoulder_extensor     POSTDEL     382
      elbow_flexor          BRACH       572
      elbow_extensor        LATTRI      445
      biarticular_flexor    BIC         159
      biarticular_extensor  LONGTRI     318
  vmax = 10 L0/s (Table 3, ṽ_M,max = 10). Not representable: the fibre damping β = 0.01 of
  Table 3 (MuJoCo's muscle has none). MuJoCo defaults, written out: operating range of the
  normalised length at the two ends of the length range (0.75, 1.05); lmin 0.5, lmax 1.6,
  fpmax 1.3, fvmax 1.2 (gainprm = biasprm = range, force, scale, lmin, lmax, vmax, fpmax, fvmax).
  Why not MuJoCo's muscle activation (time constants (0.01, 0.04) s, scaled by 0.5 + 1.5 act):
  at the low activations of this reach its rise time is 5 ms, too stiff for a collocation step
  that the NLP can afford (the open-loop replay missed the target by 18 mm at h = 25 ms, where
  Eq. 27's 40 ms is resolved; mjmodels/tendon_arm.xml is an arm with MuJoCo's activation). Paper 001 lumps a 150 ms excitation delay
  into its activation; that is not a muscle property and is left to the controller. Length ranges are computed by the compiler (<lengthrange>,
  mode "muscle") over the joint ranges below.

  MOMENT ARMS (what the paths are built to give). Paper 001 fits r = a + b cos(c q) to [20];
  the authors' code (dM_Todorov_FIT.m) uses, in metres:
      elbow_flexor   elbow    0.030 - 0.011 cos(1.9 q_e)  (1.9 cm at q_e = 0, 4.1 cm peak)
      elbow_extensor elbow    0.019 (constant)
      shoulder_flexor shoulder 0.040 - 0.008 cos(1.9 q_s)  (3.2 -> 4.8 cm)
      shoulder_extensor shoulder 0.042 (constant)
      biarticular_flexor  shoulder 0.030 - 0.011 cos(1.9 q_s), elbow 0.032 - 0.010 cos(1.9 q_e)
      biarticular_extensor shoulder 0.039, elbow 0.022 (constant)
  Each joint crossing is a cylinder of radius R coaxial with the hinge (R = the profile's value
  at q = 0) between two sites at distances dP (proximal body) and dQ (distal body) from the
  axis. With both sites and the tendon in one horizontal plane (each muscle has its own height
  z), the string length across one joint is, with D = the angle between the sites measured round
  the side the muscle runs (the sidesite's side) and Φ = acos(R/dP) + acos(R/dQ),
      D > Φ (wrapped):  L = sqrt(dP² - R²) + sqrt(dQ² - R²) + R (D - Φ),  moment arm = R exactly
      D ≤ Φ (free):     L = |P - Q|,  moment arm = dP dQ sin D / |P - Q|  (> R)
  Extensors stay wrapped over the whole joint range (constant arms, as in the code); flexors run
  wrapped near extension and lift off with flexion, rising to a peak of ≈ dQ near 90° like the
  cos profiles. dP = 0.15 m for every flexor crossing; dQ by least squares to the profile over
  the joint range (max deviation 6-9 mm, rms 3-4 mm); the extensors' dP, dQ and site angles are
  chosen so that D - Φ stays ≥ 18° (always wrapped) and every site stays within ±150° of its
  sidesite direction (MuJoCo 4.0 drops a wrap whose end passes the sidesite's antipode).
  Angles below: of the site as seen from the joint axis, in the proximal body's frame at q = 0.
      muscle (crossing)        R       proximal site          distal site         sidesite
      shoulder_flexor (s)      0.032   0.15 @ 180° (torso)   0.050 @ 0°           90°
      shoulder_extensor (s)    0.042   0.07 @ -150° (torso)  0.060 @ 0°            0°
      elbow_flexor (e)         0.019   0.15 @ 180°           0.042 @ 0°           90°
      elbow_extensor (e)       0.019   0.12 @ 180°           0.030 @ -30°        -30°
      biarticular_flexor (s)   0.019   0.15 @ 180° (torso)   0.042 @ 0°           90°
      biarticular_flexor (e)   0.022   0.15 @ 180°           0.043 @ 0°           90°
      biarticular_extensor (s) 0.039   0.07 @ -150° (torso)  0.060 @ 0°            0°
      biarticular_extensor (e) 0.022   0.12 @ 180°           0.030 @ -30°        -30°
  The bi-articular tendons run straight along the upper arm between their two crossings.
  Flexors shorten with flexion (dL/dq < 0), extensors lengthen.

  JOINT RANGES. shoulder [-20°, 150°], elbow [0°, 150°]: anatomical elbow flexion ends near 150°;
  the shoulder range covers the workspace in front of the body (the study's reach needs
  20°-55° and 66°-129°). Both are hard limits (the length ranges need them); the reach stays
  far from them.

  POSTURE. Keyframe "reach_start": q_s = 20°, q_e = 128.68° (hand at (0, 0.2742) m, on the line
  in front of the shoulder), the initial posture of the authors' reaching OCP
  (OCP_6muscles_FF_FB_final.m: shoulder 20°, elbow solved for hand x = 0). Keyframe "reach_end":
  the hand 25 cm further forward, (0, 0.5242) m (paper 001: "a point-to-point reaching movement
  over a distance of 25cm"; the code's own end, q_s = 55°, lies 25.3 cm ahead), elbow-flexed
  solution q_s = 54.44°, q_e = 67.48°. (The often quoted 45°/90° posture puts the hand at
  (-0.02, 0.45) m, from which a 25 cm forward reach leaves the 0.63 m workspace.)

  Replay settings: semi-implicit Euler (Euler-Maruyama for the activations); 0.5 ms divides the
  studies' collocation steps. Contacts off; all geoms are visual (no mass, no contact).
-->
<mujoco model="arm">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true">
    <lengthrange mode="muscle"/>
  </compiler>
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
    <default class="muscle">
      <general dyntype="filter" dynprm="0.04" gaintype="muscle" biastype="muscle" ctrlrange="0 1"/>
    </default>
  </default>

  <asset>
    <material name="skin" rgba="0.87 0.70 0.58 1"/>
    <material name="sleeve" rgba="0.25 0.35 0.55 1"/>
    <material name="torso" rgba="0.45 0.45 0.50 1"/>
    <material name="table" rgba="0.70 0.72 0.70 1"/>
  </asset>

  <worldbody>
    <light pos="0.15 0.2 1.5" dir="0 0 -1" directional="true"/>
    <camera name="top" pos="0.12 0.2 1.2" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="table" type="plane" size="0.8 0.8 0.01" pos="0.12 0.2 -0.06" material="table"/>
    <!-- trunk, seen from above: shoulders along x, chest behind the shoulder line (-y) -->
    <geom name="trunk" type="box" pos="-0.19 -0.11 -0.01" size="0.2 0.1 0.03" material="torso"/>
    <geom name="shoulder_ball" type="sphere" size="0.045" material="sleeve"/>

    <!-- shoulder crossings: wrap cylinders on the shoulder axis, origins on the torso -->
    <site name="shoulder_flexor_origin" pos="-0.15 0 0.036"/>
    <geom name="shoulder_flexor_wrap" class="wrap" pos="0 0 0.036" size="0.032 0.006"/>
    <site name="shoulder_flexor_side" class="side" pos="0 0.042 0.036"/>
    <site name="shoulder_extensor_origin" pos="-0.0606218 -0.035 0.036"/>
    <geom name="shoulder_extensor_wrap" class="wrap" pos="0 0 0.036" size="0.042 0.006"/>
    <site name="shoulder_extensor_side" class="side" pos="0.052 0 0.036"/>
    <site name="biarticular_flexor_origin" pos="-0.15 0 0.048"/>
    <geom name="biarticular_flexor_shoulder_wrap" class="wrap" pos="0 0 0.048" size="0.019 0.006"/>
    <site name="biarticular_flexor_shoulder_side" class="side" pos="0 0.029 0.048"/>
    <site name="biarticular_extensor_origin" pos="-0.0606218 -0.035 0.048"/>
    <geom name="biarticular_extensor_shoulder_wrap" class="wrap" pos="0 0 0.048" size="0.039 0.006"/>
    <site name="biarticular_extensor_shoulder_side" class="side" pos="0.049 0 0.048"/>

    <body name="upper_arm">
      <joint name="shoulder" type="hinge" axis="0 0 1" range="-0.34906585 2.61799388" damping="0.025"/>
      <inertial pos="0.11 0 0" mass="1.4" diaginertia="0.001 0.00806 0.00806"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" material="sleeve"/>
      <site name="shoulder_flexor_insertion" pos="0.05 0 0.036"/>
      <site name="shoulder_extensor_insertion" pos="0.06 0 0.036"/>
      <site name="biarticular_flexor_via_proximal" pos="0.042 0 0.048"/>
      <site name="biarticular_flexor_via_distal" pos="0.15 0 0.048"/>
      <site name="biarticular_extensor_via_proximal" pos="0.06 0 0.048"/>
      <site name="biarticular_extensor_via_distal" pos="0.18 0 0.048"/>

      <!-- elbow crossings: wrap cylinders on the elbow axis, proximal sites on the upper arm -->
      <site name="elbow_flexor_origin" pos="0.15 0 0.036"/>
      <geom name="elbow_flexor_wrap" class="wrap" pos="0.3 0 0.036" size="0.019 0.006"/>
      <site name="elbow_flexor_side" class="side" pos="0.3 0.029 0.036"/>
      <site name="elbow_extensor_origin" pos="0.18 0 0.036"/>
      <geom name="elbow_extensor_wrap" class="wrap" pos="0.3 0 0.036" size="0.019 0.006"/>
      <site name="elbow_extensor_side" class="side" pos="0.3251147 -0.0145 0.036"/>
      <geom name="biarticular_flexor_elbow_wrap" class="wrap" pos="0.3 0 0.048" size="0.022 0.006"/>
      <site name="biarticular_flexor_elbow_side" class="side" pos="0.3 0.032 0.048"/>
      <geom name="biarticular_extensor_elbow_wrap" class="wrap" pos="0.3 0 0.048" size="0.022 0.006"/>
      <site name="biarticular_extensor_elbow_side" class="side" pos="0.3277128 -0.016 0.048"/>

      <body name="forearm" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" range="0 2.61799388" damping="0.025"/>
        <inertial pos="0.16 0 0" mass="1.0" diaginertia="0.001 0.0194 0.0194"/>
        <geom name="elbow_ball" type="sphere" size="0.033" material="sleeve"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0.245 0 0" size="0.025" material="skin"/>
        <geom name="palm" type="ellipsoid" pos="0.28 0 0" size="0.045 0.034 0.016" material="skin"/>
        <geom name="fingers" type="capsule" fromto="0.305 0 0 0.315 0 0" size="0.018" material="skin"/>
        <geom name="thumb" type="capsule" fromto="0.265 0.028 0 0.295 0.048 0" size="0.009" material="skin"/>
        <!-- end effector at l2 = 0.33 m from the elbow (Table 3; the authors' EndEffectorPos) -->
        <site name="hand" pos="0.33 0 0" size="0.008" group="1" rgba="0.8 0.1 0.1 1"/>
        <site name="elbow_flexor_insertion" pos="0.042 0 0.036"/>
        <site name="elbow_extensor_insertion" pos="0.0259808 -0.015 0.036"/>
        <site name="biarticular_flexor_insertion" pos="0.043 0 0.048"/>
        <site name="biarticular_extensor_insertion" pos="0.0259808 -0.015 0.048"/>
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
    <spatial name="biarticular_flexor_tendon">
      <site site="biarticular_flexor_origin"/>
      <geom geom="biarticular_flexor_shoulder_wrap" sidesite="biarticular_flexor_shoulder_side"/>
      <site site="biarticular_flexor_via_proximal"/>
      <site site="biarticular_flexor_via_distal"/>
      <geom geom="biarticular_flexor_elbow_wrap" sidesite="biarticular_flexor_elbow_side"/>
      <site site="biarticular_flexor_insertion"/>
    </spatial>
    <spatial name="biarticular_extensor_tendon">
      <site site="biarticular_extensor_origin"/>
      <geom geom="biarticular_extensor_shoulder_wrap" sidesite="biarticular_extensor_shoulder_side"/>
      <site site="biarticular_extensor_via_proximal"/>
      <site site="biarticular_extensor_via_distal"/>
      <geom geom="biarticular_extensor_elbow_wrap" sidesite="biarticular_extensor_elbow_side"/>
      <site site="biarticular_extensor_insertion"/>
    </spatial>
    <!-- off-diagonal joint viscosity B12 = B21 = 0.025 N·m·s/rad (see header); not a muscle -->
    <fixed name="joint_viscosity" damping="0.025">
      <joint joint="shoulder" coef="1"/>
      <joint joint="elbow" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="shoulder_flexor" tendon="shoulder_flexor_tendon" class="muscle"
             gainprm="0.75 1.05 700 200 0.5 1.6 10 1.3 1.2" biasprm="0.75 1.05 700 200 0.5 1.6 10 1.3 1.2"/>
    <general name="shoulder_extensor" tendon="shoulder_extensor_tendon" class="muscle"
             gainprm="0.75 1.05 382 200 0.5 1.6 10 1.3 1.2" biasprm="0.75 1.05 382 200 0.5 1.6 10 1.3 1.2"/>
    <general name="elbow_flexor" tendon="elbow_flexor_tendon" class="muscle"
             gainprm="0.75 1.05 572 200 0.5 1.6 10 1.3 1.2" biasprm="0.75 1.05 572 200 0.5 1.6 10 1.3 1.2"/>
    <general name="elbow_extensor" tendon="elbow_extensor_tendon" class="muscle"
             gainprm="0.75 1.05 445 200 0.5 1.6 10 1.3 1.2" biasprm="0.75 1.05 445 200 0.5 1.6 10 1.3 1.2"/>
    <general name="biarticular_flexor" tendon="biarticular_flexor_tendon" class="muscle"
             gainprm="0.75 1.05 159 200 0.5 1.6 10 1.3 1.2" biasprm="0.75 1.05 159 200 0.5 1.6 10 1.3 1.2"/>
    <general name="biarticular_extensor" tendon="biarticular_extensor_tendon" class="muscle"
             gainprm="0.75 1.05 318 200 0.5 1.6 10 1.3 1.2" biasprm="0.75 1.05 318 200 0.5 1.6 10 1.3 1.2"/>
  </actuator>

  <keyframe>
    <key name="reach_start" qpos="0.34906585 2.24586773"/>
    <key name="reach_end" qpos="0.95012725 1.17774761"/>
  </keyframe>
</mujoco>
