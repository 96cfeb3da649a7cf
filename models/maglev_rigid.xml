<!--
  Berkelman, Butler & Hollis (IROS 1995) magnetic levitation haptic wrist (the IBM "magic
  wrist", Hollis, Salcudean & Allan 1991): one levitated body, the FLOTOR (a hexagonal box of
  six flat copper coils with a ball grip on top), inside a STATOR carrying the magnets.
  Source numbers: ../shared/seeds/001_*.txt, decoded in ../shared/seeds/README.md.

  Units: SI (m, kg, s, rad, A). compiler angle="radian": MJCF otherwise reads angles (hinge
  ranges, euler) in DEGREES and a range written in radians silently becomes tiny.

  Degrees of freedom: 3 slides (x, y, z) then 3 hinges (rx, ry, rz) about the flotor's centre
  of mass, so qpos = the pose (x, y, z, and X-Y-Z Euler angles; within +-3.5 deg these equal
  the rotation vector to 0.1 %). docs/measured-facts.md: slide+hinge joints with limits run at
  349 k / 216 k steps/s free / in the stops, a free joint in a cage of box contacts at
  124 k / 56 k (2.8-3.9x slower, and soft): the cheap joints are used, and the stator gap is a
  set of linear constraints (fixed tendons with limits) on the flotor's corners, see <tendon>.

  Actuation: six Lorentz actuators. A flat coil in the gap field of its magnet pair carries
  current i and feels F = n B L i in the plane of the coil, perpendicular to the current
  (Hollis & Salcudean 1993). Each is a MuJoCo site actuator: a force of gain x act along its
  coil site's local z at the coil's centre. The 6x6 current-to-wrench map is NOT written here:
  hapticbed.devices.maglev computes it from actuator_moment (mju_sparse2dense) at the home
  pose. Arrangement (guess in detail, "hexagonal arrangement of the Lorentz actuators",
  Berkelman Sec. 6): one coil in each of the six vertical faces of the hexagonal box,
  alternately pushing vertically (coils 0, 2, 4: lift and the two tilting torques) and
  horizontally along the face (coils 1, 3, 5: the two horizontal forces and the torque about
  the vertical), so that the map has full rank.
