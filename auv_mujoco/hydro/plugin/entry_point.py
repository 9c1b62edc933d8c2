"""``mujoco.plugins`` entry point: ``import mujoco`` registers ``auv_mujoco.fossen``, so that a saved model naming
it loads in any MuJoCo Python tool (the viewer, ``MjModel.from_xml_path``)."""


def register() -> None:
    """Register the compiled plugin; quietly nothing while ``auv_mujoco`` itself is importing ``mujoco`` (it then
    registers the plugin when a scene first asks for it), and nothing where it cannot run (:func:`available` tells
    why when asked)."""
    try:
        from auv_mujoco.hydro.plugin import spec as compiled
        engine = compiled._engine
    except (ImportError, AttributeError):  # auv_mujoco is mid-import: it imported mujoco, which called us
        return
    engine()
