"""The fixed-step handle stepped from Python: without host inputs it is the fixed-step run of
the scenario, bit for bit; with a controller in the loop setting the inputs between steps it
follows the controller."""
import numpy as np
import pytest

import atdrive
from conftest import same_bits, scenario_path


def test_stepping_equals_fixed_run():
    s = atdrive.load(scenario_path("fig07_accel_lockup.cfg"))
    s.duration_s = 12.0
    ref = s.run(solver="fixed", fixed_step=1e-3).rows
    st = atdrive.FixedStepper(s, step_s=1e-3)
    assert st.time == 0.0 and st.t_end == 12.0
    n = 0
    while st.time < st.t_end:
        st.step()
        n += 1
    assert n == 12000
    rows = st.rows()
    assert rows.dtype == ref.dtype and len(rows) == len(ref)
    for name in ref.dtype.names:
        assert same_bits(rows[name], ref[name]), name
    assert st.stats()["steps"] == 12000
    # Stepping past the end does nothing.
    assert st.step(10) == 12.0


def test_controller_in_the_loop():
    # A PI speed controller on the throttle, run every 10 ms: hold 15 m/s from idle.
    s = atdrive.Scenario("driveline")
    s.duration_s = 40.0
    st = atdrive.FixedStepper(s, step_s=1e-3, output_interval_s=0.1)
    assert st.input_names == ["throttle_deg", "brake_Nm", "selector"]
    assert list(st.inputs) == [0.0, 0.0, 1.0]  # the default profiles: closed, no brake, D
    target, integral = 15.0, 0.0
    speeds = []
    while st.time < st.t_end:
        v = st.output_dict()["vehicle_speed_m_s"]
        err = target - v
        integral += err * 0.01
        throttle = min(max(4.0 * err + 0.4 * integral, 0.0), 40.0)
        changed = st.set_inputs(throttle_deg=throttle)
        assert changed is False  # the throttle is continuous: no new segment
        st.step(10)
        speeds.append(v)
    assert abs(speeds[-1] - target) < 0.3, speeds[-1]
    assert max(speeds) < target + 3.0
    rows = st.rows()
    assert rows["throttle_deg"].max() > 5.0
    # Without the controller, the closed throttle: the car only creeps.
    free = atdrive.FixedStepper(s, step_s=1e-3, rows=False)
    free.step(40000)
    assert free.output_dict()["vehicle_speed_m_s"] < 5.0


def test_discrete_input_starts_a_segment():
    s = atdrive.Scenario("driveline")
    s.duration_s = 10.0
    st = atdrive.FixedStepper(s, step_s=1e-3)
    st.set_inputs(throttle_deg=10.0)
    st.step(3000)
    assert st.output_dict()["gear"] >= 1
    # Neutral: a discrete input, acting through the model's event update.
    assert st.set_inputs(selector=0.0) is True
    st.step(10)
    assert st.output_dict()["gear"] == 0.0
    assert list(st.inputs) == [10.0, 0.0, 0.0]
    with pytest.raises(atdrive.Error):
        st.set_inputs(throttle_deg=500.0)  # out of the input's range: refused, nothing set
    assert list(st.inputs) == [10.0, 0.0, 0.0]
    with pytest.raises(KeyError):
        st.set_inputs(throttl_deg=1.0)
    with pytest.raises(ValueError):
        st.set_inputs([1.0, 2.0])


def test_stepper_refuses_bad_settings():
    s = atdrive.load(scenario_path("fig04_rig_lockup.cfg"))
    with pytest.raises(atdrive.InvalidError):
        atdrive.FixedStepper(s, step_s=10.0)
    st = atdrive.FixedStepper(s, step_s=1e-3)
    assert [v[0] for v in st.input_vars] == ["pump_torque_Nm", "lockup_command"]
    assert st.inputs[0] == 50.0  # the pump torque profile at the start
    assert len(st.state) == len(st.state_names) > 0
