<!--
  Two-link planar arm with six <muscle> actuators, written the way MuJoCo's own gallery
  (model/tendon_arm/arm26.xml) and MyoSuite write musculoskeletal models: MuJoCo's default muscle
  (activation dynamics and force curves untouched), spatial tendons from site to site wrapping a
  cylinder at the shoulder and a cylinder and a sphere at the elbow, with sidesites,
  a 2 ms timestep, no keyframes. It is the model of issue 13 section 4: a user's model that a study
  file alone must drive (studies/six_muscle_reach.toml). Units: SI (m, kg, s, rad, N, N·m).

  FRAME. Shoulder at the origin; x to the subject's right, y forward, z up. Both hinges turn about
  +z: the arm moves in the horizontal plane and gravity exerts no torque on it. "shoulder" is the
  angle of the upper arm from +x, "elbow" the angle of the forearm relative to the upper arm;
  positive = flexion (counter-clockwise seen from above). Hand (site "hand"):
  p = l1 (cos q_s, sin q_s) + l2 (cos(q_s+q_e), sin(q_s+q_e)), l1 = 0.30 m, l2 = 0.33 m.

  SEGMENTS (Van Wouwe, Ting & De Groote 2022, PLoS Comput Biol 18(6):e1009338, Table 3, from Li &
  Todorov 2004; the segments of mjmodels/arm.xml, whose header converts Table 3's inertias about
  the joint to MuJoCo's about the centre of mass): upper arm 1.4 kg, centre of mass 0.11 m,
  Izz 0.00806 kg·m²; forearm and hand 1.0 kg, 0.16 m, 0.0194 kg·m². Joint damping 0.05 N·m·s/rad
  (the diagonal of the same paper's joint viscosity; the off-diagonal term is left out, as a
  gallery model would).

  MUSCLES (isometric forces from Table 3 of the paper above; everything else MuJoCo's default:
  dyntype "muscle" with time constants (0.01, 0.04) s scaled by the activation and switched at
  ctrl = act (tausmooth 0, which stalls a Newton solve: the study file smooths the solver's copy
  only, `[solver] tausmooth`), FL/FV/FP curves, length ranges computed by the compiler over the
  joint ranges):
      name  crosses           F0 [N]   path
      SF    shoulder          700      origin s0 -> shoulder cylinder (sidesite x2) -> s1
      SE    shoulder          382      origin s0 -> shoulder cylinder (sidesite x0) -> s2
      EF    elbow             572      s3 -> elbow cylinder (sidesite x3) -> s7
      EE    elbow             445      s4 -> elbow cylinder (sidesite x1) -> s8
      BF    shoulder, elbow   159      s0 -> shoulder cylinder (x2) -> s5 -> elbow sphere (x3) -> s7
      BE    shoulder, elbow   318      s0 -> shoulder cylinder (x0) -> s6 -> elbow sphere (x1) -> s8
  The cylinders and the sphere are coaxial with the hinges, so a wrapped moment arm is the radius
  (shoulder 0.032 m, elbow cylinder 0.02 m, elbow sphere 0.025 m). Over the joint ranges: SF 3.2 ->
  4.5 cm (lifts off the cylinder at 58° shoulder flexion), BF 3.2 -> 12.9 cm at the shoulder (free
  above 4°), SE and BE wrapped at 3.2 cm over the reach (up to 5.6 cm where they lift off, below
  -11°); at the elbow EF and BF run free (5.4 cm near 80°, falling to 1 cm at full flexion, where the
  insertion nears the origin), EE and BE stay wrapped (2.0 and 2.5 cm). No lift-off falls inside the
  reach of studies/six_muscle_reach.toml (shoulder 20-46°, elbow 82-129°): a lift-off is a kink in
  the slope of the moment arm, which a Newton solve's iterates would cross. Every muscle has a
  sidesite, placed so that its sites stay within ±150° of it over the joint range: without one
  MuJoCo wraps the shorter way, which flips a flexor to the far side near extension; and it drops
  a wrap whose end site passes the sidesite's antipode. The moment arms are continuous over the
  joint ranges.

  JOINT RANGES. shoulder [-30°, 120°], elbow [0°, 140°].
  Replay: MuJoCo's default Euler integrator at the 2 ms timestep (usooc check says what that costs
  against the 5 ms fastest activation time constant).
