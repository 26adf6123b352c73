"""Reference counting and memory: 10,000 runs (and 10,000 failing calls) leave the
interpreter's allocations (tracemalloc) and the process's resident memory where they were,
and no object gains references."""
import gc
import os
import sys
import tracemalloc

import atdrive
from conftest import SANITIZED, scenario_path

N = 10_000


def live_blocks():
    """Number of Python memory blocks alive (tracemalloc): a per-run leak of any Python object
    adds at least one per run; a cache that grows by reallocation keeps its one block."""
    return sum(st.count for st in tracemalloc.take_snapshot().statistics("filename"))


def rss_kib():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * (os.sysconf("SC_PAGE_SIZE") // 1024)


def short_rig():
    s = atdrive.load(scenario_path("fig04_rig_lockup.cfg"))
    s.duration_s = 0.05
    s.output_interval_s = 0.01
    return s


def runs(s, n):
    rows = 0
    for i in range(n):
        r = s.run()
        rows += len(r.rows)
        if i % 3 == 0:
            _ = r.events
        del r
    return rows


def test_no_leak_over_10000_runs():
    s = short_rig()
    # Warm up the same way, traced: the allocator's pools and caches.
    tracemalloc.start()
    runs(s, 2000)
    gc.collect()
    refs = sys.getrefcount(s)
    before_py = live_blocks()
    before = rss_kib()
    rows = runs(s, N)
    gc.collect()
    after = rss_kib()
    after_py = live_blocks()
    tracemalloc.stop()
    assert rows >= N * 6
    assert sys.getrefcount(s) == refs
    # Python-side allocations: nothing kept per run. (Counted in blocks, not bytes: a block
    # of about 1 MB that something in the interpreter reallocates once is traced at its new
    # size when that happens under tracemalloc, whenever that is.)
    assert after_py - before_py < N // 10, (before_py, after_py)
    # The process: a run's row buffer (~1.4 kB) or context leaked 10,000 times would be
    # > 14 MB; allow for allocator noise. (Sanitizer builds keep freed memory in quarantine.)
    limit = 64 * 1024 if SANITIZED else 4 * 1024
    assert after - before < limit, (before, after)


def test_no_leak_over_10000_errors():
    s = atdrive.Scenario("driveline")
    tracemalloc.start()
    for _ in range(1000):
        try:
            s.set("vehicle.mass_kgg", 1.0)
        except atdrive.UnknownKeyError:
            pass
    gc.collect()
    before_py = live_blocks()
    before = rss_kib()
    for i in range(N):
        try:
            if i % 2:
                s.set("vehicle.mass_kg", -1.0)
            else:
                atdrive.Scenario.from_dict({"kind": "rig", "duration_s": -1.0})
        except atdrive.Error:
            pass
    gc.collect()
    after = rss_kib()
    after_py = live_blocks()
    tracemalloc.stop()
    assert after_py - before_py < N // 10, (before_py, after_py)
    assert after - before < (64 * 1024 if SANITIZED else 4 * 1024), (before, after)


def test_rows_outlive_everything():
    # The array keeps its buffer alive alone: scenario and result gone, the rows stay valid.
    s = short_rig()
    rows = s.run().rows
    del s
    gc.collect()
    cap = rows.base
    assert type(cap).__name__ == "PyCapsule"
    refs = sys.getrefcount(cap)
    v = rows["time_s"]  # a view: shares the buffer, holds a reference to its owner
    assert v[-1] == 0.05 and rows["time_s"][-1] == 0.05
    del v
    gc.collect()
    assert sys.getrefcount(cap) == refs
