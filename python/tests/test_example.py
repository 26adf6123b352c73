"""The example script runs, writes its curves and its sweep, and its sweep shows the physics
docs/python.md states: a later lock-up (higher speed ratio) loses more in the fluid and less
in the clutch; a slower capacity ramp slips longer and loses more in the clutch."""
import csv
import os
import runpy
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLE = os.path.join(HERE, "..", "examples", "fig07_and_lockup_sweep.py")


def test_example(tmp_path, capsys):
    mod = runpy.run_path(EXAMPLE, run_name="example")
    assert mod["main"](["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Fig. 7" in out
    assert os.path.getsize(tmp_path / "fig07_curves.csv") > 10000
    try:
        import matplotlib  # noqa: F401
        assert os.path.exists(tmp_path / "fig07_engine_speed_gear.png")
    except ImportError:
        assert "matplotlib is not installed" in out
    rows = list(csv.DictReader(open(tmp_path / "lockup_sweep.csv")))
    sr = [r for r in rows if r["swept"] == "speed_ratio"]
    ramp = [r for r in rows if r["swept"] == "ramp_time_s"]
    fluid = [float(r["fluid_loss_J"]) for r in sr]
    slip = [float(r["slip_loss_J"]) for r in sr]
    assert fluid == sorted(fluid) and slip == sorted(slip, reverse=True)
    ramp_slip = [float(r["slip_loss_J"]) for r in ramp]
    assert ramp_slip == sorted(ramp_slip) and ramp_slip[-1] > 5 * ramp_slip[0]