-->
<mujoco model="maglev">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>

  <!-- 0.1 ms physics step (hapticbed default: 10 substeps per 1 kHz servo tick). Contacts are
       off: the walls are virtual and the stator gap is a constraint on the joints (below). -->
  <option timestep="0.0001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <asset>
    <material name="copper" rgba="0.78 0.45 0.2 1"/>
    <material name="frame" rgba="0.75 0.75 0.8 1"/>
    <material name="magnet" rgba="0.25 0.25 0.3 1"/>
  </asset>

  <default>
    <!-- Stator clearance: stiff stops. solref 0.5 ms (5x the timestep; a metal-on-metal stop,
         guess) and a near-rigid impedance, as the fivebar's closure. -->
    <default class="gap">
      <tendon limited="true" range="-0.005 0.005" solreflimit="0.0005 1" solimplimit="0.99 0.999 0.001"/>
    </default>
    <!-- Residual stiffness with zero gains: 0.01 N/mm = 10 N/m (Berkelman Sec. 5, ribbon
         cables and field non-uniformity, measured with a gram scale). Eddy-current damping
         0.2 N s/m (guess: the paper names it a disturbance but gives no number). -->
    <default class="trans">
      <joint type="slide" stiffness="10" damping="0.2"/>
    </default>
    <!-- Rotational residuals (guess): the same cables at ~30 mm lever arm,
         10 N/m x 0.03^2 = 0.009 N m/rad; eddy damping 0.2 x 0.03^2 = 1.8e-4 N m s/rad.
         Rotation range +-3.5 deg = +-0.061087 rad in all directions (Berkelman abstract);
         it is a joint limit (exact at the centre; the corner constraints below make it
         couple with translation). -->
    <default class="rot">
      <joint type="hinge" stiffness="0.009" damping="0.00018" limited="true" range="-0.061087 0.061087"
             solreflimit="0.0005 1" solimplimit="0.99 0.999 0.001"/>
    </default>
    <!-- Lorentz actuator: ctrl = coil current (A), force = k_f act with k_f = 2.0 N/A (guess:
         n B L of a ~100-turn coil, 0.4 T gap, 50 mm active length). Current limit 4.9 A: with
         k_f = 2 N/A one coil gives 9.8 N, the three vertical coils lift 29.4 N = the 9.4 N
         weight + the 20 N payload (Berkelman Sec. 5). The scenario's allocator applies the
         thermal derating on top (hapticbed.devices.maglev). Amplifier: first-order lag,
         0.16 ms time constant = 1 kHz bandwidth (guess: a current-mode amplifier on a coil of
         a few mH; Berkelman lists "amplifier saturation and time constant" as a limit). -->
    <default class="coil">
      <general gear="0 0 1 0 0 0" gainprm="2.0" ctrlrange="-4.9 4.9" dyntype="filterexact" dynprm="0.00016"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 0.5" dir="0 0 -1"/>
    <!-- Reference frame of the operator's hand (site actuators with refsite): the ball grip's
         home position, so that hand coordinates are displacements of the grip. -->
    <site name="origin" pos="0 0 0.04857" size="0.003"/>

    <!-- Stator (visual only): base plate and the six magnet assemblies straddling the coils
         (gap 2 x 5 mm around each coil, guess consistent with the +-5 mm range). -->
    <geom name="stator_base" type="cylinder" size="0.095 0.004" pos="0 0 -0.05" material="magnet"
          contype="0" conaffinity="0"/>
    <geom name="magnet0" type="box" size="0.006 0.03 0.022" pos="0.0718 0 -0.00643" euler="0 0 0" material="magnet" contype="0" conaffinity="0"/>
    <geom name="magnet1" type="box" size="0.006 0.03 0.022" pos="0.0359 0.0622 -0.00643" euler="0 0 1.047198" material="magnet" contype="0" conaffinity="0"/>
    <geom name="magnet2" type="box" size="0.006 0.03 0.022" pos="-0.0359 0.0622 -0.00643" euler="0 0 2.094395" material="magnet" contype="0" conaffinity="0"/>
    <geom name="magnet3" type="box" size="0.006 0.03 0.022" pos="-0.0718 0 -0.00643" euler="0 0 3.141593" material="magnet" contype="0" conaffinity="0"/>
    <geom name="magnet4" type="box" size="0.006 0.03 0.022" pos="-0.0359 -0.0622 -0.00643" euler="0 0 4.188790" material="magnet" contype="0" conaffinity="0"/>
    <geom name="magnet5" type="box" size="0.006 0.03 0.022" pos="0.0359 -0.0622 -0.00643" euler="0 0 5.235988" material="magnet" contype="0" conaffinity="0"/>

    <!-- Flotor. Body origin = its centre of mass (every z below is measured from it). Weight
         9.4 N -> 0.9582 kg (Berkelman Sec. 5). The mass split is a guess that adds up to it:
         six coils 6 x 80 g, hexagonal top frame 100 g, bottom frame with the photodiode boards
         178.2 g, ball grip 200 g. The inertia is computed by MuJoCo from these shapes
         (inertiafromgeom), not typed in. Geometry: the coils sit on the faces of a hexagon of
         apothem a = 57.82 mm, chosen so that the same 9.8 N coils give both capacities:
         three tangential coils at a give 3 x 9.8 N x a = 1.7 N m about the vertical
         (Berkelman Sec. 5). The geometric centre of the box is 6.43 mm above the centre of
         mass (the grip is heavy), hence the -0.00643 offsets. -->
    <body name="flotor" pos="0 0 0">
      <joint name="x" class="trans" axis="1 0 0"/>
      <joint name="y" class="trans" axis="0 1 0"/>
      <joint name="z" class="trans" axis="0 0 1"/>
      <joint name="rx" class="rot" axis="1 0 0"/>
      <joint name="ry" class="rot" axis="0 1 0"/>
      <joint name="rz" class="rot" axis="0 0 1"/>
      <!-- Coils: 56 x 40 x 4 mm flat coils, one per face, face normal at 60 k deg. -->
      <geom name="coil0" type="box" size="0.002 0.028 0.020" pos="0.057823 0.000000 -0.00643" euler="0 0 0.000000" mass="0.080" material="copper"/>
      <geom name="coil1" type="box" size="0.002 0.028 0.020" pos="0.028912 0.050076 -0.00643" euler="0 0 1.047198" mass="0.080" material="copper"/>
      <geom name="coil2" type="box" size="0.002 0.028 0.020" pos="-0.028911 0.050076 -0.00643" euler="0 0 2.094395" mass="0.080" material="copper"/>
      <geom name="coil3" type="box" size="0.002 0.028 0.020" pos="-0.057823 0.000000 -0.00643" euler="0 0 3.141593" mass="0.080" material="copper"/>
      <geom name="coil4" type="box" size="0.002 0.028 0.020" pos="-0.028912 -0.050076 -0.00643" euler="0 0 4.188790" mass="0.080" material="copper"/>
      <geom name="coil5" type="box" size="0.002 0.028 0.020" pos="0.028912 -0.050076 -0.00643" euler="0 0 5.235988" mass="0.080" material="copper"/>
      <geom name="top_frame" type="cylinder" size="0.060 0.0015" pos="0 0 0.01707" mass="0.100" material="frame"/>
      <geom name="bottom_frame" type="cylinder" size="0.060 0.0025" pos="0 0 -0.02993" mass="0.1782059" material="frame"/>
      <geom name="grip" type="sphere" size="0.015" pos="0 0 0.03357" mass="0.200" rgba="0.2 0.45 0.8 1"/>
      <!-- Tool point / hand attachment: top of the ball grip. -->
      <site name="handle" pos="0 0 0.04857" size="0.004" rgba="0.9 0.2 0.1 1"/>
      <!-- Lorentz force sites: at each coil's centre, local z = the coil's force direction
           (vertical for 0, 2, 4; along the face, counter-clockwise seen from above, for
           1, 3, 5). -->
      <site name="coil0" pos="0.057823 0.000000 -0.00643" zaxis="0 0 1" size="0.004" rgba="1 0.8 0 1"/>
      <site name="coil1" pos="0.028912 0.050076 -0.00643" zaxis="-0.866025 0.500000 0" size="0.004" rgba="1 0.8 0 1"/>
      <site name="coil2" pos="-0.028911 0.050076 -0.00643" zaxis="0 0 1" size="0.004" rgba="1 0.8 0 1"/>
      <site name="coil3" pos="-0.057823 0.000000 -0.00643" zaxis="-0.000000 -1.000000 0" size="0.004" rgba="1 0.8 0 1"/>
      <site name="coil4" pos="-0.028912 -0.050076 -0.00643" zaxis="0 0 1" size="0.004" rgba="1 0.8 0 1"/>
      <site name="coil5" pos="0.028912 -0.050076 -0.00643" zaxis="0.866025 0.500000 0" size="0.004" rgba="1 0.8 0 1"/>
    </body>
  </worldbody>

  <!-- Stator gap: the flotor's 12 box corners (hexagon vertices at circumradius
       2a/sqrt(3) = 66.77 mm, 30 + 60 k deg; top 18.57 mm above and bottom 31.43 mm below the
       centre of mass) each have 5 mm clearance along x, y and z (guess: the paper's +-5 mm
       translation range at zero rotation). A corner c moves by d = delta + theta x c, linear
       in the joint coordinates for small angles (error < 0.1 % of the rotation at 3.5 deg), so
       each clearance is a fixed tendon
           e . d = e . delta + theta . (c x e)   with range +-5 mm.
       Translation and rotation therefore couple at the corners as the paper says ("the full
       range of rotation is only achieved when the flotor is in the center position and full
       translation is only possible when there is no rotation", Sec. 6): e.g. at rz = 3.5 deg
       a corner has used 4.1 mm of its 5 mm. A tendon limit adds a constraint row only when a
       corner reaches its stop, like a joint limit. No slide-joint limits: the corners already
       bound each translation at +-5 mm. -->
  <tendon>
    <fixed name="corner0top_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="0.01857"/><joint joint="rz" coef="-0.0333841"/></fixed>
    <fixed name="corner0top_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="-0.01857"/><joint joint="rz" coef="0.057823"/></fixed>
    <fixed name="corner0top_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="0.0333841"/><joint joint="ry" coef="-0.057823"/></fixed>
    <fixed name="corner0bot_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="-0.03143"/><joint joint="rz" coef="-0.0333841"/></fixed>
    <fixed name="corner0bot_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="0.03143"/><joint joint="rz" coef="0.057823"/></fixed>
    <fixed name="corner0bot_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="0.0333841"/><joint joint="ry" coef="-0.057823"/></fixed>
    <fixed name="corner1top_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="0.01857"/><joint joint="rz" coef="-0.0667682"/></fixed>
    <fixed name="corner1top_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="-0.01857"/></fixed>
    <fixed name="corner1top_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="0.0667682"/></fixed>
    <fixed name="corner1bot_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="-0.03143"/><joint joint="rz" coef="-0.0667682"/></fixed>
    <fixed name="corner1bot_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="0.03143"/></fixed>
    <fixed name="corner1bot_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="0.0667682"/></fixed>
    <fixed name="corner2top_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="0.01857"/><joint joint="rz" coef="-0.0333841"/></fixed>
    <fixed name="corner2top_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="-0.01857"/><joint joint="rz" coef="-0.057823"/></fixed>
    <fixed name="corner2top_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="0.0333841"/><joint joint="ry" coef="0.057823"/></fixed>
    <fixed name="corner2bot_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="-0.03143"/><joint joint="rz" coef="-0.0333841"/></fixed>
    <fixed name="corner2bot_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="0.03143"/><joint joint="rz" coef="-0.057823"/></fixed>
    <fixed name="corner2bot_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="0.0333841"/><joint joint="ry" coef="0.057823"/></fixed>
    <fixed name="corner3top_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="0.01857"/><joint joint="rz" coef="0.0333841"/></fixed>
    <fixed name="corner3top_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="-0.01857"/><joint joint="rz" coef="-0.057823"/></fixed>
    <fixed name="corner3top_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="-0.0333841"/><joint joint="ry" coef="0.057823"/></fixed>
    <fixed name="corner3bot_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="-0.03143"/><joint joint="rz" coef="0.0333841"/></fixed>
    <fixed name="corner3bot_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="0.03143"/><joint joint="rz" coef="-0.057823"/></fixed>
    <fixed name="corner3bot_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="-0.0333841"/><joint joint="ry" coef="0.057823"/></fixed>
    <fixed name="corner4top_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="0.01857"/><joint joint="rz" coef="0.0667682"/></fixed>
    <fixed name="corner4top_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="-0.01857"/></fixed>
    <fixed name="corner4top_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="-0.0667682"/></fixed>
    <fixed name="corner4bot_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="-0.03143"/><joint joint="rz" coef="0.0667682"/></fixed>
    <fixed name="corner4bot_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="0.03143"/></fixed>
    <fixed name="corner4bot_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="-0.0667682"/></fixed>
    <fixed name="corner5top_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="0.01857"/><joint joint="rz" coef="0.0333841"/></fixed>
    <fixed name="corner5top_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="-0.01857"/><joint joint="rz" coef="0.057823"/></fixed>
    <fixed name="corner5top_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="-0.0333841"/><joint joint="ry" coef="-0.057823"/></fixed>
    <fixed name="corner5bot_x" class="gap"><joint joint="x" coef="1"/><joint joint="ry" coef="-0.03143"/><joint joint="rz" coef="0.0333841"/></fixed>
    <fixed name="corner5bot_y" class="gap"><joint joint="y" coef="1"/><joint joint="rx" coef="0.03143"/><joint joint="rz" coef="0.057823"/></fixed>
    <fixed name="corner5bot_z" class="gap"><joint joint="z" coef="1"/><joint joint="rx" coef="-0.0333841"/><joint joint="ry" coef="-0.057823"/></fixed>
  </tendon>

  <actuator>
    <general name="coil0" class="coil" site="coil0"/>
    <general name="coil1" class="coil" site="coil1"/>
    <general name="coil2" class="coil" site="coil2"/>
    <general name="coil3" class="coil" site="coil3"/>
    <general name="coil4" class="coil" site="coil4"/>
    <general name="coil5" class="coil" site="coil5"/>
  </actuator>
</mujoco>
