<!--
  Wrist of Berret, Verdel, Burdet & Jean (2024), Eq. 27-29: one hinge driven by a flexor and an
  extensor with first-order activation and Hogan's (1984) viscoelastic muscle torques (Eq. 28).

  The single source of truth for the wrist study. Units: SI (m, kg, s, rad, N·m).

  Eq. 27   I θ'' = τ1 − τ2 − b θ' + τp(t) ξ        I = 0.01 kg·m², b = 0.05 N·m·s/rad
           a_i'  = (u_i − a_i)/ρ                    ρ = 0.04 s,  u_i ∈ [0, 1]
  Eq. 28   τ1 = a1 [kn − ks(θ − θr) − kd(θ' − θr')]  kn = 15 N·m, ks = 15 N·m/rad,
           τ2 = a2 [kn + ks(θ − θr) + kd(θ' − θr')]  kd = 1.5 N·m·s/rad

  MuJoCo form of Eq. 28: each muscle pulls a fixed tendon of length L = coef·θ (coef = +1 for the
  flexor, −1 for the extensor) with force gain·act, gaintype="affine":
      gain = gainprm[0] + gainprm[1]·L + gainprm[2]·L'   with gainprm = [kn, −ks, −kd]
  which is Eq. 28 for θr = 0. The minimum-jerk reference θr(t) is not a model constant: the study
  declares it (usooc_mj.mjsystem.AffineGainReference), and the engine rewrites
      gainprm[0](t) = kn + ks·Lr(t) + kd·Lr'(t),   Lr = coef·θr
  before every evaluation and every simulation step. The file alone is the wrist held around θ = 0.

  The hinge axis is vertical (the forearm lies on a table) and the hand's centre of mass sits on the
  axis, so gravity exerts no torque, as in Eq. 27. The inertia about the axis comes from <inertial>
  alone; the geoms are visual only (no mass, no contacts).
-->
<mujoco model="wrist">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <!-- Replay settings: semi-implicit Euler is Euler–Maruyama for the activations; 0.5 ms divides
       the 10 ms collocation step of the study. -->
  <option timestep="0.0005" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0"/>
  </visual>

  <!-- How `usooc render` films the wrist (see usooc_mj/render/settings.py): camera, traced site, frame rate, and
       a dimmer headlight so that the skin is not washed out under the table light. -->
  <custom>
    <text name="usooc_render" data="camera=top site=fingertip fps=60 headlight=0.1"/>
  </custom>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
  </default>

  <asset>
    <material name="skin" rgba="0.87 0.70 0.58 1"/>
    <material name="sleeve" rgba="0.25 0.35 0.55 1"/>
    <material name="table" rgba="0.85 0.85 0.82 1"/>
  </asset>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <camera name="top" pos="0.05 0 0.75" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="table" type="plane" size="0.5 0.5 0.01" pos="0 0 -0.04" material="table"/>
    <!-- forearm, fixed, along −x from the wrist centre at the origin -->
    <geom name="forearm" type="capsule" fromto="-0.26 0 0 -0.02 0 0" size="0.028" material="sleeve"/>
    <body name="hand" pos="0 0 0">
      <joint name="wrist" type="hinge" axis="0 0 1" damping="0.05"/>
      <inertial pos="0 0 0" mass="0.4" diaginertia="0.01 0.01 0.01"/>
      <geom name="palm" type="box" pos="0.055 0 0" size="0.045 0.038 0.012" material="skin"/>
      <geom name="fingers" type="capsule" fromto="0.1 0 0 0.175 0 0" size="0.026" material="skin"/>
      <geom name="thumb" type="capsule" fromto="0.03 0.035 0 0.075 0.06 0" size="0.011" material="skin"/>
      <!-- middle fingertip, 19.7 cm from the wrist centre (mean hand length of the participants) -->
      <site name="fingertip" pos="0.197 0 0" size="0.006" rgba="0.8 0.1 0.1 1"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="flexor_tendon"><joint joint="wrist" coef="1"/></fixed>
    <fixed name="extensor_tendon"><joint joint="wrist" coef="-1"/></fixed>
  </tendon>

  <actuator>
    <general name="flexor" tendon="flexor_tendon" dyntype="filter" dynprm="0.04"
             gaintype="affine" gainprm="15 -15 -1.5" biastype="none" ctrlrange="0 1"/>
    <general name="extensor" tendon="extensor_tendon" dyntype="filter" dynprm="0.04"
             gaintype="affine" gainprm="15 -15 -1.5" biastype="none" ctrlrange="0 1"/>
  </actuator>
</mujoco>
