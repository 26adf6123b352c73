"""Threads and batches: runs on several Python threads at once (the GIL released) give the
serial results bit for bit; atd_run_batch over a list of variants gives each variant's own
run's final row bit for bit, on all cores."""
import threading

import numpy as np
import pytest

import atdrive
from conftest import same_bits, scenario_path


def accel(duration=6.0):
    s = atdrive.load(scenario_path("fig07_accel_lockup.cfg"))
    s.duration_s = duration
    return s


def test_threads_equal_serial():
    masses = [1200.0, 1417.0, 1600.0, 1800.0, 2000.0, 2200.0]
    serial = {}
    for m in masses:
        s = accel()
        s.set("vehicle.mass_kg", m)
        serial[m] = s.run().rows
    got = {}
    errors = []

    def work(m):
        try:
            s = accel()
            s.set("vehicle.mass_kg", m)
            for _ in range(3):
                got.setdefault(m, []).append(s.run().rows)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(m,)) for m in masses]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for m in masses:
        for rows in got[m]:
            assert rows.dtype == serial[m].dtype
            for n in rows.dtype.names:
                assert same_bits(rows[n], serial[m][n]), (m, n)
    # The masses differ in their results (the comparison can fail).
    assert not same_bits(serial[1200.0]["vehicle_speed_m_s"], serial[2200.0]["vehicle_speed_m_s"])


def test_one_scenario_shared_by_threads():
    # A run reads its scenario only: one Scenario object run from four threads at once.
    s = accel(3.0)
    ref = s.run().rows
    out = [None] * 4

    def work(i):
        out[i] = s.run().rows

    ts = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    [t.start() for t in ts]
    [t.join() for t in ts]
    for rows in out:
        assert same_bits(rows.view(np.float64), ref.view(np.float64))


def test_gil_released_during_a_run():
    # A Python thread keeps counting while the main thread is inside a long run.
    s = accel(30.0)
    s.output_interval_s = 0.001
    counts = []
    stop = threading.Event()

    def count():
        n = 0
        while not stop.is_set():
            n += 1
        counts.append(n)

    t = threading.Thread(target=count)
    t.start()
    try:
        r = s.run()
    finally:
        stop.set()
        t.join()
    assert len(r.rows) > 30000 and counts[0] > 0


def test_batch_equals_single_runs():
    base = accel()
    variants = [{"vehicle.mass_kg": m, "engine.idle_speed_rpm": rpm}
                for m in (1300.0, 1500.0, 1700.0) for rpm in (700.0, 800.0)]
    results = atdrive.batch(base, variants)
    assert len(results) == len(variants) and all(r.ok for r in results)
    for r, v in zip(results, variants):
        s = base.copy()
        for k, x in v.items():
            s.set(k, x)
        # A batch keeps no rows: its final row is that of the same run without rows (whose
        # solver does not stop at the output times), bit for bit.
        one = s.run(rows=False)
        assert len(one.rows) == 0
        assert same_bits(np.array(list(r.final.values())), np.array(one.final_row))
        # ... and close to the last row of the run with rows.
        last = s.run().rows[-1]
        assert abs(r.final["vehicle_speed_m_s"] - last["vehicle_speed_m_s"]) < 1e-6
        assert r.variant == v and r.stats["steps"] > 0
    # The base scenario is untouched by the batch.
    assert base.get("vehicle.mass_kg") == 1417.0
    # Serial and parallel: the same numbers.
    serial = atdrive.batch(base, variants, threads=1)
    for a, b in zip(results, serial):
        assert a.final == b.final


def test_batch_checks_variants_first():
    base = accel()
    with pytest.raises(atdrive.UnknownKeyError) as e:
        atdrive.batch(base, [{"vehicle.mass_kg": 1500.0}, {"vehicle.mass_kgg": 1.0}])
    assert str(e.value).startswith("variant 1: ")
    with pytest.raises(atdrive.RangeError):
        atdrive.batch(base, [{"vehicle.mass_kg": -1.0}])
    assert atdrive.batch(base, []) == []


def test_batch_failure_is_reported_per_variant():
    base = accel(2.0)
    # Rules between parameters are checked when the variant's assembly is built: a gear
    # ratio table that does not fall fails that variant only.
    res = atdrive.batch(base, [{}, {"gearbox.ratios[1]": 3.5}])
    assert res[0].ok and not res[1].ok
    assert isinstance(res[1].error, atdrive.Error) and res[1].message
    with pytest.raises(atdrive.Error):
        atdrive.batch(base, [{}, {"gearbox.ratios[1]": 3.5}], raise_on_error=True)
