"""The auv-mujoco command line."""

import json

import pytest

from auv_mujoco import cli


def test_list(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert "eca_a9" in out and "nps_auv" in out


def _validate(tmp_path, *args):
    js, png = tmp_path / "v.json", tmp_path / "v.png"
    rc = cli.main(["validate", *args, "--json", str(js), "--plot", str(png)])
    return rc, json.loads(js.read_text()), png


@pytest.mark.heavy
def test_validate_nps_auv_end_to_end(tmp_path, capsys):
    """The Makefile's call: every ITTC row of both forms against MSS passes, with the table, JSON and plot."""
    rc, table, png = _validate(tmp_path, "nps_auv")
    assert rc == 0 and table["passed"] and not table["skipped_forms"]
    forms = [r["form"] for r in table["rows"]]
    assert forms.count("standard") == 33 and forms.count("mss") == 6
    radii = [r["reference"] for r in table["rows"] if r["quantity"] == "steady_radius"]
    assert radii == sorted(radii, reverse=True)  # more rudder, tighter turn
    assert png.stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "zig-zag 20/20" in out and "39 of 39 rows pass" in out


def test_validate_eca_a9_plane_step_and_speed(tmp_path):
    rc, table, png = _validate(tmp_path, "eca_a9", "--only", "plane_step", "--only", "speed")
    assert rc == 0 and len(table["rows"]) == 9 and png.stat().st_size > 10_000


@pytest.mark.slow
def test_validate_eca_a9_end_to_end(tmp_path):
    rc, table, _ = _validate(tmp_path, "eca_a9")
    assert rc == 0 and len(table["rows"]) == 33, [r for r in table["rows"] if not r["passed"]]


def test_unknown_vehicle_is_an_error_listing_names(capsys):
    with pytest.raises(SystemExit):
        cli.main(["validate", "remus"])
    assert "valid vehicles: eca_a9, nps_auv" in capsys.readouterr().err


@pytest.mark.parametrize("argv, named", [
    (["evaluate", "--policy", "zero", "--task", "seafloor_following/fast", "--seed-start", "4294967294",
      "--episodes", "3"], "--seed-start + --episodes at most 2**32"),
    (["train", "seafloor_following/fast", "--backend", "warp", "--n-envs", "0"], "takes 1 to 65536 worlds"),
    (["train", "seafloor_following/fast", "--backend", "warp", "--n-envs", "100000000"], "takes 1 to 65536 worlds"),
    (["train", "seafloor_following/fast", "--backend", "warp", "--timesteps", "0"], "--timesteps 0: must be")])
def test_budgets_and_seeds_out_of_range_are_refused_before_any_work(argv, named, capsys):
    assert cli.main(argv) == 2
    assert named in capsys.readouterr().err


@pytest.mark.parametrize("damage", ["compression method", "deflate stream"])
def test_a_damaged_checkpoint_zip_is_named_not_a_traceback(tmp_path, damage):
    import zipfile

    from auv_mujoco.train.algos import check_saved_model

    path = tmp_path / "model.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("data", json.dumps({"policy_class": {"__module__": "x"}}) * 50)
    raw = bytearray(path.read_bytes())
    if damage == "compression method":  # the local header's and the directory's method: one zipfile cannot read
        for sig, at in ((b"PK\x03\x04", 8), (b"PK\x01\x02", 10)):
            i = raw.index(sig) + at
            raw[i:i + 2] = (99).to_bytes(2, "little")
    else:  # the deflated data overwritten (zlib's error, not zipfile's)
        start = raw.index(b"PK\x03\x04") + 30 + len("data")
        raw[start:start + 6] = b"\xff" * 6
    path.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="cannot read the checkpoint"):
        check_saved_model(path, "ddpg")


def test_validate_refuses_a_plot_name_matplotlib_would_not_write_before_computing(tmp_path, monkeypatch, capsys):
    from auv_mujoco import validation

    computed = []
    monkeypatch.setattr(validation, "validation_table", lambda *a, **k: computed.append(1) or dict(passed=True))
    for name in ("bare", "p.xyz"):
        assert cli.main(["validate", "nps_auv", "--plot", str(tmp_path / name)]) == 2
        assert "must end in a picture format matplotlib writes" in capsys.readouterr().err
    assert not computed and not list(tmp_path.iterdir())
