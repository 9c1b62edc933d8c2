<!-- ECA A9 at 50 m depth (paper 000 starts at (0, 0, -50), East-North-Up) over a flat seafloor at 100 m. -->
<mujoco model="eca_a9 scene">
  <include file="../common/underwater.xml"/>
  <include file="eca_a9.xml"/>
  <statistic center="0 0 -50" extent="4"/>
  <worldbody>
    <light name="sun" pos="0 0 0" dir="0 0.2 -1" directional="true" diffuse="0.5 0.6 0.6" castshadow="false"/>
    <geom name="seafloor" type="plane" pos="0 0 -100" size="500 500 1" material="seafloor"/>
    <camera name="top" pos="0 0 -40" xyaxes="1 0 0 0 1 0" fovy="60"/>
  </worldbody>
</mujoco>
