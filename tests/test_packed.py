"""The packed parameter vector: one definition (``hydro/model/packed.py``) that writer and readers share by name.

Its layout is pinned to its version: a model file saved with the plugin carries its vector, and every engine checks
the version before it reads one, so a new layout needs a new version. A reorder of the fields moves writer and
readers together: the numba kernels' source, run as plain Python against a reordered layout, still gives the plants'
forces.
"""

import hashlib
import sys

import numpy as np
import pytest

from auv_mujoco.hydro.model import packed
from tests.test_kernels import PLANTS, _compare

#: sha256 of every kind's (name, first entry, count) list, per layout version
PINNED = {2.0: "a0c501dc64a6"}


def _digest(index=packed.INDEX):
    rows = [(f.name, index[f.name], f.count)
            for kind in sorted(packed.KINDS) for f in packed.COMMON + packed.KINDS[kind]]
    return hashlib.sha256(repr(rows).encode()).hexdigest()[:12]


def test_the_layout_is_the_one_its_version_names():
    assert _digest() == PINNED[packed.LAYOUT_VERSION], (
        "the packed layout changed: give it a new LAYOUT_VERSION (saved models carry vectors of the old one) and pin "
        f"its digest {_digest()} here")


@pytest.mark.parametrize("vehicle", sorted(PLANTS))
def test_pack_places_every_field_by_name(vehicle):
    plant = PLANTS[vehicle]
    fields = packed.unpacked(packed.pack(plant))
    assert np.array_equal(fields["M_A"].reshape(6, 6), plant.M_A) and fields["B"][0] == plant.B
    assert tuple(fields["R_BB"]) == plant.r_bb and fields["N_ACT"][0] == len(plant.controls)
    if vehicle == "nps_auv":
        assert all(fields[f"HEALEY_{c}"][0] == plant._k[c] for c in packed.COEFFICIENT_ORDER)
        assert tuple(fields["HEALEY_STRIPS"]) == plant._strips
    else:
        assert np.array_equal(fields["UUV_D"].reshape(6, 6), plant.D_fwd)
        assert fields["UUV_FINS"].size == packed.FIN_SIZE * len(plant.fins)


def test_every_entry_belongs_to_one_field():
    for vehicle, plant in PLANTS.items():
        vector = packed.pack(plant)
        owners = np.zeros(vector.size, int)
        for f in packed.COMMON + packed.KINDS[vector[packed.KIND]]:
            start = packed.INDEX[f.name]
            owners[start:vector.size if f.count == packed.REST else start + f.count] += 1
        assert np.all(owners == 1), vehicle


def test_a_reordered_layout_moves_the_kernels_with_it(monkeypatch):
    """Every kind's fields reversed (the open-ended last stays last): ``pack`` and the kernels' source (plain Python,
    numba off) still give the plant's ``tau``."""
    from tests.test_kernels import _fresh_module, jit_module

    monkeypatch.setitem(sys.modules, "numba", None)
    jit = _fresh_module("auv_mujoco.hydro.jit", jit_module.__file__)
    monkeypatch.setitem(sys.modules, "auv_mujoco.hydro.jit", jit)
    moved = _fresh_module("packed_reordered", packed.__file__)
    moved.KINDS = {k: (*reversed(f[:-1]), f[-1]) for k, f in moved.KINDS.items()}
    moved.COMMON = (*moved.COMMON[:4], *reversed(moved.COMMON[4:]))  # the header's bookkeeping stays first
    moved.INDEX, moved.BODY = moved.layout(moved.COMMON, moved.KINDS)
    vars(moved).update(moved.INDEX)
    assert moved.INDEX["M_A"] != packed.M_A and moved.INDEX["HEALEY_Xvv"] != packed.HEALEY_Xvv
    monkeypatch.setitem(sys.modules, "auv_mujoco.hydro.model.packed", moved)
    monkeypatch.setattr(sys.modules["auv_mujoco.hydro.model"], "packed", moved)
    kernels = _fresh_module("tau_reordered", sys.modules["auv_mujoco.hydro.plugin.tau"].__file__)
    for vehicle, plant in PLANTS.items():
        vector = moved.pack(plant)
        assert not np.array_equal(vector, packed.pack(plant))
        assert _compare(kernels.tau, vehicle, vector, 300).max() <= 1e-12, vehicle
