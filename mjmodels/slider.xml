<!--
  A cart on a spring pulled by two antagonist filter actuators: the linear model of the study-file
  example (studies/slider.toml, README "Your own study"; the MJCF of issue 13 with a camera, a light,
  a floor and a site added for `usooc render`, none of which changes the dynamics). Linear dynamics
  and state-independent noise, so Problem 1's moments are exact for it.
-->
<mujoco model="slider">
  <option timestep="0.001" integrator="Euler" gravity="0 0 0"/>
  <custom>
    <text name="usooc_render" data="camera=top site=cart fps=60"/>
  </custom>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <camera name="top" pos="0 -0.9 1.2" xyaxes="1 0 0 0 0.8 0.6" fovy="60"/>
    <geom name="floor" type="plane" size="1 1 0.01" pos="0 0 -0.06" rgba="0.85 0.85 0.82 1" contype="0" conaffinity="0"/>
    <body name="cart">
      <joint name="slide" type="slide" axis="1 0 0" stiffness="20" damping="2"/>
      <geom type="box" size="0.05 0.05 0.05" mass="0.5" rgba="0.25 0.35 0.55 1"/>
      <site name="cart" pos="0 0 0.05" size="0.01" rgba="0.8 0.1 0.1 1"/>
    </body>
  </worldbody>
  <tendon><fixed name="t_push"><joint joint="slide" coef="1"/></fixed>
          <fixed name="t_pull"><joint joint="slide" coef="-1"/></fixed></tendon>
  <actuator>
    <general name="push" tendon="t_push" ctrlrange="0 1" dyntype="filter" dynprm="0.05" gainprm="10"/>
    <general name="pull" tendon="t_pull" ctrlrange="0 1" dyntype="filter" dynprm="0.05" gainprm="10"/>
  </actuator>
</mujoco>