-->
<mujoco model="six_muscle_arm">
  <compiler angle="degree" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.002"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <rgba haze=".3 .3 .3 1"/>
  </visual>

  <!-- How `usooc render` films the model (keys: usooc_mj/render/settings.py). -->
  <custom>
    <text name="usooc_render" data="camera=top site=hand fps=60"/>
  </custom>

  <default>
    <joint type="hinge" axis="0 0 1" damping="0.05"/>
    <muscle ctrlrange="0 1"/>
    <site size="0.006"/>
    <tendon width="0.004" rgba=".8 .2 .2 1"/>
    <default class="wrap">
      <geom rgba=".5 .1 .8 .4" group="1" contype="0" conaffinity="0"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".25 .25 .25" rgb2=".3 .3 .3" width="512" height="512"
             mark="cross" markrgb=".8 .8 .8"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light directional="true" diffuse=".8 .8 .8" specular=".2 .2 .2" pos="0 0 3" dir="0 0 -1"/>
    <camera name="top" pos="0.1 0.25 1.3" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="floor" type="plane" pos="0 0 -0.3" size="1 1 0.01" material="grid"/>

    <site name="s0" pos="-0.15 0 0"/>
    <site name="x0" pos="0.045 -0.078 0" rgba="0 .7 0 1" group="1"/>  <!-- 0.09 m @ -60° -->
    <site name="x2" pos="0.045 0.078 0" rgba="0 .7 0 1" group="1"/>   <!-- 0.09 m @ 60° -->

    <body name="upper_arm">
      <joint name="shoulder" range="-30 120"/>
      <inertial pos="0.11 0 0" mass="1.4" diaginertia="0.001 0.00806 0.00806"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" rgba=".5 .1 .1 1"/>
      <geom name="shoulder_wrap" class="wrap" type="cylinder" size="0.032 0.03"/>
      <site name="s1" pos="0.045 0 0"/>
      <site name="s2" pos="0.09 -0.035 0"/>
      <site name="s3" pos="0.15 0.03 0"/>
      <site name="s4" pos="0.18 -0.012 0"/>
      <site name="s5" pos="0.12 0.05 0"/>
      <site name="s6" pos="0.15 -0.035 0"/>
      <site name="x1" pos="0.3346 -0.02 0" rgba="0 .7 0 1" group="1"/>  <!-- 0.04 m @ -30° from the elbow -->
      <site name="x3" pos="0.32 0.0346 0" rgba="0 .7 0 1" group="1"/>   <!-- 0.04 m @ 60° from the elbow -->

      <body name="forearm" pos="0.3 0 0">
        <joint name="elbow" range="0 140"/>
        <inertial pos="0.16 0 0" mass="1.0" diaginertia="0.001 0.0194 0.0194"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0.3 0 0" size="0.025" rgba=".5 .1 .1 1"/>
        <geom name="elbow_wrap" class="wrap" type="cylinder" size="0.02 0.03"/>
        <geom name="elbow_sphere" class="wrap" type="sphere" size="0.025"/>
        <site name="s7" pos="0.05 0.02 0"/>
        <site name="s8" pos="0.026 -0.015 0"/>
        <site name="hand" pos="0.33 0 0" size="0.01" rgba="0 .7 0 1"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="SF">
      <site site="s0"/>
      <geom geom="shoulder_wrap" sidesite="x2"/>
      <site site="s1"/>
    </spatial>
    <spatial name="SE">
      <site site="s0"/>
      <geom geom="shoulder_wrap" sidesite="x0"/>
      <site site="s2"/>
    </spatial>
    <spatial name="EF">
      <site site="s3"/>
      <geom geom="elbow_wrap" sidesite="x3"/>
      <site site="s7"/>
    </spatial>
    <spatial name="EE">
      <site site="s4"/>
      <geom geom="elbow_wrap" sidesite="x1"/>
      <site site="s8"/>
    </spatial>
    <spatial name="BF" rgba=".4 .6 .4 1">
      <site site="s0"/>
      <geom geom="shoulder_wrap" sidesite="x2"/>
      <site site="s5"/>
      <geom geom="elbow_sphere" sidesite="x3"/>
      <site site="s7"/>
    </spatial>
    <spatial name="BE" rgba=".4 .6 .4 1">
      <site site="s0"/>
      <geom geom="shoulder_wrap" sidesite="x0"/>
      <site site="s6"/>
      <geom geom="elbow_sphere" sidesite="x1"/>
      <site site="s8"/>
    </spatial>
  </tendon>

  <actuator>
    <muscle name="SF" tendon="SF" force="700"/>
    <muscle name="SE" tendon="SE" force="382"/>
    <muscle name="EF" tendon="EF" force="572"/>
    <muscle name="EE" tendon="EE" force="445"/>
    <muscle name="BF" tendon="BF" force="159"/>
    <muscle name="BE" tendon="BE" force="318"/>
  </actuator>
</mujoco>
