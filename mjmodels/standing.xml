<!--
  Standing balance: the inverted pendulum of Van Wouwe, Ting & De Groote (2022), "paper 001" (PLoS
  Comput Biol 18(6):e1009338, Methods "Standing balance", Eq. 14-17, Table 1), on a platform that
  does not rotate, actuated by two antagonistic ankle muscles, soleus (SOL) and tibialis anterior
  (TA), with MuJoCo's own muscle force and paper 001's first-order activation. Units: SI (m, kg, s,
  rad, N, N·m).

  FRAME. Ankle axis through the origin along +y; x anterior (the toes point to +x), z up. Hinge
  "ankle", axis +y: qpos = q = 0 is the body upright (the unstable equilibrium), q > 0 a forward
  lean (the body's top moves toward +x; dorsiflexion of the ankle). Gravity (0, 0, -9.81) m/s² is
  on. The foot and the platform are the world body: the platform neither rotates nor moves in this
  file. Platform translations (paper 001, Table 2) act on the pendulum as the fictitious torque of
  Eq. 14, m l cos(q) ẍ_SS, which the study applies as additive joint-torque noise
  (usooc_mj.noise.MotorNoise.joint_additive; studies/standing_balance/README.md). Platform
  rotations are not modelled (the README says why). With no platform dof, the ankle angle relative
  to the platform and the body's absolute angle are the same state q.

  PENDULUM (paper 001: "an inverted pendulum (IP) model (mass: 70kg, length: 1m)"; Eq. 14,
  q'' = (m g l sin q + T_SOL+TA)/(m l² + I)):
      m = 70 kg, its centre of mass at l = 1.0 m above the ankle on the body's axis (site "com").
      I (Eq. 14's pendulum inertia about the centre of mass) is not given in paper 001; we take the
      point mass, I = 0.01 kg·m² about each axis through the centre of mass (MuJoCo needs a
      positive inertia; 0.014 % of m l² = 70 kg·m²). Moment of inertia about the ankle:
      m l² + I = 70.01 kg·m²; gravity torque m g l sin q = 686.7 sin q N·m.

  MUSCLES. MuJoCo's muscle force (gaintype and biastype "muscle": MuJoCo's force-length (FL),
  force-velocity (FV) and passive (FP) curves, RIGID tendon), each pulling a spatial
  tendon, with paper 001's first-order activation a' = (e - a)/τ, τ = 0.150 s ("a time constant
  (τ) of 150ms lumping together sensory and motor delays"): dyntype "filter", dynprm = 0.15 (as
  mjmodels/arm.xml writes its own 0.04 s). ctrl = the excitation e in [0, 1]; act = a is not
  clamped (no actrange), so the linear-Gaussian model of the study and its replay agree.
  Table 1 of paper 001 (soleus and tibialis anterior of OpenSim 3.3 gait10dof18musc) and where
  each number went:
                                   soleus     tibialis anterior
      F_ISO [N]                    5137       3000
      l_T^s (tendon slack) [m]     0.2514     0.2228
      l_M^o (optimal fibre) [m]    0.0528     0.1028
      α (optimal pennation) [rad]  0.4364     0.0873
      β (fibre damping)            0.01       0.01
  MuJoCo's muscle has no pennation and no tendon: its force acts along the actuator length L (the
  tendon's length, the whole muscle-tendon unit), F = -F0·[a·FL(L̃)·FV(Ṽ) + FP(L̃)] with
  L̃ = range0 + (L - lengthrange0)/L0, L0 = (lengthrange1 - lengthrange0)/(range1 - range0),
  Ṽ = L'/(L0·vmax). With a rigid tendon and the pennation held at α (paper 001's tendons are
  rigid too, Methods; in its muscle model, De Groote et al. 2016, the pennation varies with fibre
  length), the fibre's normalised length is
  l_M/l_M^o = (L - l_T^s)/(l_M^o cos α) and the tendon force F_ISO cos α at optimal length, so:
      F0 = gainprm[2] = F_ISO·cos α             SOL 4655.556 N     TA 2988.575 N
      L0 = l_M^o·cos α                          SOL 0.0478515 m    TA 0.1024085 m
      lengthrange = l_T^s + (range0, range1)·L0 with range = (0.75, 1.05) (MuJoCo's default):
                                                SOL 0.2872887 0.3016441   TA 0.2996064 0.3303289
        (given explicitly: MuJoCo's compiler then keeps it, and L̃ = (L - l_T^s)/L0 exactly)
      vmax = gainprm[6] = 10 (L0/s, i.e. 10 l_M^o/s of fibre velocity, as paper 001's ṽ_M,max = 10
        of Table 3 and De Groote et al. 2016, its ref. [22]; Table 1 gives none)
      β: fibre damping F_ISO·β·ṽ_M with ṽ_M = v_M/(10 l_M^o), which along a rigid tendon with fixed
        pennation is the tendon damping F_ISO·β/(10 l_M^o): SOL 97.29 N·s/m, TA 29.18 N·s/m,
        written as the spatial tendons' damping (0.24 and 0.05 N·m·s/rad at the ankle)
      lmin 0.5, lmax 1.6, fpmax 1.3, fvmax 1.2: MuJoCo's defaults, written out (gainprm = biasprm =
        range, force, scale, lmin, lmax, vmax, fpmax, fvmax).
  What MuJoCo's muscle cannot represent: a compliant tendon (paper 001 uses rigid ones too, so
  nothing is lost); the pennation angle changing with fibre length (held at α: at the upright
  fibre length 0.9 l_M^o the soleus' true cos α is 0.883 against 0.906); De Groote et al.'s FL/FV/FP
  curves (MuJoCo's piecewise quadratics instead); and Eq. 11's short-range stiffness, a spring
  F_SRS = k_SRS·F_ISO·a·(l_M - l_M,mean)/l_M^o in parallel with the fibre about its mean length,
  which needs a force proportional to the activation and linear in the length about a set point
  beside the FL curve: the study gives its first-order equivalent by steepening the FL curve about
  the upright length (studies/standing_balance/__init__.py, `add_short_range_stiffness`; its README).

  PATHS AND MOMENT ARMS. Each tendon runs from a site on the foot (world) round a cylinder coaxial
  with the ankle (in the world body) to a site on the pendulum, all in one sagittal plane (soleus
  at y = +0.03, tibialis anterior at y = -0.03); the soleus wraps the back of its cylinder, the
  tibialis anterior the front (sidesites). While a string is wrapped its length changes by exactly
  R per radian, so the moment arms are constant, r = R:
      soleus     R = 0.050 m (plantarflexor: L = 0.2944664 + 0.05 q, lengthens with forward lean)
      tibialis   R = 0.040 m (dorsiflexor:   L = 0.3149677 - 0.04 q)
      muscle     foot site (x, z)            cylinder   body site (x, z) at q = 0   sidesite (x, z)
      soleus     (-0.0239414, -0.0657785)    R 0.050    (-0.05, 0.2231497)          (-0.08, 0)
      tibialis   ( 0.0181173, -0.0676148)    R 0.040    ( 0.04, 0.2436642)          ( 0.08, 0)
  (foot sites at 0.07 m from the axis, 160° and 165° from +z toward the back and the front; the
  body sites' heights solved for the upright lengths below.) Both stay wrapped for q in [-25°,
  +19°] (the tibialis lifts off its cylinder at +19°, beyond which its arm grows; the study counts
  a replayed trial that reaches |q| = 20° as fallen). Ankle moment arms near neutral of about 5 cm (Achilles tendon) and 4 cm
  (tibialis anterior) are typical of in vivo measurements (e.g. Maganaris et al. 1998, 2000);
  paper 001 fits r(q) = a + b c cos(c q) to gait10dof18musc and does not give the coefficients,
  so their small variation with q is left out.
  Upright lengths L(0): SOL 0.2944664 m, TA 0.3149677 m = l_T^s + 0.9·L0, i.e. both fibres at
  L̃ = 0.9 of their optimal length on the ascending limb of the FL curve (FL = 0.92, slope 1.6 per
  unit L̃), where paper 001's S1 text places the soleus ("operating on the ascending limb"); the
  value 0.9, and the same for both muscles, is our choice (paper 001's fits are not in the text).
  At q = 0 each muscle's stiffness per unit activation (rigid tendon, constant arm) is
  F0·FL'(0.9)/L0·r²: SOL 389.2, TA 74.7 N·m/rad, against the gravity torque's 686.7 N·m/rad; its
  damping per unit activation F0·FL(0.9)·FV'(0)/(vmax·L0)·r²: SOL 44.8, TA 8.6 N·m·s/rad; its torque
  per unit activation F0·FL(0.9)·r: SOL 214.2, TA 110.0 N·m.

  POSTURE. Keyframe "upright": q = 0, q' = 0, activations and excitations 0.

  Replay settings: semi-implicit Euler (Euler-Maruyama for the activations and the joint-torque
  noise); timestep 1 ms (the closed-loop eigenvalues of the study's solutions have |λ| < 7 1/s:
  the activation's 1/τ = 6.67 and the pendulum's modes). Contacts off; all geoms are visual (no
  mass, no contact), the inertia comes from <inertial> alone.
-->
<mujoco model="standing">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0"/>
  </visual>

  <!-- How `usooc render` films the model (keys: usooc_mj/render/settings.py). -->
  <custom>
    <text name="usooc_render" data="camera=side site=com fps=60"/>
  </custom>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <site size="0.008" group="4" rgba="0.9 0.9 0.2 1"/>
    <default class="wrap">
      <geom type="cylinder" group="3" rgba="0.5 0.5 0.9 0.25"/>
    </default>
    <default class="side">
      <site size="0.005" group="5" rgba="0.2 0.9 0.9 1"/>
    </default>
    <tendon width="0.006" rgba="0.75 0.15 0.15 1"/>
    <default class="muscle">
      <general dyntype="filter" dynprm="0.15" gaintype="muscle" biastype="muscle" ctrlrange="0 1"/>
    </default>
  </default>

  <asset>
    <material name="skin" rgba="0.87 0.70 0.58 1"/>
    <material name="cloth" rgba="0.25 0.35 0.55 1"/>
    <material name="platform" rgba="0.60 0.62 0.60 1"/>
  </asset>

  <worldbody>
    <light pos="0.5 -2 2.5" dir="-0.2 1 -1" directional="true"/>
    <camera name="side" pos="0.1 -3.2 0.9" xyaxes="1 0 0 0 0 1" fovy="40"/>
    <!-- platform and foot (the world body: neither moves in this file) -->
    <geom name="platform" type="box" pos="0.05 0 -0.09" size="0.4 0.3 0.02" material="platform"/>
    <geom name="foot" type="box" pos="0.06 0 -0.045" size="0.13 0.05 0.025" material="skin"/>
    <site name="soleus_insertion" pos="-0.0239414 0.03 -0.0657785"/>
    <geom name="soleus_wrap" class="wrap" pos="0 0.03 0" zaxis="0 1 0" size="0.05 0.008"/>
    <site name="soleus_side" class="side" pos="-0.08 0.03 0"/>
    <site name="tibialis_insertion" pos="0.0181173 -0.03 -0.0676148"/>
    <geom name="tibialis_wrap" class="wrap" pos="0 -0.03 0" zaxis="0 1 0" size="0.04 0.008"/>
    <site name="tibialis_side" class="side" pos="0.08 -0.03 0"/>

    <body name="body">
      <joint name="ankle" type="hinge" axis="0 1 0"/>
      <!-- point mass of paper 001's pendulum at l = 1 m (header) -->
      <inertial pos="0 0 1" mass="70" diaginertia="0.01 0.01 0.01"/>
      <geom name="ankle_ball" type="sphere" size="0.035" material="skin"/>
      <geom name="shank" type="capsule" fromto="0 0 0 0 0 0.45" size="0.045" material="skin"/>
      <geom name="thigh" type="capsule" fromto="0 0 0.45 0 0 0.9" size="0.065" material="cloth"/>
      <geom name="trunk" type="capsule" fromto="0 0 0.9 0 0 1.45" size="0.13" material="cloth"/>
      <geom name="head" type="sphere" pos="0 0 1.62" size="0.1" material="skin"/>
      <site name="com" pos="0 0 1" size="0.03" group="1" rgba="0.8 0.1 0.1 1"/>
      <site name="soleus_origin" pos="-0.05 0.03 0.2231497"/>
      <site name="tibialis_origin" pos="0.04 -0.03 0.2436642"/>
    </body>
  </worldbody>

  <tendon>
    <!-- damping: paper 001's fibre damping β = 0.01 along the rigid tendon (header) -->
    <spatial name="soleus_tendon" damping="97.29167">
      <site site="soleus_insertion"/>
      <geom geom="soleus_wrap" sidesite="soleus_side"/>
      <site site="soleus_origin"/>
    </spatial>
    <spatial name="tibialis_tendon" damping="29.18288">
      <site site="tibialis_insertion"/>
      <geom geom="tibialis_wrap" sidesite="tibialis_side"/>
      <site site="tibialis_origin"/>
    </spatial>
  </tendon>

  <actuator>
    <general name="soleus" tendon="soleus_tendon" class="muscle" lengthrange="0.2872887 0.3016441"
             gainprm="0.75 1.05 4655.556 200 0.5 1.6 10 1.3 1.2" biasprm="0.75 1.05 4655.556 200 0.5 1.6 10 1.3 1.2"/>
    <general name="tibialis_anterior" tendon="tibialis_tendon" class="muscle" lengthrange="0.2996064 0.3303289"
             gainprm="0.75 1.05 2988.575 200 0.5 1.6 10 1.3 1.2" biasprm="0.75 1.05 2988.575 200 0.5 1.6 10 1.3 1.2"/>
  </actuator>

  <keyframe>
    <key name="upright" qpos="0" qvel="0" act="0 0" ctrl="0 0"/>
  </keyframe>
</mujoco>
