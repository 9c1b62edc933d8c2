<!-- NPS AUV for MJX (MuJoCo XLA): the vehicle of nps_auv.xml with the fluid model and integrator MJX supports.
     MJX runs neither the auv_mujoco plugin nor MuJoCo's ellipsoid fluid model (implicitfast with fluid forces is
     refused; any other integrator silently applies the inertia-box model of every body). So here, as in C MuJoCo:
     - integrator Euler (implicit in joint damping, as in MJX);
     - the inertia-box fluid model, on purpose (no geom has a fluidshape), so that C MuJoCo and MJX compute the same
       forces. That model gives each body the drag of the box with the body's inertia: the mass layout below is
       chosen for the boxes it implies, with the composite mass, CoG and inertia of nps_auv.xml unchanged:
       * hull inertial: a 10 kg box 5.3 x 0.326524 x 0.326524 m at CO whose face drag, with the surfaces' and the cob's,
         equals nps_auv.xml's surge drag, 55.87 u|u| N at 1 m/s;
       * ballast0..5: the rest of the hull's mass, six 451.29 kg point masses in pairs along the principal axes of
         the remaining inertia (a point mass has a vanishing box, so no drag);
       * control-surface inertials: 1 kg plates 1 mm thick with each surface's chord and span, at its box centre,
         so that the normal-face drag gives a flat-plate force ~ u^2 sin(delta)|sin(delta)|.
     What differs from plain nps_auv.xml (README, "MJX variant", has the measured figures): no added-mass terms, no
     Kutta lift on hull or surfaces (the surface force grows as delta|delta|, not delta), crossflow and rotational
     drag of boxes. The propeller actuator and its calibration are nps_auv.xml's: the same steady speeds.
     No <custom> block: auv_mujoco.hydro does not run in MJX. Frames as in nps_auv.xml; the hull at the origin. -->
