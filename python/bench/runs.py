#!/usr/bin/env python3
"""N runs of a scenario in one process, through the binding (py) or timed by the extension's
C loop (c): the two commands of a `farm-bench` pair (docs/python.md, Overhead).

    PYTHONPATH=build/python farm-bench -n 10 --timeout 300 \\
        --vs "/usr/bin/python3 python/bench/runs.py c 300" -- /usr/bin/python3 python/bench/runs.py py 300

The same with N = 0 gives the start-up both share (the interpreter, NumPy, the scenario)."""
import os
import sys

import atdrive
from atdrive import _atdrive

HERE = os.path.dirname(os.path.abspath(__file__))
path = sys.argv[3] if len(sys.argv) > 3 else os.path.join(HERE, "..", "..", "scenarios",
                                                          "fig07_accel_lockup.cfg")
s = atdrive.load(path)
n = int(sys.argv[2])
if sys.argv[1] == "py":
    for _ in range(n):
        r = s.run()
        del r
elif sys.argv[1] == "c":
    _atdrive._c_run_times(s, n)
else:
    sys.exit("usage: runs.py py|c N [SCENARIO]")
