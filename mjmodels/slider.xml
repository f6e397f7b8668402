<!-- A cart on a spring pulled by two antagonist filter actuators: the linear example of a study file (studies/slider.toml, README "Your own study"). Linear dynamics and state-independent noise, so Problem 1's moments are exact. -->
<mujoco model="slider">
  <option timestep="0.001" integrator="Euler" gravity="0 0 0"/>
  <worldbody><body name="cart">
    <joint name="slide" type="slide" axis="1 0 0" stiffness="20" damping="2"/>
    <geom type="box" size="0.05 0.05 0.05" mass="0.5"/></body></worldbody>
  <tendon><fixed name="t_push"><joint joint="slide" coef="1"/></fixed>
          <fixed name="t_pull"><joint joint="slide" coef="-1"/></fixed></tendon>
  <actuator>
    <general name="push" tendon="t_push" ctrlrange="0 1" dyntype="filter" dynprm="0.05" gainprm="10"/>
    <general name="pull" tendon="t_pull" ctrlrange="0 1" dyntype="filter" dynprm="0.05" gainprm="10"/>
  </actuator>
</mujoco>
