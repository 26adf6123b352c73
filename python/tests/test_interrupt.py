"""Ctrl-C (SIGINT) cancels a run cleanly: the run stops at its next step, atdrive.Interrupted
(a KeyboardInterrupt) carries the rows so far, the interpreter's own handler is back, and the
next run is as if nothing had happened."""
import os
import signal
import threading
import time

import pytest

import atdrive
from conftest import same_bits, scenario_path


def long_scenario():
    s = atdrive.load(scenario_path("fig07_accel_lockup.cfg"))
    s.duration_s = 1.0e5
    s.output_interval_s = 1.0
    return s


def sigint_after(seconds):
    t = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    t.start()
    return t


@pytest.mark.parametrize("solver", ["cvode", "fixed"])
def test_ctrl_c_cancels_a_run(solver):
    s = long_scenario()
    handler = signal.getsignal(signal.SIGINT)
    t0 = time.monotonic()
    timer = sigint_after(0.3)
    with pytest.raises(KeyboardInterrupt) as e:
        s.run(solver=solver, fixed_step=1e-3 if solver == "fixed" else None)
    timer.join()
    took = time.monotonic() - t0
    assert isinstance(e.value, atdrive.Interrupted)
    assert e.value.status_name == "ATD_ERR_INTERRUPTED"
    assert "interrupted" in str(e.value)
    rows = e.value.rows
    assert rows is not None and 0 < len(rows) and rows["time_s"][-1] < 1.0e5
    assert took < 10.0
    assert signal.getsignal(signal.SIGINT) is handler
    # The next run is the ordinary one.
    short = atdrive.load(scenario_path("fig07_accel_lockup.cfg"))
    short.duration_s = 2.0
    a, b = short.run().rows, short.copy().run().rows
    assert same_bits(a["engine_speed_rad_s"], b["engine_speed_rad_s"])


def test_ctrl_c_cancels_a_batch():
    s = long_scenario()
    timer = sigint_after(0.3)
    t0 = time.monotonic()
    with pytest.raises(atdrive.Interrupted):
        atdrive.batch(s, [{"vehicle.mass_kg": m} for m in (1300.0, 1400.0, 1500.0)])
    timer.join()
    assert time.monotonic() - t0 < 10.0


def test_sigint_outside_a_run_is_the_interpreters():
    timer = sigint_after(0.05)
    with pytest.raises(KeyboardInterrupt) as e:
        time.sleep(5)
    timer.join()
    assert not isinstance(e.value, atdrive.Interrupted)
