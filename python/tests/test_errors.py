"""Errors arrive as exceptions of atdrive.Error's subclasses with the CLI's text, and with the
file, line, key, value and range the message names."""
import os

import pytest

import atdrive
from conftest import SOURCE, scenario_path


def cli_message(cli, path, tmp_path):
    rc, out, err = cli("run", str(path), "--out", str(tmp_path / "out"), "--quiet", check=False)
    assert rc != 0
    line = err.strip().splitlines()[0]
    assert line.startswith("atdrive: ")
    return line[len("atdrive: "):]


def write_variant(tmp_path, old, new, name="bad.cfg"):
    src = open(scenario_path("fig07_accel_lockup.cfg")).read()
    assert old in src
    src = src.replace(old, new).replace("../params/", os.path.join(SOURCE, "params") + "/")
    p = tmp_path / name
    p.write_text(src)
    return p


def test_range_error_same_text_and_attributes(cli, tmp_path):
    p = write_variant(tmp_path, "duration_s = 30.0;", "duration_s = -3.0;")
    want = cli_message(cli, p, tmp_path)
    with pytest.raises(atdrive.RangeError) as e:
        atdrive.load(p)
    assert str(e.value) == want
    err = e.value
    assert isinstance(err, atdrive.Error) and isinstance(err, ValueError)
    assert err.file == str(p) and err.line == 8 and err.key == "duration_s"
    assert err.value == "-3" and err.range == "(0, 1e+07] s"
    assert err.status == -7 and err.status_name == "ATD_ERR_RANGE"


def test_unknown_key_same_text(cli, tmp_path):
    p = write_variant(tmp_path, "output_interval_s = 0.01;", "output_interval_s = 0.01;\nfoo = 1;")
    want = cli_message(cli, p, tmp_path)
    with pytest.raises(atdrive.UnknownKeyError) as e:
        atdrive.load(p)
    assert str(e.value) == want and e.value.line == 10 and e.value.key == "foo"


def test_parameter_range_in_parameter_group(cli, tmp_path):
    p = write_variant(tmp_path, "lockup_enabled = true;",
                      "lockup_enabled = true;\n};\nvehicle = {\n  mass_kg = -5.0;")
    want = cli_message(cli, p, tmp_path)
    with pytest.raises(atdrive.Error) as e:
        atdrive.load(p)
    assert str(e.value) == want
    assert e.value.key == "vehicle.mass_kg" and e.value.range is not None


def test_syntax_error(cli, tmp_path):
    p = write_variant(tmp_path, "duration_s = 30.0;", "duration_s = = 30.0;")
    want = cli_message(cli, p, tmp_path)
    with pytest.raises(atdrive.ParseError) as e:
        atdrive.load(p)
    assert str(e.value) == want and e.value.line == 8


def test_missing_file(cli, tmp_path):
    p = tmp_path / "nothere.cfg"
    want = cli_message(cli, p, tmp_path)
    with pytest.raises(atdrive.Error) as e:
        atdrive.load(p)
    assert str(e.value) == want


def test_from_dict_messages_are_the_files(cli, tmp_path):
    # The same text in a file gives the same message, the file's path in place of <dict>.
    d = {"name": "x", "kind": "rig", "duration_s": 1.0, "output_interval_s": 0.01,
         "rig": {"start": "stall", "pump_torque": {"time_s": [0.0], "torque_Nm": [50.0]},
                 "turbine_load_Nm": 5.0}}
    with pytest.raises(atdrive.Error) as e:
        atdrive.Scenario.from_dict(d)
    p = tmp_path / "same.cfg"
    p.write_text(atdrive.to_config(d))
    want = cli_message(cli, p, tmp_path)
    assert str(e.value) == want.replace(str(p), "<dict>")
    assert e.value.file == "<dict>" and e.value.key == "rig.turbine_load_Nm"
    # Unknown keys and wrong types too.
    with pytest.raises(atdrive.UnknownKeyError) as e:
        atdrive.Scenario.from_dict(dict(d, durationn_s=1.0))
    assert "did you mean" in str(e.value) or "allowed keys" in str(e.value)
    with pytest.raises(atdrive.TypeError_):
        atdrive.Scenario.from_dict(dict(d, duration_s="long"))
    with pytest.raises(TypeError):
        atdrive.to_config({"x": object()})
    # Without a name: "scenario" (a file's would be its stem); a missing group is named.
    with pytest.raises(atdrive.MissingError) as e:
        atdrive.Scenario.from_dict({"kind": "rig", "duration_s": 1.0})
    assert e.value.file == "<dict>" and "missing required key 'rig'" in str(e.value)
    s = atdrive.Scenario.from_dict({k: v for k, v in d.items() if k != "name"} | {
        "rig": dict(d["rig"], turbine_load_Nm=-5.0)})
    assert s.name == "scenario"


def test_set_by_name_errors():
    s = atdrive.Scenario("driveline")
    with pytest.raises(atdrive.RangeError) as e:
        s.set("vehicle.mass_kg", -1.0)
    assert "vehicle.mass_kg" in str(e.value) and e.value.range is not None
    with pytest.raises(atdrive.RangeError) as e:
        s.set("vehicle.mass_kg", float("nan"))
    assert e.value.range == "(0, 1e+06] kg" and e.value.key == "vehicle.mass_kg"
    with pytest.raises(atdrive.UnknownKeyError) as e:
        s.set("vehicle.mass_kgg", 1600.0)
    assert "did you mean" in str(e.value) and "vehicle.mass_kg" in str(e.value)
    with pytest.raises(KeyError):
        s.get("nothing.here")
    assert s.get("vehicle.mass_kg") == 1417.0  # nothing changed


def test_run_failure_keeps_rows():
    s = atdrive.load(scenario_path("fig04_rig_lockup.cfg"))
    with pytest.raises(atdrive.InvalidError):
        s.run(solver="fixed", fixed_step=10.0)  # longer than the run: refused
    with pytest.raises(ValueError):
        s.run(solver="euler")
