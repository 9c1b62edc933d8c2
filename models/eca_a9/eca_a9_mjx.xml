<!-- ECA A9 for MJX (MuJoCo XLA): the vehicle of eca_a9.xml with the fluid model and integrator MJX supports.
     MJX runs neither the auv_mujoco plugin nor MuJoCo's ellipsoid fluid model (implicitfast with fluid forces is
     refused; any other integrator silently applies the inertia-box model of every body). So here, as in C MuJoCo:
     - integrator Euler (implicit in joint damping, as in MJX);
     - the inertia-box fluid model, on purpose (no geom has a fluidshape), so that C MuJoCo and MJX compute the same
       forces. That model gives each body the drag of the box with the body's inertia: the mass layout below is
       chosen for the boxes it implies, with the composite mass, CoG and inertia of eca_a9.xml unchanged:
       * hull inertial: a 1 kg box 1.98 x 0.123067 x 0.123067 m at CO, whose face drag 0.5 rho A u|u| with the
         fins' and the cob's equals eca_a9.xml's surge drag, 8.004 u|u| N at 1 m/s;
       * ballast0..5: the rest of the hull's mass, six 11.28 kg point masses in pairs along the principal axes of
         the remaining inertia (a point mass has a vanishing box, so no drag);
       * fin inertials: 10 g plates 0.1 x 0.001 x 0.092 m (chord, thickness, span) at the fin box centre, so that
         each fin's normal-face drag gives a flat-plate side force ~ u^2 sin(delta)|sin(delta)|.
     What differs from plain eca_a9.xml (README, "MJX variant", has the measured figures): no added-mass terms, no
     Kutta lift on hull or fins (the fin force grows as delta|delta|, not delta), crossflow and rotational drag of
     boxes. The thrust actuator and its calibration are eca_a9.xml's: the same steady speeds.
     No <custom> block: auv_mujoco.hydro does not run in MJX. Frames as in eca_a9.xml; the hull at the origin. -->
<mujoco model="eca_a9_mjx">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- Sea water (20 C): density kg/m^3, dynamic viscosity Pa s, for the inertia-box fluid model. -->
  <option timestep="0.01" integrator="Euler" density="1027" viscosity="0.00108" gravity="0 0 -9.81"/>

  <default>
    <default class="eca_a9">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="hull_paint"/>
      </default>
      <default class="collision">
        <!-- Invisible collision primitives; massless, and no fluidshape: the fluid forces are the bodies'. -->
        <geom group="3" density="0" rgba="0.8 0.2 0.2 0.3"/>
      </default>
      <default class="fin">
        <joint type="hinge" axis="0 0 1" range="-1.3963 1.3963" armature="0.05" damping="1.0"/>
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
    <body name="hull" childclass="eca_a9">
      <freejoint name="root"/>
      <!-- The drag box: I = m/12 (Ly^2 + Lz^2, Lx^2 + Lz^2, Lx^2 + Ly^2) for Lx = 1.98 m, Ly = Lz = 0.123067 m. -->
      <inertial pos="0 0 0" mass="1" diaginertia="0.00252425397 0.327962127 0.327962127"/>
      <geom name="hull_visual" class="visual" type="mesh" mesh="hull"/>
      <geom name="hull_fluid" class="collision" type="ellipsoid" size="0.99 0.115 0.115"/>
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
      <!-- 67.66 kg in six point masses (inertia box (6e-6 / 11.28)^0.5 m < 1 mm: no fluid force): with the drag
           box, cob and fins, the composite of eca_a9.xml (69.7 kg at CO, diag(0.6, 30, 30.5) kg m^2). -->
      <body name="ballast0" pos="1.1460837 0 -0.000885800122">
        <inertial pos="0 0 0" mass="11.2766667" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast1" pos="-1.14520995 0 -0.000887831957">
        <inertial pos="0 0 0" mass="11.2766667" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast2" pos="0.000436874612 -0.155913241 -0.00088681604">
        <inertial pos="0 0 0" mass="11.2766667" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast3" pos="0.000436874612 0.155913241 -0.00088681604">
        <inertial pos="0 0 0" mass="11.2766667" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast4" pos="0.000436914044 0 -0.0453547237">
        <inertial pos="0 0 0" mass="11.2766667" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast5" pos="0.000436835179 0 0.0435810916">
        <inertial pos="0 0 0" mass="11.2766667" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <!-- Fins as in eca_a9.xml; inertial: the plate 0.1 x 0.001 x 0.092 m of 10 g at the fin box centre. -->
      <body name="fin0" pos="-0.70777 -0.07876 0.078586" quat="0.921575 0.381722 -0.065252 -0.027028">
        <joint name="fin0" class="fin"/>
        <inertial pos="-0.025 0 0.046" mass="0.01" diaginertia="7.05416667e-06 1.53866667e-05 8.33416667e-06"/>
        <geom name="fin0_visual" class="visual" type="mesh" mesh="fin" material="fin_paint"/>
        <geom name="fin0_fluid" class="collision" type="box" size="0.05 0.0085 0.046" pos="-0.025 0 0.046"/>
      </body>
      <body name="fin1" pos="-0.70777 -0.07876 -0.078586" quat="0.381719 0.921576 -0.027029 -0.065252">
        <joint name="fin1" class="fin"/>
        <inertial pos="-0.025 0 0.046" mass="0.01" diaginertia="7.05416667e-06 1.53866667e-05 8.33416667e-06"/>
        <geom name="fin1_visual" class="visual" type="mesh" mesh="fin" material="fin_paint"/>
        <geom name="fin1_fluid" class="collision" type="box" size="0.05 0.0085 0.046" pos="-0.025 0 0.046"/>
      </body>
      <body name="fin2" pos="-0.70777 0.07876 -0.078586" quat="-0.381719 0.921576 0.027029 -0.065252">
        <joint name="fin2" class="fin"/>
        <inertial pos="-0.025 0 0.046" mass="0.01" diaginertia="7.05416667e-06 1.53866667e-05 8.33416667e-06"/>
        <geom name="fin2_visual" class="visual" type="mesh" mesh="fin" material="fin_paint"/>
        <geom name="fin2_fluid" class="collision" type="box" size="0.05 0.0085 0.046" pos="-0.025 0 0.046"/>
      </body>
      <body name="fin3" pos="-0.70777 0.07876 0.078586" quat="0.921575 -0.381722 -0.065252 0.027028">
        <joint name="fin3" class="fin"/>
        <inertial pos="-0.025 0 0.046" mass="0.01" diaginertia="7.05416667e-06 1.53866667e-05 8.33416667e-06"/>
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
    <!-- eca_a9.xml's plain thrust: T = (0.0024 + 0.01822 u) w N in [0, 110.25] N, w rad/s, u surge speed at the
         site (m/s). -->
    <general name="thruster" site="thruster" gear="1 0 0 0 0 0" dyntype="filterexact" dynprm="0.1"
             gaintype="affine" gainprm="0.0024 0 0.01822" forcerange="0 110.25" ctrlrange="-1500 1500"/>
  </actuator>

  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <velocimeter name="velocity" site="imu"/>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <framepos name="depth" objtype="site" objname="pressure_port"/>
  </sensor>
</mujoco>
