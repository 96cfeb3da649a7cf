<!--
  1-DOF linear haptic device: a mass m on a slide with viscous damping b and optional Coulomb
  friction, driven by an ideal force actuator. This is the canonical device of Colgate &
  Schenkel (1997) and Gil et al. (2004) used for sampled-data stability studies; hapticbed sets
  m, b and the Coulomb level from the scenario (device.mass_kg, device.damping_n_s_per_m,
  device.coulomb_n) so the values below are only defaults.
-->
<mujoco model="onedof">
  <compiler angle="radian" autolimits="true"/>
  <!-- 0.1 ms physics step; contacts unused (the wall is virtual). Gravity along -z, orthogonal
       to the slide, does no work on the device; hapticbed sets it from device.gravity ("off":
       zero, "along_slide": 9.81 m/s^2 along -x, a mass falling along the slide). -->
  <option timestep="0.0001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <site name="origin" pos="0 0 0" size="0.005"/>
    <geom name="rail" type="box" size="0.2 0.005 0.005" pos="0 0 -0.02" rgba="0.3 0.3 0.3 1"/>
    <body name="slider" pos="0 0 0">
      <!-- m = 0.5 kg, b = 0.5 N s/m: defaults of the order of Colgate & Schenkel's example
           device; Coulomb friction off by default. Friction rows tightened as in fivebar.xml. -->
      <joint name="x" type="slide" axis="1 0 0" range="-0.5 0.5" damping="0.5" frictionloss="0"
             solreffriction="0.0002 1" solimpfriction="0.9999 0.9999 0.001"/>
      <!-- Inertia is explicit so m is exactly the scenario's mass. -->
      <inertial pos="0 0 0" mass="0.5" diaginertia="1e-4 1e-4 1e-4"/>
      <geom type="box" size="0.015 0.015 0.015" rgba="0.2 0.45 0.8 1" mass="0"/>
      <site name="handle" pos="0 0 0" size="0.01" rgba="0.9 0.2 0.1 1"/>
    </body>
  </worldbody>
  <actuator>
    <!-- Ideal force source (ctrl in N), 20 N limit by default (scenario: device.force_limit_n). -->
    <motor name="motor" joint="x" gear="1" ctrlrange="-20 20"/>
  </actuator>
</mujoco>
