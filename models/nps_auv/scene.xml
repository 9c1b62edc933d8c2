<!-- NPS AUV at 30 m depth over a flat seafloor at 40 m (paper 001's mean seafloor depth, 10 m altitude). -->
<mujoco model="nps_auv scene">
  <include file="../common/underwater.xml"/>
  <include file="nps_auv.xml"/>
  <statistic center="0 0 -30" extent="10"/>
  <worldbody>
    <light name="sun" pos="0 0 0" dir="0 0.2 -1" directional="true" diffuse="0.5 0.6 0.6" castshadow="false"/>
    <geom name="seafloor" type="plane" pos="0 0 -40" size="1000 1000 1" material="seafloor"/>
    <camera name="top" pos="0 0 -5" xyaxes="1 0 0 0 1 0" fovy="60"/>
  </worldbody>
</mujoco>
