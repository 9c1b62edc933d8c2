"""Validation of the vehicle models against literal transcriptions of their sources (``auv-mujoco validate``).

* :mod:`.ittc`: the ITTC manoeuvres (turning circle, zig-zag, pull-out, plane step) and their metrics;
* :mod:`.runs`: our side, the MuJoCo model through ``auv_mujoco.hydro.attach`` (:func:`run`, :func:`trajectory`);
* :mod:`.table`: both sides of every manoeuvre, the error and pass/fail against :data:`TOLERANCES`;
* :mod:`.report`: the table printed and plotted.

``--reference-option`` switches a reference's option: against the standard-form NPS AUV, MSS's heave rigid-body
sign fails the turning circles and the stern-plane step, its pitch sign the turning-depth rows.
"""

from auv_mujoco.validation.runs import CRUISE, Manoeuvre, manoeuvres, ned_state, run, trajectory
from auv_mujoco.validation.table import TOLERANCES, form_rows, validation_table

__all__ = ["CRUISE", "Manoeuvre", "manoeuvres", "ned_state", "run", "trajectory", "TOLERANCES", "form_rows",
           "validation_table"]
