"""Drive cycles and the converter map: the same numbers as `atdrive cycle` and `atdrive map`."""
import json
import os

import numpy as np
import pytest

import atdrive
from conftest import SOURCE, read_csv_exact, same_bits


def test_cycle_equals_cli(cli, tmp_path):
    cli("cycle", "udds", "--out", str(tmp_path), "--quiet")
    csv = read_csv_exact(tmp_path / "udds.csv")
    summary = json.load(open(tmp_path / "udds_summary.json"))
    c = atdrive.Cycle.load(os.path.join(SOURCE, "cycles", "udds.csv"))
    assert c.name == "udds" and c.duration_s == 1369.0
    assert [p[0] for p in c.phases] == ["transient", "stabilized"]
    r = c.run()
    # The time series, bit for bit.
    assert len(r.rows) == len(csv["time_s"])
    for name, col in csv.items():
        assert same_bits(r.rows[name], col), name
    # The summary: the file's numbers read back to the same doubles.
    for span, want in zip(r.spans, summary["spans"]):
        assert span["name"] == want["name"]
        for k in ("distance_m", "fuel_kg", "fuel_L", "l_per_100km", "mpg_us", "co2_g_km"):
            assert span[k] == want[k], (span["name"], k)
        for k in ("er_pct", "dr_pct", "eer_pct", "ascr_pct", "iwr_pct"):
            assert span["quality"][k] == want[k], (span["name"], k)
    for k in ("time_locked_s", "time_slipping_s", "time_fuel_cut_s"):
        assert getattr(r, k) == summary[k], k
    assert r.time_fuel_cut_s > 10.0
    assert r.summary is r.spans[0]
    # By name, the same run.
    r2 = atdrive.cycle("udds")
    assert r2.summary["fuel_kg"] == r.summary["fuel_kg"]


def test_cycle_with_a_heavier_car_uses_more_fuel():
    c = atdrive.Cycle.load(os.path.join(SOURCE, "cycles", "hwfet.csv"))
    base = c.run().summary["l_per_100km"]
    s = atdrive.Scenario("driveline")
    s.set("vehicle.mass_kg", 1900.0)
    heavy = c.run(s).summary["l_per_100km"]
    assert heavy > base * 1.02
    assert s.duration_s == 10.0  # the scenario given is not changed by the run


def test_cycle_from_arrays_and_errors():
    t = np.arange(0.0, 61.0)
    v = np.minimum(t, 20.0) * 0.5
    c = atdrive.Cycle.from_arrays("ramp", t, v)
    assert c.duration_s == 60.0 and c.speed(10.0) == 5.0 and c.grade is None
    assert c.distance(60.0) > 0.0
    r = c.run()
    assert abs(r.rows["vehicle_speed_m_s"][-1] - 10.0) < 1.0
    with pytest.raises(atdrive.RangeError):
        atdrive.Cycle.from_arrays("bad", t, -v - 1.0)
    with pytest.raises(atdrive.Error) as e:
        atdrive.Cycle.load(os.path.join(SOURCE, "bad_cycle.csv"))
    assert "bad_cycle.csv" in str(e.value)
    with pytest.raises(atdrive.InvalidError):
        c.run(atdrive.Scenario("rig"))


def test_converter_map_equals_cli(cli):
    rc, out, err = cli("map", "--sr-step", "0.05")
    lines = out.strip().splitlines()
    header = lines[0].split(",")
    m = atdrive.converter_map(sr_step=0.05)
    assert list(m.dtype.names) == header and len(m) == len(lines) - 1
    for i, line in enumerate(lines[1:]):
        for name, cell in zip(header, line.split(",")):
            want = float(cell) if cell != "" else float("nan")
            assert same_bits(np.array([m[name][i]]), np.array([want])), (i, name)
    # From a parameter file, and from a scenario with a changed converter.
    p = os.path.join(SOURCE, "params", "honda_crv_converter.cfg")
    assert same_bits(atdrive.converter_map(params=p, sr_step=0.05)["torque_ratio"],
                     m["torque_ratio"])
    s = atdrive.Scenario("rig")
    s.set("converter.density_kg_m3", 900.0)
    k = atdrive.converter_map(s, sr_step=0.05)["capacity_factor_rad_s_sqrtNm"]
    assert not same_bits(k, m["capacity_factor_rad_s_sqrtNm"])
    with pytest.raises(ValueError):
        atdrive.converter_map(sr_step=0.0)
