<!--
  Two-link planar arm with six Kelvin-Voigt muscles: Katayama & Kawato (1993, Biol Cybern 69:353-362,
  p. 356-357), the musculoskeletal model of Berret et al. 2024's Fig 3-4 (its reference [42], through
  [21], Berret & Jean 2020, Fig 4). Berret's code is not public; the values are Katayama & Kawato's as
  two public code bases transcribe them, (A) a MATLAB iLQR toolbox (model_kawato_arm.m, Kawato2Dof)
  and (B) jeremiedecock/pyarm (mitrovic_muscle_model.py, mitrovic_arm_model.py, doc/article.tex), as
  ../shared/notes/kawato-arm.md sets them side by side. Every choice that is ours is marked "ours".

  SKELETON (horizontal plane: gravity off; no joint friction). Shoulder at the origin, hinges about
  z, angles from the +x axis (lateral), flexion counter-clockwise, the elbow's relative to the upper arm.
      upper arm  m1 = 1.59 kg, l1 = 0.30 m, centre of mass 0.18 m, I1 = 0.0477 kg m² about the shoulder
      forearm    m2 = 1.44 kg, l2 = 0.35 m (B, with its page number; A uses 0.30), centre of mass
                 0.21 m, I2 = 0.0588 kg m² about the elbow
  Both code bases integrate M(q) q'' + C(q, q') q' = τ with
      M11 = I1 + I2 + m2 l1² + 2 m2 l1 lc2 cos q2,  M12 = I2 + m2 l1 lc2 cos q2,  M22 = I2.
  No rigid body has all the published values: each I lies below m·lc², the least inertia about
  the joint that the mass at its centre allows (1.59·0.18² = 0.0515 > 0.0477; 1.44·0.21² = 0.0635 >
  0.0588). Ours: the bodies below give that M(q) exactly (and so the same C(q, q'), which follows
  from M in the plane), which is all the dynamics in the plane without gravity depend on:
      forearm: m2 lc2 = 0.3024 kg m as published, I2 = 0.0588 about the elbow as published, with
               mass 1.60 kg (the least that fits both is 1.555) at 0.189 m, 0.0016464 kg m² about
               its centre;
      upper arm: inertia about the shoulder I1 + I2 + m2 l1² − (0.0588 + 1.60·0.30²) = 0.0333, so that
               M11's constant is as published, with mass 1.59 kg at 0.12 m (ours), 0.010404 about its
               centre.
  At q = (45°, 70°): M11 = 0.298, M12 = 0.0898, M22 = 0.0588 kg m² (tests/test_kawato_arm.py).

  MUSCLES (order: shoulder flexor and extensor, elbow flexor and extensor, two-joint flexor and
  extensor). Each a Kelvin-Voigt element whose stiffness and viscosity are affine in its command,
      k(a) = k0 + k1 a, k0 = 810.8 N/m, k1 = 1621.6 N/m;   b(a) = b0 + b1 a, b0 = 54.1, b1 = 108.1 N s/m,
      T = k(a) (A q0 − A q + r a) − b(a) A q',   τ = Aᵀ T,
  rest length shifted by r a, r = 3.491, 3.491, 2.182, 2.182, 5.498, 5.498 cm, constant moment arms
      Aᵀ = 0.01 · [ 4.0 −4.0  0    0    2.8 −2.8 ;    shoulder
                    0    0    2.5 −2.5  3.5 −3.5 ]    elbow      (m, flexors positive),
  the layout both code bases use (the note gives the evidence for it against B's LaTeX).
  Resting offsets (ours, A's): (l_m − l_0) = A q0 at the standard posture q0 = (45°, 70°), no
  tension at q0 with a = 0 (B adds a pre-tension). T is not clamped at 0 (a muscle here can push, as
  in both code bases).
  ACTIVATION (ours): a' = (u − a)/ρ, ρ = 0.04 s, MuJoCo's dyntype "filter", the paper's first-order
  activation (Eq. 29 and the text before it) and the shipped arm's; Katayama & Kawato's u acts on the
  impedance directly, and whether Berret & Jean filtered it is not known. k, b and r act on a.

  IN MJCF. Each muscle pulls a fixed tendon of length L = −A q (coef = −A: a flexor shortens with
  flexion), so its force on the tendon is F = −T (τ = (∂L/∂q)ᵀ F = Aᵀ T). With c = A q0, L' = −A q':
      F = [−k0 c − k0 L − b0 L'] + a [−k1 c − k0 r − k1 L − b1 L'] + a² [−k1 r]
        = bias + a·gain,   bias = biasprm[0] + biasprm[1] L + biasprm[2] L'   (biastype "affine"),
                           gain = gainprm[0] + gainprm[1] L + gainprm[2] L' + gainprm[3] a.
  MuJoCo's affine gain has no term in a: the a² term of the rest length's shift, k1 r a², is the one
  that one <general> actuator cannot write. usooc_mj's MjSystem applies gainprm[3] (the actuators
  named by the custom text "usooc_activation_gain": before every evaluation and every replay step it
  writes gainprm[0] + gainprm[3]·a into gainprm[0], at the activation the step starts from), so the
  force is exact in the solver, the finite differences and the replay. MuJoCo alone (simulate, a
  viewer) ignores gainprm[3]: there the rest-length shift is k0 r a + k1 c a without the k1 r a²,
  for the two-joint muscles 89 N at a = 1 missing. The joint stiffness and viscosity do not depend
  on it: K = Aᵀ diag(k(a)) A, B = Aᵀ diag(b(a)) A (tests/test_kawato_arm.py; at a = 0
  K = [[3.866, 1.589], [1.589, 3.000]] N m/rad).
      muscle       c = A q0 (m)   biasprm[0] = −k0 c   gainprm[0] = −k1 c − k0 r   gainprm[3] = −k1 r
      shoulder fl   0.0314159       −25.472033         −79.249094                   −56.610056
      shoulder ex  −0.0314159        25.472033          22.639038                   −56.610056
      elbow fl      0.0305433       −24.764477         −67.220610                   −35.383312
      elbow ex     −0.0305433        24.764477          31.837298                   −35.383312
      two-joint fl  0.0647517       −52.500691        −149.579165                   −89.155568
      two-joint ex −0.0647517        52.500691          60.423597                   −89.155568

  POSTURE (ours, for the shipped arm study's reach): keyframe "reach_start" with the hand at
  (0, 0.2742) m, the shipped arm's start, in front of the shoulder: q = (15.04°, 130.83°);
  "reach_end" 25 cm further forward, (0, 0.5242) m: q = (50.38°, 72.75°), elbow-flexed solutions,
  the end near the standard posture. The hand is the end of the forearm (l2 = 0.35 m).

  Replay settings as the shipped arm's: semi-implicit Euler, 0.5 ms. Contacts off; geoms visual.
-->
<mujoco model="kawato_arm">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0005" integrator="Euler" gravity="0 0 0">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0"/>
  </visual>

  <custom>
    <!-- How `usooc render` films the model (keys: usooc_mj/render/settings.py). -->
    <text name="usooc_render" data="camera=top site=hand fps=60 headlight=0.1"/>
    <!-- The actuators whose gainprm[3] multiplies their activation in the gain (header, "IN MJCF"). -->
    <text name="usooc_activation_gain"
          data="shoulder_flexor shoulder_extensor elbow_flexor elbow_extensor biarticular_flexor biarticular_extensor"/>
  </custom>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <tendon width="0.003" rgba="0.75 0.15 0.15 1"/>
    <default class="muscle">
      <!-- k1, b1 through the length and velocity: gainprm = [−k1 c − k0 r, −k1, −b1, −k1 r];
           biasprm = [−k0 c, −k0, −b0] (header) -->
      <general dyntype="filter" dynprm="0.04" gaintype="affine" biastype="affine" ctrlrange="0 1"/>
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
    <camera name="top" pos="0.12 0.25 1.25" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="table" type="plane" size="0.8 0.8 0.01" pos="0.12 0.2 -0.06" material="table"/>
    <geom name="trunk" type="box" pos="-0.19 -0.11 -0.01" size="0.2 0.1 0.03" material="torso"/>
    <geom name="shoulder_ball" type="sphere" size="0.045" material="sleeve"/>
    <body name="upper_arm">
      <joint name="shoulder" type="hinge" axis="0 0 1"/>
      <inertial pos="0.12 0 0" mass="1.59" diaginertia="0.010404 0.010404 0.010404"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" material="sleeve"/>
      <body name="forearm" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1"/>
        <inertial pos="0.189 0 0" mass="1.6" diaginertia="0.0016464 0.0016464 0.0016464"/>
        <geom name="elbow_ball" type="sphere" size="0.033" material="sleeve"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0.27 0 0" size="0.025" material="skin"/>
        <geom name="palm" type="ellipsoid" pos="0.305 0 0" size="0.045 0.034 0.016" material="skin"/>
        <site name="hand" pos="0.35 0 0" size="0.008" group="1" rgba="0.8 0.1 0.1 1"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- L = −A q: coef = −(moment arm) on each joint the muscle crosses -->
    <fixed name="shoulder_flexor_tendon"><joint joint="shoulder" coef="-0.040"/></fixed>
    <fixed name="shoulder_extensor_tendon"><joint joint="shoulder" coef="0.040"/></fixed>
    <fixed name="elbow_flexor_tendon"><joint joint="elbow" coef="-0.025"/></fixed>
    <fixed name="elbow_extensor_tendon"><joint joint="elbow" coef="0.025"/></fixed>
    <fixed name="biarticular_flexor_tendon">
      <joint joint="shoulder" coef="-0.028"/><joint joint="elbow" coef="-0.035"/>
    </fixed>
    <fixed name="biarticular_extensor_tendon">
      <joint joint="shoulder" coef="0.028"/><joint joint="elbow" coef="0.035"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="shoulder_flexor" tendon="shoulder_flexor_tendon" class="muscle"
             gainprm="-79.249094 -1621.6 -108.1 -56.610056" biasprm="-25.472033 -810.8 -54.1"/>
    <general name="shoulder_extensor" tendon="shoulder_extensor_tendon" class="muscle"
             gainprm="22.639038 -1621.6 -108.1 -56.610056" biasprm="25.472033 -810.8 -54.1"/>
    <general name="elbow_flexor" tendon="elbow_flexor_tendon" class="muscle"
             gainprm="-67.220610 -1621.6 -108.1 -35.383312" biasprm="-24.764477 -810.8 -54.1"/>
    <general name="elbow_extensor" tendon="elbow_extensor_tendon" class="muscle"
             gainprm="31.837298 -1621.6 -108.1 -35.383312" biasprm="24.764477 -810.8 -54.1"/>
    <general name="biarticular_flexor" tendon="biarticular_flexor_tendon" class="muscle"
             gainprm="-149.579165 -1621.6 -108.1 -89.155568" biasprm="-52.500691 -810.8 -54.1"/>
    <general name="biarticular_extensor" tendon="biarticular_extensor_tendon" class="muscle"
             gainprm="60.423597 -1621.6 -108.1 -89.155568" biasprm="52.500691 -810.8 -54.1"/>
  </actuator>

  <keyframe>
    <key name="reach_start" qpos="0.26245849 2.28349492" act="0.0001 0.0001 0.0001 0.0001 0.0001 0.0001"/>
    <key name="reach_end" qpos="0.87936574 1.26966765" act="0.0001 0.0001 0.0001 0.0001 0.0001 0.0001"/>
  </keyframe>
</mujoco>
