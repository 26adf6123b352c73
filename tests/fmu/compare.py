#!/usr/bin/python3
"""Compares the outputs of an FMU run (an importer's CSV: a time column, then output columns)
with `atdrive run` of the same scenario, column by column.

usage: compare.py RUN.csv FMU.csv TOLERANCE GRID_S [--skip COL,...]

The run's rows on its output grid (times t0 + k GRID_S; the rows of event instants between
are left out) are the reference. Each row of the FMU file at a grid time is compared with the
reference at that time and at the grid points either side, the smallest difference counting:
an event that moved by less than a grid interval (a flag that switches one row earlier) is not
a difference. For each output column of the run that the FMU file also has, the largest
difference is printed, absolute and relative to the column's scale (its largest magnitude in
the run, at least 1e-9). The exit status is 1 when a relative difference exceeds TOLERANCE, or
when fewer than 10 instants or no column are shared."""
import csv
import sys


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head = [h.strip().strip('"') for h in rows[0]]
    data = [[float(v) for v in r] for r in rows[1:] if r]
    return head, data


def main(argv):
    if len(argv) < 5:
        print(__doc__, file=sys.stderr)
        return 2
    tol = float(argv[3])
    grid = float(argv[4])
    skip = set()
    if len(argv) > 6 and argv[5] == "--skip":
        skip = set(argv[6].split(","))
    rhead, run = read(argv[1])
    fhead, fmu = read(argv[2])
    t0 = run[0][0]
    ref = {}
    for r in run:
        k = round((r[0] - t0) / grid)
        if abs(t0 + k * grid - r[0]) <= 1e-9 * max(1.0, abs(r[0])):
            ref[k] = r  # the last row at a grid time: after an event there
    got = {}
    for r in fmu:
        k = round((r[0] - t0) / grid)
        if abs(t0 + k * grid - r[0]) <= 1e-9 * max(1.0, abs(r[0])):
            got[k] = r
    common = sorted(set(ref) & set(got))
    if len(common) < 10:
        print(f"compare: only {len(common)} common instants", file=sys.stderr)
        return 1
    worst, worst_name, shown = 0.0, "", 0
    for j, name in enumerate(rhead):
        if j == 0 or name not in fhead or name in skip:
            continue
        c = fhead.index(name)
        scale = max(max(abs(r[j]) for r in run), 1e-9)
        diff, at = 0.0, common[0]
        for k in common:
            d = min(abs(ref[q][j] - got[k][c]) for q in (k - 1, k, k + 1) if q in ref)
            if d > diff:
                diff, at = d, k
        rel = diff / scale
        if rel > worst:
            worst, worst_name = rel, name
        shown += 1
        print(f"{name:28s} max |diff| {diff:11.4e} at t = {t0 + at * grid:<10.6g} "
              f"relative {rel:9.2e}")
    print(f"compare: {len(common)} instants, {shown} columns, largest relative difference "
          f"{worst:.3e} ({worst_name}; tolerance {tol:g})")
    if shown == 0 or worst > tol:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
