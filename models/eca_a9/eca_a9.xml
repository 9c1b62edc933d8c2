<!-- ECA A9 torpedo AUV (X-rudder, 4 independent tail fins, stern thruster).
     Numbers: UUV Simulator eca_a9_description (see README.md for every source and derivation).
     Frames: world z up; body FLU (x forward, y port, z up); body origin CO = centre of gravity. -->
<mujoco model="eca_a9">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- Sea water (20 C): density kg/m^3, dynamic viscosity Pa s. Used by MuJoCo's own fluid model;
       the auv_mujoco plugin switches it off while attached and applies the Fossen model instead. -->
  <option timestep="0.01" integrator="implicitfast" density="1027" viscosity="0.00108" gravity="0 0 -9.81"/>

  <default>
    <default class="eca_a9">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="hull_paint"/>
      </default>
      <default class="collision">
        <!-- Invisible primitives (Menagerie's "collision" class) carry collisions and MuJoCo's ellipsoid fluid
             forces. fluidcoef = blunt drag, slender drag, angular drag, Kutta lift, Magnus lift. Streamlined
             surfaces: small blunt drag. The hull's coefficients give the plugin's surge drag, 8.0 u|u| N
             (README, "Plain MuJoCo"). -->
        <geom group="3" density="0" fluidshape="ellipsoid" fluidcoef="0.01 0.25 1.5 1.0 1.0" rgba="0.8 0.2 0.2 0.3"/>
      </default>
      <default class="fin">
        <!-- Span-axis hinge, +-80 deg mechanical range (UUV Simulator joint limit). armature and damping make
             the stiff servo integrate stably at 10 ms; the servo tracks the lagged command within ~0.02 rad. -->
        <joint type="hinge" axis="0 0 1" range="-1.3963 1.3963" armature="0.05" damping="1.0"/>
        <!-- First-order command lag, tau = 0.1 s (UUV Simulator fin dynamics), then a position servo. -->
        <general dyntype="filterexact" dynprm="0.1" gaintype="fixed" gainprm="10" biastype="affine"
                 biasprm="0 -10 0" ctrlrange="-1.3963 1.3963"/>
      </default>
    </default>
  </default>

  <asset>
    <mesh name="hull" file="hull.stl"/>
    <mesh name="fin" file="fin.stl"/>
    <material name="hull_paint" rgba="0.95 0.75 0.1 1" specular="0.4" shininess="0.5"/>
    <material name="fin_paint" rgba="0.15 0.15 0.15 1" specular="0.3"/>
  </asset>

  <worldbody>
    <body name="hull" childclass="eca_a9" simple="false">
      <freejoint name="root"/>
      <!-- 1 kg sits at the centre of buoyancy in body "cob" (its gravcomp is the buoyancy); the hull carries
           the rest so that the composite has the published mass 69.7 kg, CoG at CO and inertia
           diag(0.6, 30, 30.5) kg m^2 (Izz reduced from 35: README, "Mass properties"). -->
      <inertial pos="0.0004156 0 -0.0008739" mass="68.66"
                fullinertia="0.5953872 29.97547 30.47912 0 -2.493404e-05 0"/>
      <geom name="hull_visual" class="visual" type="mesh" mesh="hull"/>
      <geom name="hull_fluid" class="collision" fluidcoef="0.00856 0.00428 1.5 1.0 1.0" type="ellipsoid" size="0.99 0.115 0.115"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <site name="pressure_port" pos="0.5 0 0.1" size="0.01"/>
      <site name="thruster" pos="-0.9676 0 0" size="0.02"/>
      <camera name="chase" mode="track" pos="-4.5 0 1.2" xyaxes="0 -1 0 0.26 0 1" fovy="50"/>
      <camera name="side" mode="track" pos="0 -5 0.5" xyaxes="1 0 0 0 0.1 1" fovy="45"/>
      <camera name="bow" pos="1.05 0 0" xyaxes="0 -1 0 0 0 1" fovy="80"/>
      <body name="cob" pos="0 0 0.06" gravcomp="69.8358737213278">
        <!-- gravcomp = B / (m_cob g) = 685.087 N / (1 kg * 9.81 m/s^2): the buoyancy, applied at the CoB. -->
        <inertial pos="0 0 0" mass="1" diaginertia="1e-5 1e-5 1e-5"/>
      </body>
      <!-- Fins: joint origins and orientations from eca_a9_base.xacro; fin frame x = chord (forward),
           y = normal (lift direction for +deflection), z = span (outboard). -->
      <body name="fin0" pos="-0.70777 -0.07876 0.078586" quat="0.921575 0.381722 -0.065252 -0.027028">
        <joint name="fin0" class="fin"/>
        <inertial pos="0 0 0.04" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="fin0_visual" class="visual" type="mesh" mesh="fin" material="fin_paint"/>
        <geom name="fin0_fluid" class="collision" type="box" size="0.05 0.0085 0.046" pos="-0.025 0 0.046"/>
      </body>
      <body name="fin1" pos="-0.70777 -0.07876 -0.078586" quat="0.381719 0.921576 -0.027029 -0.065252">
        <joint name="fin1" class="fin"/>
        <inertial pos="0 0 0.04" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="fin1_visual" class="visual" type="mesh" mesh="fin" material="fin_paint"/>
        <geom name="fin1_fluid" class="collision" type="box" size="0.05 0.0085 0.046" pos="-0.025 0 0.046"/>
      </body>
      <body name="fin2" pos="-0.70777 0.07876 -0.078586" quat="-0.381719 0.921576 0.027029 -0.065252">
        <joint name="fin2" class="fin"/>
        <inertial pos="0 0 0.04" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="fin2_visual" class="visual" type="mesh" mesh="fin" material="fin_paint"/>
        <geom name="fin2_fluid" class="collision" type="box" size="0.05 0.0085 0.046" pos="-0.025 0 0.046"/>
      </body>
      <body name="fin3" pos="-0.70777 0.07876 0.078586" quat="0.921575 -0.381722 -0.065252 0.027028">
        <joint name="fin3" class="fin"/>
        <inertial pos="0 0 0.04" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="fin3_visual" class="visual" type="mesh" mesh="fin" material="fin_paint"/>
        <geom name="fin3_fluid" class="collision" type="box" size="0.05 0.0085 0.046" pos="-0.025 0 0.046"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="fin0" joint="fin0" class="fin"/>
    <general name="fin1" joint="fin1" class="fin"/>
    <general name="fin2" joint="fin2" class="fin"/>
    <general name="fin3" joint="fin3" class="fin"/>
    <!-- ctrl = rotor speed w (rad/s), +forward. First-order lag 0.1 s. The plugin applies T = 4.9e-5 w|w| N
         (its steady speed is 0.002475 w m/s). Plain MuJoCo: T = (g0 + g2 u) w, u = the surge speed at the
         site (m/s), g0 = 0.0024 N/(rad/s), g2 = 0.01822 N s/(m rad); against the hull's 8.0 u|u| N this cruises
         within 5 % of the plugin from 25 % to 100 % command (README, "Plain MuJoCo"). forcerange: no astern
         thrust (which the u term would turn into a runaway astern) and at most the plugin's 110.25 N at 1500 rad/s.
         The plugin zeroes gainprm (its force is then 0, inside forcerange). -->
    <general name="thruster" site="thruster" gear="1 0 0 0 0 0" dyntype="filterexact" dynprm="0.1"
             gaintype="affine" gainprm="0.0024 0 0.01822" forcerange="0 110.25" ctrlrange="-1500 1500"/>
  </actuator>

  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <velocimeter name="velocity" site="imu"/>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <!-- World position of the pressure port: depth = -z (m). -->
    <framepos name="depth" objtype="site" objname="pressure_port"/>
  </sensor>

  <custom>
    <!-- Read by auv_mujoco.hydro (README "Hydrodynamic parameters"). Positions: body FLU, m.
         Matrices: Fossen FRD as published (row-major). -->
    <text name="hydro_model" data="uuvsim"/>
    <text name="hydro_body" data="hull"/>
    <text name="hydro_controls" data="fin0 fin1 fin2 fin3 thruster"/>
    <numeric name="hydro_rho" data="1027"/>                         <!-- kg/m^3, eca_a9_base.xacro -->
    <numeric name="hydro_volume" data="0.06799987704121499"/>       <!-- m^3, eca_a9_base.xacro -->
    <numeric name="hydro_cob" data="0 0 0.06"/>                     <!-- m, FLU, eca_a9_base.xacro -->
    <!-- kg, kg m, kg m^2: eca_a9_base.xacro <added_mass> -->
    <numeric name="hydro_added_mass" data="4 0 0 0 0 0  0 95 0 0 0 0  0 0 75 0 0 0  0 0 0 0.4 0 0  0 0 0 0 27 0  0 0 0 0 0 32"/>
    <!-- N s^2/m etc.: <linear_damping_forward_speed>, tau = |u_r| D nu_r -->
    <numeric name="hydro_damping_forward_speed"
             data="-8 0 0 0 0 0  0 -162 0 0 0 150  0 0 -108 0 -100 0  0 0 0 -13 0 0  0 0 37 0 -20 0  0 -34 0 0 0 -32"/>
    <numeric name="hydro_fin_area" data="0.04155"/>                 <!-- m^2, eca_a9_snippets.xacro -->
    <numeric name="hydro_fin_lift_slope" data="13.98"/>             <!-- 1/rad, cla -->
    <numeric name="hydro_fin_stall_angle" data="0.174533"/>         <!-- rad, alpha_stall -->
    <numeric name="hydro_rotor_constant" data="0.000049"/>          <!-- N s^2, thruster Basic conversion -->
  </custom>
</mujoco>
