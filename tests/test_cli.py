"""The auv-mujoco command line."""

import json

import pytest

from auv_mujoco import cli


def test_list(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert "eca_a9" in out and "nps_auv" in out


@pytest.mark.parametrize("vehicle", ["nps_auv", "eca_a9"])
def test_validate_writes_table_and_plot(vehicle, tmp_path, capsys):
    js, png = tmp_path / "v.json", tmp_path / "v.png"
    assert cli.main(["validate", vehicle, "--json", str(js), "--plot", str(png)]) == 0
    table = json.loads(js.read_text())
    assert len(table["steady_speed"]) == 3 and len(table["turning"]) == 3
    assert all(abs(r["rel_error"]) < 0.01 for r in table["steady_speed"])
    radii = [r["radius_m"] for r in table["turning"]]
    assert radii == sorted(radii, reverse=True)  # more rudder, tighter turn
    assert png.stat().st_size > 10_000
    assert "steady speed" in capsys.readouterr().out


def test_unknown_vehicle_is_an_error_listing_names(capsys):
    with pytest.raises(SystemExit):
        cli.main(["validate", "remus"])
    assert "valid vehicles: eca_a9, nps_auv" in capsys.readouterr().err
