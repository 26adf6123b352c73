#!/bin/sh
# Sweep throughput (docs/performance.md#sweeps): one invocation, interleaved rounds.
#
#   sh bench/sweep_bench.sh ATDRIVE SOURCE_DIR WORK_DIR [ROUNDS]
#
# The sweep is a Latin hypercube of 96 runs of the full-throttle launch of docs/sweeps.md
# (docs/sweeps/launch.cfg, 30 s, a row every 0.01 s; each run's metrics from every row). Each
# round runs, in turn: the sweep on 1 thread, on 2 threads, under `mpirun -np 2` (when
# atdrive-full has MPI and mpirun is there), and 12 processes `atdrive run launch.cfg`, the
# cost of one run as a user runs it (start-up, reading, the run, its CSV). It prints the
# medians over the rounds: runs per second, the speed-up against 1 thread and its efficiency
# (speed-up / workers), and the cost of a run in the sweep against one `atdrive run` process.
set -u
cli=$1
src=$(cd "$2" && pwd)
work=$3
rounds=${4:-5}
rm -rf "$work"
mkdir -p "$work"
spec="$work/bench_sweep.cfg"
cat > "$spec" <<CFG
name = "bench_sweep";
scenario = "$src/docs/sweeps/launch.cfg";
design = "lhs";
samples = 96;
seed = 3;
factors = (
  { key = "converter.stator_exit_angle_deg"; range = [55.0, 64.0]; },
  { key = "gearbox.lockup_min_gear"; values = [2, 3, 4]; },
  { key = "vehicle.mass_kg"; range = [1300.0, 1700.0]; }
);
metrics = (
  { name = "t_0_100_s"; time_to = "vehicle_speed_kmh"; value = 100.0; },
  { name = "fuel_kg"; final = "fuel_used_kg"; },
  { name = "rpm_max"; max = "engine_speed_rpm"; }
);
CFG
mpi=0
if "$cli" sweep --help | grep -q 'This build: with MPI' && command -v mpirun > /dev/null 2>&1; then
    mpi=1
fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
now() { date +%s.%N; }
# secs FILE CMD...: appends the wall seconds of CMD (the whole process) and the sweep's own
# time from its summary line ("in X s": after start-up, MPI_Init and reading) to FILE.
secs() {
    f=$1
    shift
    t0=$(now)
    "$@" > "$work/out" 2>&1 || echo "bench: failed: $*: $(cat "$work/out")" >&2
    t1=$(now)
    inner=$(sed -n 's/.* in \([0-9.]*\) s (.*/\1/p' "$work/out" | head -1)
    awk -v a="$t0" -v b="$t1" -v i="$inner" 'BEGIN { printf "%.6f %s\n", b - a, i }' >> "$f"
}
: > "$work/t1"; : > "$work/t2"; : > "$work/tm"; : > "$work/tr"
r=0
while [ "$r" -lt "$rounds" ]; do
    secs "$work/t1" "$cli" sweep "$spec" --out "$work/o1" --threads 1 --force
    secs "$work/t2" "$cli" sweep "$spec" --out "$work/o2" --threads 2 --force
    if [ "$mpi" -eq 1 ]; then
        OMP_NUM_THREADS=1 secs "$work/tm" mpirun -np 2 --oversubscribe --bind-to core "$cli" \
            sweep "$spec" --out "$work/om" --force
    fi
    k=0
    t0=$(now)
    while [ "$k" -lt 12 ]; do
        "$cli" run "$src/docs/sweeps/launch.cfg" --out "$work/run" --quiet > /dev/null 2>&1
        k=$((k + 1))
    done
    t1=$(now)
    awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.6f %.6f\n", (b - a) / 12, (b - a) / 12 }' >> "$work/tr"
    r=$((r + 1))
done
cmp -s "$work/o1/bench_sweep.csv" "$work/o2/bench_sweep.csv" || echo "bench: 1 and 2 threads differ" >&2
if [ "$mpi" -eq 1 ]; then
    cmp -s "$work/o1/bench_sweep.csv" "$work/om/bench_sweep.csv" || echo "bench: MPI differs" >&2
fi
# median FILE COLUMN
median() { awk -v c="$2" '{ print $c }' "$1" | sort -g | awk '{ v[NR] = $1 } END { if (NR == 0) print ""; else if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
echo "sweep of 96 runs of docs/sweeps/launch.cfg, $rounds rounds, medians ($(nproc) processors)"
echo "  (whole: the process, start-up included; sweep: the runs alone, the summary's time)"
printf '  %-14s %9s %9s %10s %9s %11s\n' "" "whole s" "sweep s" "runs/s" "speed-up" "efficiency"
s1=$(median "$work/t1" 2)
line() {
    w=$(median "$1" 1)
    s=$(median "$1" 2)
    [ -n "$s" ] && awk -v n="$2" -v k="$3" -v w="$w" -v s="$s" -v s1="$s1" 'BEGIN {
        printf "  %-14s %9.3f %9.3f %10.1f %9.2f %11.2f\n", n, w, s, 96 / s, s1 / s, s1 / s / k }'
}
line "$work/t1" "1 thread" 1
line "$work/t2" "2 threads" 2
[ "$mpi" -eq 1 ] && line "$work/tm" "2 MPI ranks" 2
mr=$(median "$work/tr" 1)
awk -v s1="$s1" -v mr="$mr" 'BEGIN {
    printf "  one atdrive run process: %.2f ms; a run in the 1-thread sweep: %.2f ms (%.3f of it)\n",
        1000 * mr, 1000 * s1 / 96, s1 / 96 / mr }'
