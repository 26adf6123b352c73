#!/usr/bin/env python3
"""The cost of a run from Python against the same run from C, in one process.

For each scenario, pairs of runs alternate: the C baseline (atd_run_scenario with its rows
collected in memory by a C callback, timed in C: atdrive._atdrive._c_run_times) and the same
run through the binding (Scenario.run: the GIL released, the rows in a buffer handed to a
NumPy structured array, the Result object). The ratio is median(Python) / median(C), the
extra time per run their difference; the ratio of the minima is less sensitive to a loaded
machine. Usage (from a build tree, docs/python.md):

    PYTHONPATH=build/python /usr/bin/python3 python/bench/bench_python.py [--pairs N]
"""
import argparse
import os
import statistics
import sys
import time

import atdrive
from atdrive import _atdrive

SOURCE = os.environ.get("ATD_SOURCE_DIR", os.path.join(os.path.dirname(
    os.path.abspath(__file__)), "..", ".."))


def cases():
    sc = os.path.join(SOURCE, "scenarios")
    short = atdrive.load(os.path.join(sc, "fig04_rig_lockup.cfg"))
    short.duration_s, short.output_interval_s = 0.05, 0.01
    yield "rig 0.05 s (6 rows)", short
    yield "fig04 rig 5 s (5,013 rows)", atdrive.load(os.path.join(sc, "fig04_rig_lockup.cfg"))
    yield "fig07 driveline 30 s (3,031 rows)", atdrive.load(
        os.path.join(sc, "fig07_accel_lockup.cfg"))
    fine = atdrive.load(os.path.join(sc, "fig07_accel_lockup.cfg"))
    fine.output_interval_s = 0.001
    yield "fig07, 1 ms rows (30,031 rows)", fine


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=200)
    args = ap.parse_args()
    print("python %s, numpy, atdrive %s" % (sys.version.split()[0], atdrive.library_version))
    print("%-34s %10s %12s %7s %10s %10s" % ("run (medians; min ratio)", "C [ms]",
                                              "Python [ms]", "ratio", "extra [us]",
                                              "min ratio"))
    for name, s in cases():
        for _ in range(5):  # warm-up
            s.run()
            _atdrive._c_run_times(s, 1)
        c, p = [], []
        for _ in range(args.pairs):
            c.extend(_atdrive._c_run_times(s, 1))
            t0 = time.perf_counter()
            r = s.run()
            p.append(time.perf_counter() - t0)
            del r
        mc, mp = statistics.median(c), statistics.median(p)
        print("%-34s %10.4f %12.4f %7.3f %10.1f %10.3f" % (name, mc * 1e3, mp * 1e3, mp / mc,
                                                          (mp - mc) * 1e6, min(p) / min(c)))


if __name__ == "__main__":
    main()