<mujoco model="nps_auv_mjx">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- Sea water: MSS rho = 1025 kg/m^3, viscosity 1.08e-3 Pa s, for the inertia-box fluid model. -->
  <option timestep="0.02" integrator="Euler" density="1025" viscosity="0.00108" gravity="0 0 -9.81"/>

  <default>
    <default class="nps_auv">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="hull_paint"/>
      </default>
      <default class="collision">
        <!-- Invisible collision primitives; massless, and no fluidshape: the fluid forces are the bodies'. -->
        <geom group="3" density="0" rgba="0.8 0.2 0.2 0.3"/>
      </default>
      <default class="surface">
        <joint type="hinge" range="-0.5 0.5" armature="20" damping="443"/>
        <geom material="fin_paint"/>
        <general dyntype="filterexact" dynprm="0.1" gaintype="fixed" gainprm="5000" biastype="affine"
                 biasprm="0 -5000 0" ctrlrange="-0.349066 0.349066"/>
      </default>
    </default>
  </default>

  <asset>
    <mesh name="hull" file="hull.stl"/>
    <mesh name="rudder" file="rudder.stl"/>
    <mesh name="stern_plane" file="stern_plane.stl"/>
    <mesh name="bow_plane" file="bow_plane.stl"/>
    <material name="hull_paint" rgba="0.2 0.25 0.3 1" specular="0.3" shininess="0.3"/>
    <material name="fin_paint" rgba="0.85 0.4 0.1 1" specular="0.3"/>
  </asset>

  <worldbody>
    <body name="hull" childclass="nps_auv">
      <freejoint name="root"/>
      <!-- The drag box: I = m/12 (Ly^2 + Lz^2, Lx^2 + Lz^2, Lx^2 + Ly^2) for Lx = 5.3 m, Ly = Lz = 0.326524 m. -->
      <inertial pos="0 0 0" mass="10" diaginertia="0.177696229 23.4971814 23.4971814"/>
      <geom name="hull_visual" class="visual" type="mesh" mesh="hull"/>
      <geom name="hull_fluid" class="collision" type="ellipsoid" size="2.65 0.6444 0.6444"/>
      <site name="imu" pos="0 0 0" size="0.05"/>
      <site name="pressure_port" pos="1.5 0 0.6" size="0.05"/>
      <site name="propeller" pos="-2.65 0 0" size="0.05"/>
      <camera name="chase" mode="track" pos="-14 0 3.5" xyaxes="0 -1 0 0.26 0 1" fovy="50"/>
      <camera name="side" mode="track" pos="0 -16 1.5" xyaxes="1 0 0 0 0.1 1" fovy="45"/>
      <camera name="bow" pos="2.7 0 0" xyaxes="0 -1 0 0 0 1" fovy="80"/>
      <body name="cob" pos="0 0 0" gravcomp="2">
        <!-- gravcomp = B / (m_cob g) = 53400 N / (2721.71 kg * 9.81 m/s^2): buoyancy at the CoB. -->
        <inertial pos="0 0 0" mass="2721.712538" diaginertia="0.01 0.01 0.01"/>
      </body>
      <!-- 2707.71 kg in six point masses (inertia box (6e-6 / 451.29)^0.5 m < 0.2 mm: no fluid force): with the
           drag box, cob and surfaces, the composite of nps_auv.xml (5443.43 kg, CoG 6.1 cm below CO). -->
      <body name="ballast0" pos="3.72642221 0.00439002712 -0.118186975">
        <inertial pos="0 0 0" mass="451.285423" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast1" pos="-3.72513894 -0.00439002712 -0.127074681">
        <inertial pos="0 0 0" mass="451.285423" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast2" pos="-0.000177509833 1.01575816 -0.439302488">
        <inertial pos="0 0 0" mass="451.285423" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast3" pos="0.00146078497 -1.01575816 0.194040832">
        <inertial pos="0 0 0" mass="451.285423" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast4" pos="-0.000905464655 0.309166259 0.869056965">
        <inertial pos="0 0 0" mass="451.285423" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="ballast5" pos="0.00218873979 -0.309166259 -1.11431862">
        <inertial pos="0 0 0" mass="451.285423" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <!-- Surfaces as in nps_auv.xml; inertial: a 1 kg plate, 1 mm thick, with the surface's planform. -->
      <body name="rudder" pos="-2.2 0 0">
        <joint name="rudder" class="surface" axis="0 0 -1"/>
        <!-- both blades: chord 0.45 m, span 2 x 0.3 m -->
        <inertial pos="-0.1375 0 0" mass="1" diaginertia="0.0300000833 0.046875 0.0168750833"/>
        <geom name="rudder_upper" class="visual" type="mesh" mesh="rudder" pos="0 0 0.21" material="fin_paint"/>
        <geom name="rudder_lower" class="visual" type="mesh" mesh="rudder" pos="0 0 -0.21" quat="0 1 0 0"
              material="fin_paint"/>
        <geom name="rudder_upper_fluid" class="collision" type="box" size="0.225 0.033 0.15" pos="-0.1375 0 0.36"/>
        <geom name="rudder_lower_fluid" class="collision" type="box" size="0.225 0.033 0.15" pos="-0.1375 0 -0.36"/>
      </body>
      <body name="stern_planes" pos="-2.2 0 0">
        <joint name="stern_planes" class="surface" axis="0 -1 0"/>
        <!-- both planes: chord 0.58 m, span 2 x 0.55 m -->
        <inertial pos="-0.175 0 0" mass="1" diaginertia="0.100833417 0.0280334167 0.128866667"/>
        <geom name="stern_plane_port" class="visual" type="mesh" mesh="stern_plane" pos="0 0.21 0"
              quat="0.707107 -0.707107 0 0" material="fin_paint"/>
        <geom name="stern_plane_starboard" class="visual" type="mesh" mesh="stern_plane" pos="0 -0.21 0"
              quat="0.707107 0.707107 0 0" material="fin_paint"/>
        <geom name="stern_plane_port_fluid" class="collision" type="box" size="0.29 0.275 0.042"
              pos="-0.175 0.485 0"/>
        <geom name="stern_plane_starboard_fluid" class="collision" type="box" size="0.29 0.275 0.042"
              pos="-0.175 -0.485 0"/>
      </body>
      <body name="bow_plane_port" pos="1.6 0.6444 0">
        <joint name="bow_plane_port" class="surface" axis="0 -1 0"/>
        <inertial pos="-0.1125 0.15 0" mass="1" diaginertia="0.00750008333 0.0120334167 0.0195333333"/>
        <geom name="bow_plane_port" class="visual" type="mesh" mesh="bow_plane" quat="0.707107 -0.707107 0 0"
              material="fin_paint"/>
        <geom name="bow_plane_port_fluid" class="collision" type="box" size="0.19 0.15 0.027" pos="-0.1125 0.15 0"/>
      </body>
      <body name="bow_plane_starboard" pos="1.6 -0.6444 0">
        <joint name="bow_plane_starboard" class="surface" axis="0 -1 0"/>
        <inertial pos="-0.1125 -0.15 0" mass="1" diaginertia="0.00750008333 0.0120334167 0.0195333333"/>
        <geom name="bow_plane_starboard" class="visual" type="mesh" mesh="bow_plane"
              quat="0.707107 0.707107 0 0" material="fin_paint"/>
        <geom name="bow_plane_starboard_fluid" class="collision" type="box" size="0.19 0.15 0.027"
              pos="-0.1125 -0.15 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="rudder" joint="rudder" class="surface"/>
    <general name="stern_planes" joint="stern_planes" class="surface"/>
    <general name="bow_plane_port" joint="bow_plane_port" class="surface"/>
    <general name="bow_plane_starboard" joint="bow_plane_starboard" class="surface"/>
    <!-- nps_auv.xml's plain propulsion: T = (0.00434 + 0.0646 u) N newtons in [0, 196.92] N, N rpm, u surge speed
         at the site (m/s). -->
    <general name="propeller" site="propeller" gear="1 0 0 0 0 0" dyntype="filterexact" dynprm="0.1"
             gaintype="affine" gainprm="0.00434 0 0.0646" forcerange="0 196.92" ctrlrange="-1500 1500"/>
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
