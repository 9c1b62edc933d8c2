"""The hull's per-step state, as every task's terms read it over a leading world axis."""

from __future__ import annotations

from typing import NamedTuple


class Hull(NamedTuple):
    """The hull's state over worlds: ``pos`` (N, 3) world position of CO, ``R`` (N, 3, 3) body-to-world rotation,
    ``vel`` (N, 3) world velocity over ground, ``omega`` (N, 3) body angular velocity (FLU)."""

    pos: object
    R: object
    vel: object
    omega: object
