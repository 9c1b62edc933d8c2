<!-- The NPS AUV in MSS npsauv.m's rigid-body form (README.md, "Rigid-body form"); scene_mss.xml is its scene. -->
<mujoco model="nps_auv (MSS rigid-body form)">
  <include file="nps_auv.xml"/>
  <custom>
    <text name="hydro_rigid_body_form" data="mss"/>
  </custom>
</mujoco>
