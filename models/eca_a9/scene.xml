<!-- ECA A9 over a flat seafloor at 100 m depth. The vehicle file has the hull at the origin; the keyframe "home"
     puts it at 50 m depth (paper 000 starts at (0, 0, -50), East-North-Up). -->
<mujoco model="eca_a9 scene">
  <!-- The underwater look: blue-green ambient light, depth fog, seafloor texture (the same in every vehicle's
       scene.xml: each model folder is self-contained).
       Fog distances are relative to the scene's statistic extent (MuJoCo): fogstart 1, fogend 8 give 10-80 m
       around the NPS AUV (extent 10) and 4-32 m around the ECA A9 (extent 4). MuJoCo draws the fog only with the
       render flag mjRND_FOG on (off by default in every renderer): auv_mujoco.render turns it on, and dm_control's
       physics.render does with render_flag_overrides={"fog": True}.
       The seafloor texture repeats per metre (texuniform): 2 m tiles of four 1 m checker squares with sand marks,
       on planes and heightfields alike, so motion over the seafloor is visible. -->
  <visual>
    <headlight ambient="0.25 0.35 0.4" diffuse="0.5 0.55 0.55" specular="0.1 0.1 0.1"/>
    <rgba haze="0.05 0.25 0.35 1" fog="0.05 0.25 0.35 1"/>
    <map fogstart="1" fogend="8" znear="0.01" zfar="200"/>
    <quality shadowsize="2048"/>
    <global offwidth="1280" offheight="720" azimuth="150" elevation="-15"/>
  </visual>
  <asset>
    <texture name="water" type="skybox" builtin="gradient" rgb1="0.1 0.4 0.55" rgb2="0.0 0.05 0.1"
             width="512" height="512"/>
    <texture name="sand" type="2d" builtin="checker" mark="random" random="0.05" rgb1="0.55 0.5 0.38"
             rgb2="0.5 0.45 0.33" markrgb="0.7 0.65 0.5" width="512" height="512"/>
    <material name="seafloor" texture="sand" texuniform="true" texrepeat="0.5 0.5" reflectance="0.0"
              specular="0.05"/>
  </asset>
  <include file="eca_a9.xml"/>
  <statistic extent="4"/>
  <worldbody>
    <light name="sun" pos="0 0 0" dir="0 0.2 -1" directional="true" diffuse="0.5 0.6 0.6" castshadow="false"/>
    <geom name="seafloor" type="plane" pos="0 0 -100" size="500 500 1" material="seafloor"/>
    <camera name="top" pos="0 0 -40" xyaxes="1 0 0 0 1 0" fovy="60"/>
  </worldbody>
  <keyframe>
    <!-- qpos: hull position (m, world), quaternion (w x y z), fin0..fin3 angles (rad). -->
    <key name="home" qpos="0 0 -50 1 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
