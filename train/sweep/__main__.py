"""``python -m auv_mujoco.train.sweep SWEEP.yaml``: the same as ``auv-mujoco sweep``."""

import sys

from auv_mujoco.train.sweep.cli import main

sys.exit(main())
