<!--
  Hogan's (1984) inverted forearm: keep the forearm upright against gravity for 5 s, the second
  study of Berret, Verdel, Burdet & Jean (2024), Fig 2, "scenario with a load attached to the hand"
  of its reference [21] (Berret & Jean 2020). One hinge, an elbow flexor and extensor with Hogan's
  activation-dependent viscoelastic torques (the wrist's Eq. 28 form). Units: SI (m, kg, s, rad,
  N·m). [21]'s numbers are not in the texts at hand, so every parameter below comes from the
  literature named beside it; nothing was tuned.

  POSTURE AND FRAME. Upper arm horizontal on a support (visual only, along +x from the elbow to
  the shoulder), forearm vertical above the elbow. Hinge "elbow" at the origin, axis +y; qpos = θ
  = 0 is the forearm upright, the unstable equilibrium; θ > 0 is flexion (the forearm tips toward
  the shoulder, +x). Gravity (0, 0, -9.81) m/s² acts. The camera "side" looks along +y at the
  vertical x-z plane of motion.

  DYNAMICS (what MuJoCo computes with this file):
      I θ'' = m g lc sin θ + τ1 - τ2 - b θ'                       (gravity destabilises)
      τ1 = a1 (kn - ks θ - kd θ'),  τ2 = a2 (kn + ks θ + kd θ')    (Hogan; paper 000 Eq. 28, θr = 0)
      a_i' = (u_i - a_i)/ρ,  u_i ∈ [0, 1]                          (paper 000 Eq. 27)
  MuJoCo form, exactly as mjmodels/wrist.xml: each actuator is a <general> on a fixed tendon
  L = coef·θ (coef +1 flexor, -1 extensor), dyntype "filter" (act' = (ctrl - act)/dynprm[0]),
  gaintype "affine": force = act·(gainprm[0] + gainprm[1] L + gainprm[2] L'), gainprm =
  [kn, -ks, -kd]; the joint torque is coef·force, which is τ1 - τ2 above. Net stiffness about the
  upright: ks (a1 + a2) - m g lc, so the upright is unstable without activation and stable with
  co-activation a1 + a2 > m g lc / ks = 0.414 (a1 = a2 keeps it an equilibrium).
      kn = 15 N·m, ks = 15 N·m/rad, kd = 1.5 N·m·s/rad   paper 000 Eq. 28 (values "based on
           order of magnitudes found in the literature", its refs [31] Bennett et al. 1992, elbow
           stiffness during movement, [70] Milner et al. 1995, [71]); the wrist's values
      ρ = 0.04 s                                          paper 000 Eq. 27
      b = 0.05 N·m·s/rad (joint damping)                  paper 000 Eq. 27; equal to the elbow
           term B22 = 0.05 of Li & Todorov (2004) (mjmodels/arm.xml)
  ctrlrange "0 1": u_i are normalised commands as in Eq. 27 (a_i stays in [0, 1]).

  SEGMENTS: de Leva (1996), J Biomech 29:1223-1230, adjusted Zatsiorsky-Seluyanov parameters,
  male means (Table 4 fractions; subject 73.0 kg, segment lengths forearm EJC-WJC 268.9 mm, hand
  WJC-MET3 86.2 mm). Radii of gyration k: "sagittal" (rotation in the sagittal plane, i.e. about
  the medio-lateral axis, here y: elbow flexion), "transverse" (here x), "longitudinal" (z).
      forearm  m = 0.0162·73.0 = 1.1826 kg;  CoM 0.4574·0.2689 = 0.122995 m above the elbow;
               k = (0.276, 0.265, 0.121)·0.2689 -> Iyy 0.0065138, Ixx 0.0060050, Izz 0.0012520 kg·m²
      hand     m = 0.0061·73.0 = 0.4453 kg;  wrist at 0.2689 m; CoM 0.7900·0.0862 = 0.068098 m
               above the wrist (0.336998 m above the elbow);
               k = (0.628, 0.513, 0.401)·0.0862 -> Iyy 0.0013049, Ixx 0.00087077, Izz 0.00053205
      load     1.0 kg held in the hand, centred at the hand's CoM (the grip): a solid steel ball,
               density 7850 kg/m³ -> radius 0.031214 m, I = (2/5) m r² = 0.00038972 kg·m².
               The mass is a round hand-held weight, not a value of [21] (not available here).
  Totals about the elbow: m g lc = 9.81·(1.1826·0.122995 + (0.4453 + 1.0)·0.336998) = 6.2050 N·m;
  I = Σ (Iyy + m d²) = 0.19024 kg·m².

  Replay settings: semi-implicit Euler (Euler-Maruyama for the activations); 0.5 ms divides the
  10 ms collocation step. Contacts off; geoms are visual (no mass, no contact), the inertia comes
  from <inertial> alone.
-->
<mujoco model="pendulum">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0005" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0"/>
  </visual>

  <!-- How `usooc render` films the model (keys: usooc_mj/render/settings.py). -->
  <custom>
    <text name="usooc_render" data="camera=side site=hand fps=60"/>
  </custom>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
  </default>

  <asset>
    <material name="skin" rgba="0.87 0.70 0.58 1"/>
    <material name="sleeve" rgba="0.25 0.35 0.55 1"/>
    <material name="table" rgba="0.85 0.85 0.82 1"/>
    <material name="steel" rgba="0.55 0.57 0.60 1"/>
  </asset>

  <worldbody>
    <light pos="0.1 -1 1.2" dir="0 1 -0.8" directional="true"/>
    <camera name="side" pos="0.05 -1.25 0.2" xyaxes="1 0 0 0 0 1" fovy="40"/>
    <geom name="table" type="box" pos="0.15 0 -0.06" size="0.3 0.15 0.02" material="table"/>
    <!-- upper arm resting on the support, elbow at the origin, shoulder toward +x -->
    <geom name="upper_arm" type="capsule" fromto="0 0 0 0.3 0 0" size="0.035" material="sleeve"/>

    <body name="forearm">
      <joint name="elbow" type="hinge" axis="0 1 0" damping="0.05"/>
      <inertial pos="0 0 0.122995" mass="1.1826" diaginertia="0.006005 0.0065138 0.001252"/>
      <geom name="elbow_ball" type="sphere" size="0.036" material="sleeve"/>
      <geom name="forearm" type="capsule" fromto="0 0 0 0 0 0.2689" size="0.027" material="skin"/>
      <body name="hand" pos="0 0 0.2689">
        <inertial pos="0 0 0.068098" mass="0.4453" diaginertia="0.00087077 0.0013049 0.00053205"/>
        <geom name="palm" type="box" pos="0 0 0.05" size="0.012 0.042 0.05" material="skin"/>
        <geom name="fingers" type="capsule" fromto="0.012 0 0.1 0.035 0 0.13" size="0.02" material="skin"/>
        <site name="hand" pos="0 0 0.068098" size="0.006" rgba="0.8 0.1 0.1 1"/>
        <body name="load" pos="0 0 0.068098">
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.00038972 0.00038972 0.00038972"/>
          <geom name="load" type="sphere" size="0.031214" material="steel"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="flexor_tendon"><joint joint="elbow" coef="1"/></fixed>
    <fixed name="extensor_tendon"><joint joint="elbow" coef="-1"/></fixed>
  </tendon>

  <actuator>
    <general name="flexor" tendon="flexor_tendon" dyntype="filter" dynprm="0.04"
             gaintype="affine" gainprm="15 -15 -1.5" biastype="none" ctrlrange="0 1"/>
    <general name="extensor" tendon="extensor_tendon" dyntype="filter" dynprm="0.04"
             gaintype="affine" gainprm="15 -15 -1.5" biastype="none" ctrlrange="0 1"/>
  </actuator>

  <keyframe>
    <key name="upright" qpos="0" qvel="0" act="0 0" ctrl="0 0"/>
  </keyframe>
</mujoco>
