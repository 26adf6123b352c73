"""Runs from Python equal the CLI's `atdrive run` bit for bit, for both solvers, for files and
for scenarios built from dictionaries; and parameters set by name act as in the files."""
import os

import numpy as np
import pytest

import atdrive
from conftest import SOURCE, read_csv_exact, same_bits, scenario_path


def assert_rows_equal_csv(rows, csv):
    assert len(rows) == len(csv["time_s"])
    for name, col in csv.items():
        assert name in rows.dtype.names, name
        assert same_bits(rows[name], col), "column %s differs" % name


@pytest.mark.parametrize("name", ["fig04_rig_lockup", "fig07_accel_lockup",
                                  "fig11_engine_braking"])
def test_cvode_equals_cli(cli, tmp_path, name):
    path = scenario_path(name + ".cfg")
    cli("run", path, "--out", str(tmp_path), "--quiet")
    csv = read_csv_exact(tmp_path / (name + ".csv"))
    r = atdrive.load(path).run()
    assert_rows_equal_csv(r.rows, csv)
    assert r.t_end_s == csv["time_s"][-1]


def test_fixed_step_equals_cli(cli, tmp_path):
    path = scenario_path("fig07_accel_lockup.cfg")
    cli("run", path, "--out", str(tmp_path), "--quiet", "--fixed-step", "0.001")
    csv = read_csv_exact(tmp_path / "fig07_accel_lockup.csv")
    r = atdrive.load(path).run(solver="fixed", fixed_step=1e-3)
    assert_rows_equal_csv(r.rows, csv)
    # The other method gives other numbers: the comparison can fail.
    c = atdrive.load(path).run()
    assert not same_bits(c.rows["engine_speed_rad_s"][: len(csv["time_s"])][:100],
                         csv["engine_speed_rad_s"][:100])


def test_rows_are_a_view_of_the_library_buffer():
    r = atdrive.load(scenario_path("fig04_rig_lockup.cfg")).run()
    # The array does not own a copy: its base is the buffer the rows were written into.
    assert not r.rows.flags["OWNDATA"]
    assert type(r.rows.base).__name__ == "PyCapsule"
    assert r.rows.flags["C_CONTIGUOUS"]
    assert r.rows.dtype.names[0] == "time_s" and r.rows.dtype.names[-1] == "event_kind"
    assert set(np.unique(r.rows["event_kind"])) <= {0.0, 1.0, 2.0}
    assert (r.rows["event_kind"] == 1).sum() == (r.rows["event_kind"] == 2).sum() > 0


def test_frame_columns_are_the_csv_header(cli, tmp_path):
    path = scenario_path("fig04_rig_lockup.cfg")
    cli("run", path, "--out", str(tmp_path), "--quiet")
    with open(tmp_path / "fig04_rig_lockup.csv") as f:
        header = f.readline().strip().split(",")
    df = atdrive.load(path).run().frame()
    assert list(df.columns) == header
    csv = read_csv_exact(tmp_path / "fig04_rig_lockup.csv")
    assert same_bits(df["flow_m3_s"].to_numpy(), csv["flow_m3_s"])


def test_events_are_the_mode_changes():
    r = atdrive.load(scenario_path("fig04_rig_lockup.cfg")).run()
    ev = r.events
    # The CLI prints "mode changes: 4" for this scenario.
    assert len(ev) == 4
    assert [e.column for e in ev if e.column == "lockup_state"]
    assert all(ev[i].t <= ev[i + 1].t for i in range(len(ev) - 1))
    lock = [e for e in ev if e.column == "lockup_state"]
    assert [(e.old, e.new) for e in lock] == [(0.0, 1.0), (1.0, 2.0)]


def test_set_by_name_equals_file_value(cli, tmp_path):
    # The same mass in a scenario file and set by name: the same run, bit for bit.
    src = open(scenario_path("fig07_accel_lockup.cfg")).read()
    src = src.replace('duration_s = 30.0;', 'duration_s = 8.0;')
    src = src.replace('lockup_enabled = true;', 'lockup_enabled = true;\n};\nvehicle = {\n'
                      '  mass_kg = 1600.0;')
    src = src.replace("../params/", os.path.join(SOURCE, "params") + "/")
    f = tmp_path / "heavy.cfg"
    f.write_text(src)
    cli("run", str(f), "--out", str(tmp_path), "--quiet")
    csv = read_csv_exact(tmp_path / "fig07_accel_lockup.csv")
    s = atdrive.load(scenario_path("fig07_accel_lockup.cfg"))
    s.duration_s = 8.0
    s.set("vehicle.mass_kg", 1600.0)
    assert s.get("vehicle.mass_kg") == 1600.0
    assert_rows_equal_csv(s.run().rows, csv)
    light = atdrive.load(scenario_path("fig07_accel_lockup.cfg"))
    light.duration_s = 8.0
    assert not same_bits(light.run().rows["vehicle_speed_m_s"], csv["vehicle_speed_m_s"])


# fig04_rig_lockup.cfg as a dictionary: the file's keys, units and values.
FIG04 = {
    "name": "fig04_rig_lockup",
    "kind": "rig",
    "duration_s": 5.0,
    "output_interval_s": 0.001,
    "parameters": {"converter": "../params/honda_crv_converter.cfg",
                   "lockup": "../params/lockup_clutch.cfg"},
    "rig": {
        "start": "stall",
        "pump_torque": {"time_s": [0.0, 2.0], "torque_Nm": [50.0, 100.0]},
        "turbine_load_Nm": -100.0,
        "turbine_brake": True,
        "lockup": {"trigger": "speed_ratio", "speed_ratio": 0.90},
    },
}


def test_from_dict_equals_file():
    s_file = atdrive.load(scenario_path("fig04_rig_lockup.cfg"))
    s_dict = atdrive.Scenario.from_dict(FIG04, base_dir=os.path.join(SOURCE, "scenarios"))
    assert s_dict.name == "fig04_rig_lockup" and s_dict.kind == "rig" and s_dict.path == ""
    a, b = s_file.run().rows, s_dict.run().rows
    assert a.dtype == b.dtype and len(a) == len(b)
    for n in a.dtype.names:
        assert same_bits(a[n], b[n]), n
    # Another speed ratio for the lock-up: another run (the comparison can fail).
    d = dict(FIG04, rig=dict(FIG04["rig"], lockup={"trigger": "speed_ratio",
                                                   "speed_ratio": 0.8}))
    c = atdrive.Scenario.from_dict(d, base_dir=os.path.join(SOURCE, "scenarios")).run().rows
    assert not same_bits(a["lockup_state"], c["lockup_state"][: len(a)]) or len(a) != len(c)


def test_default_scenarios_run():
    for kind in ("rig", "driveline"):
        s = atdrive.Scenario(kind)
        s.duration_s = 1.0
        r = s.run()
        assert r.rows["time_s"][-1] == 1.0 and r.stats["steps"] > 0
