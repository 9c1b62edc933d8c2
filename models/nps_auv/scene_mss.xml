<!-- The NPS AUV scene in MSS npsauv.m's rigid-body form: its heave Coriolis term has the opposite sign to the
     standard Newton-Euler form that MuJoCo computes (README.md, "Rigid-body form"). The auv_mujoco hydrodynamics
     read the text below and add the difference; plain MuJoCo ignores it. -->
<mujoco model="nps_auv scene (MSS rigid-body form)">
  <include file="scene.xml"/>
  <custom>
    <text name="hydro_rigid_body_form" data="mss"/>
  </custom>
</mujoco>
