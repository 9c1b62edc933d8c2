<!-- 5.3 m NPS vehicle of Healey & Lienard (1993) as in Fossen's MSS npsauv.m (current version, 2024/2025):
     rudder, stern planes, port and starboard bow planes, propeller. See README.md for every source.
     Frames: world z up; body FLU (x forward, y port, z up); body origin CO = centre of buoyancy. -->
<mujoco model="nps_auv">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- Sea water: MSS rho = 1025 kg/m^3, viscosity 1.08e-3 Pa s. MuJoCo's own fluid model uses them; the
       auv_mujoco plugin switches it off while attached and applies the Healey & Lienard model instead. -->
  <option timestep="0.02" integrator="implicitfast" density="1025" viscosity="0.00108" gravity="0 0 -9.81"/>

  <default>
    <default class="nps_auv">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="hull_paint"/>
      </default>
      <default class="collision">
        <!-- Invisible primitives (Menagerie's "collision" class) carry collisions and MuJoCo's ellipsoid fluid
             forces. fluidcoef = blunt drag, slender drag, angular drag, Kutta lift, Magnus lift. Streamlined
             surfaces: small blunt drag. The hull's coefficients give 55.9 u|u| N of surge drag, the plugin's
             r2 Cd0 u|u| = 55.4 u|u| N within 1 % (README, "Plain MuJoCo"). -->
        <geom group="3" density="0" fluidshape="ellipsoid" fluidcoef="0.01 0.02 1.5 1.0 1.0" rgba="0.8 0.2 0.2 0.3"/>
      </default>
      <default class="surface">
        <!-- A 1 kg control surface on a stiff servo; armature and damping keep it stable at 20 ms. -->
        <joint type="hinge" range="-0.5 0.5" armature="20" damping="443"/>
        <geom material="fin_paint"/>
        <!-- +-20 deg, first-order lag 0.1 s (MSS), then a position servo. -->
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
    <body name="hull" childclass="nps_auv" simple="false">
      <freejoint name="root"/>
      <!-- Composite (hull + cob + 4 surfaces): m = W/g = 5443.43 kg, CoG 6.1 cm below CO, inertia of MSS
           about CO moved to the CoG (README, "Mass properties"). -->
      <inertial pos="0.0004415 0 -0.1221796" mass="2717.712538"
                fullinertia="1996.0223 13531.42 13570.791 -13.58 -13.726615 13.58"/>
      <geom name="hull_visual" class="visual" type="mesh" mesh="hull"/>
      <geom name="hull_fluid" class="collision" fluidcoef="0.01137 0.00568 1.5 1.0 1.0" type="ellipsoid" size="2.65 0.6444 0.6444"/>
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
      <!-- Joint axes are the FRD axes of the Healey deflections written in FLU, so a positive joint angle is a
           positive delta: rudder about -z (delta_r > 0 turns to port), planes about -y (delta > 0 pitches the
           bow down for the stern planes and gives an upward force at the bow planes). -->
      <body name="rudder" pos="-2.2 0 0">
        <joint name="rudder" class="surface" axis="0 0 -1"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
        <geom name="rudder_upper" class="visual" type="mesh" mesh="rudder" pos="0 0 0.21" material="fin_paint"/>
        <geom name="rudder_lower" class="visual" type="mesh" mesh="rudder" pos="0 0 -0.21" quat="0 1 0 0"
              material="fin_paint"/>
        <geom name="rudder_upper_fluid" class="collision" type="box" size="0.225 0.033 0.15" pos="-0.1375 0 0.36"/>
        <geom name="rudder_lower_fluid" class="collision" type="box" size="0.225 0.033 0.15" pos="-0.1375 0 -0.36"/>
      </body>
      <body name="stern_planes" pos="-2.2 0 0">
        <joint name="stern_planes" class="surface" axis="0 -1 0"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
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
        <inertial pos="0 0.13 0" mass="1" diaginertia="0.05 0.05 0.05"/>
        <geom name="bow_plane_port" class="visual" type="mesh" mesh="bow_plane" quat="0.707107 -0.707107 0 0"
              material="fin_paint"/>
        <geom name="bow_plane_port_fluid" class="collision" type="box" size="0.19 0.15 0.027" pos="-0.1125 0.15 0"/>
      </body>
      <body name="bow_plane_starboard" pos="1.6 -0.6444 0">
        <joint name="bow_plane_starboard" class="surface" axis="0 -1 0"/>
        <inertial pos="0 -0.13 0" mass="1" diaginertia="0.05 0.05 0.05"/>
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
    <!-- ctrl = shaft speed N (rpm), first-order lag 0.1 s. The plugin applies Healey's r2 Cd0 (0.012 n)^2 (n rad/s;
         its steady speed is 0.012 n = 0.0012566 N m/s). Plain MuJoCo: T = (g0 + g2 u) N, u = the surge speed at
         the site (m/s), g0 = 0.00434 N/rpm, g2 = 0.0646 N s/(m rpm); against the hull's 55.9 u|u| N this cruises
         within 5 % of the plugin from 25 % to 100 % command (README, "Plain MuJoCo"). forcerange: no astern
         thrust (which the u term would turn into a runaway astern) and at most the plugin's 196.92 N at 1500 rpm.
         The plugin zeroes gainprm (its force is then 0, inside forcerange). -->
    <general name="propeller" site="propeller" gear="1 0 0 0 0 0" dyntype="filterexact" dynprm="0.1"
             gaintype="affine" gainprm="0.00434 0 0.0646" forcerange="0 196.92" ctrlrange="-1500 1500"/>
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
    <!-- Read by auv_mujoco.hydro (README "Hydrodynamic parameters"). Coefficients: MSS npsauv.m (current),
         non-dimensional, Fossen FRD. Positions: body FLU, m. -->
    <text name="hydro_model" data="healey1993"/>
    <text name="hydro_body" data="hull"/>
    <text name="hydro_controls" data="rudder stern_planes bow_plane_port bow_plane_starboard propeller"/>
    <numeric name="hydro_L" data="5.3"/>                    <!-- m -->
    <numeric name="hydro_rho" data="1025"/>                 <!-- kg/m^3 -->
    <numeric name="hydro_buoyancy" data="53400"/>           <!-- N, B = W -->
    <numeric name="hydro_cob" data="0 0 0"/>                <!-- m, FLU: CO = CB -->
    <numeric name="hydro_Cd0" data="0.00385"/>              <!-- propulsion drag coefficient -->
    <numeric name="hydro_prop_speed_ratio" data="0.012"/>   <!-- m/s per rad/s: eta = 0.012 n / u -->
    <numeric name="hydro_Ct_coeff" data="0.008"/>           <!-- Ct = 0.008 L^2 eta|eta| / 2 -->
    <numeric name="hydro_Cdy" data="0.5"/>                  <!-- crossflow drag coefficients -->
    <numeric name="hydro_Cdz" data="0.6"/>
    <numeric name="hydro_crossflow_height" data="0.53"/>    <!-- m, MSS Hx -->
    <numeric name="hydro_crossflow_width" data="0.53"/>     <!-- m, MSS Bx -->
    <numeric name="hydro_crossflow_strips" data="11"/>      <!-- stations -L/2 : L/10 : L/2 -->
    <numeric name="hydro_coef_Xpp" data="7.0e-3"/> <numeric name="hydro_coef_Xqq" data="-1.5e-2"/> <numeric name="hydro_coef_Xrr" data="4.0e-3"/> <numeric name="hydro_coef_Xpr" data="7.5e-4"/>
    <numeric name="hydro_coef_Xudot" data="-7.6e-3"/> <numeric name="hydro_coef_Xwq" data="-2.0e-1"/> <numeric name="hydro_coef_Xvp" data="-3.0e-3"/> <numeric name="hydro_coef_Xvr" data="2.0e-2"/>
    <numeric name="hydro_coef_Xqds" data="2.5e-2"/> <numeric name="hydro_coef_Xqdb2" data="-1.3e-3"/> <numeric name="hydro_coef_Xrdr" data="-1.0e-3"/> <numeric name="hydro_coef_Xvv" data="5.3e-2"/>
    <numeric name="hydro_coef_Xww" data="1.7e-1"/> <numeric name="hydro_coef_Xvdr" data="1.7e-3"/> <numeric name="hydro_coef_Xwds" data="4.6e-2"/> <numeric name="hydro_coef_Xwdb2" data="0.5e-2"/>
    <numeric name="hydro_coef_Xdsds" data="-1.0e-2"/> <numeric name="hydro_coef_Xdrdr" data="-1.0e-2"/> <numeric name="hydro_coef_Xqdsn" data="2.0e-3"/> <numeric name="hydro_coef_Xwdsn" data="3.5e-3"/>
    <numeric name="hydro_coef_Xdsdsn" data="-1.6e-3"/>
    <numeric name="hydro_coef_Ypdot" data="1.2e-4"/> <numeric name="hydro_coef_Yrdot" data="1.2e-3"/> <numeric name="hydro_coef_Ypq" data="4.0e-3"/> <numeric name="hydro_coef_Yqr" data="-6.5e-3"/>
    <numeric name="hydro_coef_Yvdot" data="-5.5e-2"/> <numeric name="hydro_coef_Yp" data="3.0e-3"/> <numeric name="hydro_coef_Yr" data="3.0e-2"/> <numeric name="hydro_coef_Yvq" data="2.4e-2"/>
    <numeric name="hydro_coef_Ywp" data="2.3e-1"/> <numeric name="hydro_coef_Ywr" data="-1.9e-2"/> <numeric name="hydro_coef_Yv" data="-1.0e-1"/> <numeric name="hydro_coef_Yvw" data="6.8e-2"/>
    <numeric name="hydro_coef_Ydr" data="2.7e-2"/>
    <numeric name="hydro_coef_Zqdot" data="-6.8e-3"/> <numeric name="hydro_coef_Zpp" data="1.3e-4"/> <numeric name="hydro_coef_Zpr" data="6.7e-3"/> <numeric name="hydro_coef_Zrr" data="-7.4e-3"/>
    <numeric name="hydro_coef_Zwdot" data="-2.4e-1"/> <numeric name="hydro_coef_Zq" data="-1.4e-1"/> <numeric name="hydro_coef_Zvp" data="-4.8e-2"/> <numeric name="hydro_coef_Zvr" data="4.5e-2"/>
    <numeric name="hydro_coef_Zw" data="-3.0e-1"/> <numeric name="hydro_coef_Zvv" data="-6.8e-2"/> <numeric name="hydro_coef_Zds" data="-7.3e-2"/> <numeric name="hydro_coef_Zdb2" data="-1.3e-2"/>
    <numeric name="hydro_coef_Zqn" data="-2.9e-3"/> <numeric name="hydro_coef_Zwn" data="-5.1e-3"/> <numeric name="hydro_coef_Zdsn" data="-1.0e-2"/>
    <numeric name="hydro_coef_Kpdot" data="-1.0e-3"/> <numeric name="hydro_coef_Krdot" data="-3.4e-5"/> <numeric name="hydro_coef_Kpq" data="-6.9e-5"/> <numeric name="hydro_coef_Kqr" data="1.7e-2"/>
    <numeric name="hydro_coef_Kvdot" data="1.2e-4"/> <numeric name="hydro_coef_Kp" data="-1.1e-2"/> <numeric name="hydro_coef_Kr" data="-8.4e-4"/> <numeric name="hydro_coef_Kvq" data="-5.1e-3"/>
    <numeric name="hydro_coef_Kwp" data="-1.3e-4"/> <numeric name="hydro_coef_Kwr" data="1.4e-2"/> <numeric name="hydro_coef_Kv" data="3.1e-3"/> <numeric name="hydro_coef_Kvw" data="-1.9e-1"/>
    <numeric name="hydro_coef_Kdb2" data="0"/> <numeric name="hydro_coef_Kpn" data="-5.7e-4"/> <numeric name="hydro_coef_Kprop" data="0"/>
    <numeric name="hydro_coef_Mqdot" data="-1.7e-2"/> <numeric name="hydro_coef_Mpp" data="5.3e-5"/> <numeric name="hydro_coef_Mpr" data="5.0e-3"/> <numeric name="hydro_coef_Mrr" data="2.9e-3"/>
    <numeric name="hydro_coef_Mwdot" data="-6.8e-3"/> <numeric name="hydro_coef_Muq" data="-6.8e-2"/> <numeric name="hydro_coef_Mvp" data="1.2e-3"/> <numeric name="hydro_coef_Mvr" data="1.7e-2"/>
    <numeric name="hydro_coef_Muw" data="1.0e-1"/> <numeric name="hydro_coef_Mvv" data="-2.6e-2"/> <numeric name="hydro_coef_Mds" data="-4.1e-2"/> <numeric name="hydro_coef_Mdb2" data="3.5e-3"/>
    <numeric name="hydro_coef_Mqn" data="-1.6e-3"/> <numeric name="hydro_coef_Mwn" data="-2.9e-3"/> <numeric name="hydro_coef_Mdsn" data="-5.2e-3"/>
    <numeric name="hydro_coef_Npdot" data="-3.4e-5"/> <numeric name="hydro_coef_Nrdot" data="-3.4e-3"/> <numeric name="hydro_coef_Npq" data="-2.1e-2"/> <numeric name="hydro_coef_Nqr" data="2.7e-3"/>
    <numeric name="hydro_coef_Nvdot" data="1.2e-3"/> <numeric name="hydro_coef_Np" data="-8.4e-4"/> <numeric name="hydro_coef_Nr" data="-1.6e-2"/> <numeric name="hydro_coef_Nvq" data="-1.0e-2"/>
    <numeric name="hydro_coef_Nwp" data="-1.7e-2"/> <numeric name="hydro_coef_Nwr" data="7.4e-3"/> <numeric name="hydro_coef_Nv" data="-7.4e-3"/> <numeric name="hydro_coef_Nvw" data="-2.7e-2"/>
    <numeric name="hydro_coef_Ndr" data="-1.3e-2"/> <numeric name="hydro_coef_Nprop" data="0"/>
  </custom>
</mujoco>
