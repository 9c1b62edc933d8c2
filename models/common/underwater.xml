<!-- Shared look of the underwater scenes: blue-green ambient light, depth haze, seafloor texture.
     Included by each vehicle's scene.xml. -->
<mujoco>
  <visual>
    <headlight ambient="0.25 0.35 0.4" diffuse="0.5 0.55 0.55" specular="0.1 0.1 0.1"/>
    <rgba haze="0.05 0.25 0.35 1" fog="0.05 0.25 0.35 1"/>
    <map fogstart="4" fogend="30" znear="0.01" zfar="200"/>
    <quality shadowsize="2048"/>
    <global offwidth="1280" offheight="720" azimuth="150" elevation="-15"/>
  </visual>
  <asset>
    <texture name="water" type="skybox" builtin="gradient" rgb1="0.1 0.4 0.55" rgb2="0.0 0.05 0.1"
             width="512" height="512"/>
    <texture name="sand" type="2d" builtin="checker" mark="random" random="0.05" rgb1="0.55 0.5 0.38"
             rgb2="0.5 0.45 0.33" markrgb="0.7 0.65 0.5" width="512" height="512"/>
    <material name="seafloor" texture="sand" texrepeat="60 60" reflectance="0.0" specular="0.05"/>
  </asset>
</mujoco>
