#!/usr/bin/env python3
"""Paper Fig. 7 from Python, and a small lock-up sweep.

1. Fig. 7: engine speed and gear over the acceleration of the driveline (throttle 0 -> 15 deg
   over 5 s), with lock-up in gears 3 and 4 and without (scenarios fig07_accel_lockup and
   fig07_accel_no_lockup). Drawn with matplotlib when it is installed (Debian's
   python3-matplotlib), into OUT/fig07_engine_speed_gear.png; without it the figure is
   skipped with a message, and its curves are written to OUT/fig07_curves.csv either way.
2. The lock-up sweep on the converter rig (fig04_rig_lockup): the speed ratio that commands
   the clutch, from a dictionary per variant (Scenario.from_dict), and the clutch's capacity
   ramp time as a batch over all cores (atdrive.batch): the time the clutch locks, and the
   energy lost in the fluid and in the clutch's slip.

    PYTHONPATH=build/python /usr/bin/python3 python/examples/fig07_and_lockup_sweep.py --out /tmp/fig07
"""
import argparse
import os
import sys

import numpy as np

import atdrive

HERE = os.path.dirname(os.path.abspath(__file__))
SCENARIOS = atdrive.scenarios_dir() or os.path.join(HERE, "..", "..", "scenarios")


def fig07(out):
    runs = {}
    for label, name in (("lock-up in 3rd and 4th", "fig07_accel_lockup"),
                        ("no lock-up", "fig07_accel_no_lockup")):
        runs[label] = atdrive.load(os.path.join(SCENARIOS, name + ".cfg")).run()
    with open(os.path.join(out, "fig07_curves.csv"), "w") as f:
        f.write("run,time_s,engine_speed_rpm,gear,lockup_state\n")
        for label, r in runs.items():
            for t, n, g, l in zip(r.rows["time_s"], r.rows["engine_speed_rpm"], r.rows["gear"],
                                  r.rows["lockup_state"]):
                f.write("%s,%r,%r,%g,%g\n" % (label, t, n, g, l))
    for label, r in runs.items():
        locks = [e.t for e in r.events if e.column == "lockup_state" and e.new == 2.0]
        shifts = [e for e in r.events if e.column == "gear"]
        print("Fig. 7, %-22s: %d gear changes, locked at %s, engine %.0f rpm at 30 s" % (
            label, len(shifts), ", ".join("%.2f s" % t for t in locks) or "never",
            r.final["engine_speed_rpm"]))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed (Debian: apt-get install python3-matplotlib): "
              "the figure is skipped; its curves are in %s" % os.path.join(out, "fig07_curves.csv"))
        return runs
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    for label, r in runs.items():
        df = r.frame()
        ax1.plot(df["time_s"], df["engine_speed_rpm"], label=label)
        ax2.step(df["time_s"], df["gear"], where="post", label=label)
    ax1.set_ylabel("engine speed [rpm]")
    ax2.set_ylabel("gear")
    ax2.set_xlabel("time [s]")
    ax1.legend()
    ax1.set_title("Paper Fig. 7: acceleration, throttle 0 to 15 deg over 5 s")
    path = os.path.join(out, "fig07_engine_speed_gear.png")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print("wrote", path)
    return runs


def rig_dict(speed_ratio):
    """fig04_rig_lockup as a dictionary, the lock-up at another speed ratio."""
    return {
        "name": "sweep_sr_%g" % speed_ratio, "kind": "rig",
        "duration_s": 5.0, "output_interval_s": 0.001,
        "parameters": {"converter": "../params/honda_crv_converter.cfg",
                       "lockup": "../params/lockup_clutch.cfg"},
        "rig": {"start": "stall",
                "pump_torque": {"time_s": [0.0, 2.0], "torque_Nm": [50.0, 100.0]},
                "turbine_load_Nm": -100.0, "turbine_brake": True,
                "lockup": {"trigger": "speed_ratio", "speed_ratio": speed_ratio}},
    }


def sweep(out):
    rows = []
    print("\nLock-up speed ratio (from a dictionary per variant):")
    print("%8s %12s %14s %14s" % ("SR", "locked [s]", "fluid loss [J]", "slip loss [J]"))
    for sr in (0.70, 0.80, 0.90, 0.95):
        r = atdrive.Scenario.from_dict(rig_dict(sr), base_dir=SCENARIOS).run()
        locked = [e.t for e in r.events if e.column == "lockup_state" and e.new == 2.0]
        t = locked[0] if locked else float("nan")
        print("%8.2f %12.3f %14.1f %14.2f" % (sr, t, r.final["fluid_loss_J"],
                                             r.final["slip_loss_J"]))
        rows.append(("speed_ratio", sr, t, r.final["fluid_loss_J"], r.final["slip_loss_J"]))
    base = atdrive.load(os.path.join(SCENARIOS, "fig04_rig_lockup.cfg"))
    ramps = [0.1, 0.25, 0.5, 1.0, 2.0]
    res = atdrive.batch(base, [{"lockup.ramp_time_s": x} for x in ramps])
    print("\nLock-up capacity ramp (a batch on %s):" % (
        "all cores" if atdrive._atdrive.batch_parallel() else "one core"))
    print("%8s %14s %14s" % ("ramp [s]", "fluid loss [J]", "slip loss [J]"))
    for x, r in zip(ramps, res):
        print("%8.2f %14.1f %14.2f" % (x, r.final["fluid_loss_J"], r.final["slip_loss_J"]))
        rows.append(("ramp_time_s", x, float("nan"), r.final["fluid_loss_J"],
                     r.final["slip_loss_J"]))
    with open(os.path.join(out, "lockup_sweep.csv"), "w") as f:
        f.write("swept,value,locked_s,fluid_loss_J,slip_loss_J\n")
        for row in rows:
            f.write("%s,%r,%r,%r,%r\n" % row)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description="Paper Fig. 7 and a small lock-up sweep")
    ap.add_argument("--out", default="fig07_out", help="output folder (created)")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    fig07(args.out)
    sweep(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
