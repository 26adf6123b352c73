#!/usr/bin/python3
"""Compares the outputs of an FMU run (an importer's CSV: a time column, then output columns)
with `atdrive run` of the same scenario, column by column, at the times both have.

usage: compare.py RUN.csv FMU.csv TOLERANCE [--skip COL,...]

Both files are reduced to one row per instant (the last: after an event) and joined on the
time rounded to 1e-9 s. For each output column of the run that the FMU file also has, the
largest absolute difference is printed, and relative to the column's scale (its largest
magnitude in the run, at least 1e-9). The exit status is 1 when a relative difference
exceeds TOLERANCE, or when fewer than 10 instants or no column are shared."""
import csv
import sys


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head = [h.strip().strip('"') for h in rows[0]]
    data = {}
    for r in rows[1:]:
        if not r:
            continue
        vals = [float(v) for v in r]
        data[round(vals[0], 9)] = vals
    return head, data


def main(argv):
    if len(argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    tol = float(argv[3])
    skip = set()
    if len(argv) > 5 and argv[4] == "--skip":
        skip = set(argv[5].split(","))
    rhead, run = read(argv[1])
    fhead, fmu = read(argv[2])
    times = sorted(set(run) & set(fmu))
    if len(times) < 10:
        print(f"compare: only {len(times)} common instants", file=sys.stderr)
        return 1
    worst = 0.0
    shown = 0
    for j, name in enumerate(rhead):
        if j == 0 or name not in fhead or name in skip:
            continue
        k = fhead.index(name)
        scale = max(max(abs(run[t][j]) for t in run), 1e-9)
        diff, at = 0.0, times[0]
        for t in times:
            d = abs(run[t][j] - fmu[t][k])
            if d > diff:
                diff, at = d, t
        rel = diff / scale
        worst = max(worst, rel)
        shown += 1
        print(f"{name:28s} max |diff| {diff:11.4e} at t = {at:<10.6g} relative {rel:9.2e}")
    print(f"compare: {len(times)} instants, {shown} columns, largest relative difference "
          f"{worst:.3e} (tolerance {tol:g})")
    if shown == 0 or worst > tol:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
