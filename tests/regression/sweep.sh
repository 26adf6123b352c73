#!/bin/sh
# atdrive sweep: the sweep file's errors (file, line, key), a small grid serial, on 2 threads
# and under mpirun -np 2 with the same table byte for byte, a failed run recorded in its row,
# the series of a chosen run equal to atdrive run's, a resume after a kill (-9, mid-sweep, and
# a cut last line) giving the uninterrupted table, and the Sobol indices of the Ishigami
# function within 0.02 of their exact values.
# usage: sh sweep.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

sc="$src/tests/sweeps"
expect 0 'usage: atdrive sweep SPEC' "$cli" sweep --help

# The sweep file's errors: file, line, key, value, what is allowed.
printf 'scenario = "%s";\nfactors = ( { key = "vehicle.mass_kg"; values = [1.0]; } );\nmetrics = ( { name = "v"; final = "vehicle_speed_kmh"; } );\ndesgin = "grid";\n' \
    "$src/scenarios/fig07_accel_lockup.cfg" > "$work/e1.cfg"
expect 1 "e1.cfg:4: unknown key 'desgin'; did you mean 'design'" "$cli" sweep "$work/e1.cfg" --out "$work/e"
printf 'scenario = "%s";\nfactors = (\n { key = "vehicle.mas_kg"; values = [1.0]; } );\nmetrics = ( { name = "v"; final = "vehicle_speed_kmh"; } );\n' \
    "$src/scenarios/fig07_accel_lockup.cfg" > "$work/e2.cfg"
expect 1 "e2.cfg:3: factors\\[0\\].key = \"vehicle.mas_kg\": unknown parameter 'vehicle.mas_kg' of the driveline; did you mean 'vehicle.mass_kg'" \
    "$cli" sweep "$work/e2.cfg" --out "$work/e"
printf 'scenario = "%s";\nfactors = ( { key = "vehicle.mass_kg"; values = [1500.0]; } );\nmetrics = (\n { name = "v"; final = "vehicle_speed"; } );\n' \
    "$src/scenarios/fig07_accel_lockup.cfg" > "$work/e3.cfg"
expect 1 "e3.cfg:4: metrics\\[0\\] \\(v\\): 'vehicle_speed' is not an output column" "$cli" sweep "$work/e3.cfg" --out "$work/e"
printf 'scenario = "%s";\ndesign = "lhs";\nsamples = 0;\nfactors = ( { key = "vehicle.mass_kg"; range = [1.0, 2.0]; } );\nmetrics = ( { name = "v"; final = "vehicle_speed_kmh"; } );\n' \
    "$src/scenarios/fig07_accel_lockup.cfg" > "$work/e4.cfg"
expect 1 "e4.cfg:3: samples = 0: out of range; allowed \\[1, 1000000\\]" "$cli" sweep "$work/e4.cfg" --out "$work/e"
expect 1 "--set vehicle.mass_kg=-1: vehicle.mass_kg = -1: out of range" \
    "$cli" sweep "$sc/sweep_small.cfg" --out "$work/e" --set vehicle.mass_kg=-1
check "[ ! -e '$work/e' ]" "a refused sweep left output"

# Serial, 2 threads, 2 MPI ranks: one table, byte for byte. No progress line off a terminal.
"$cli" sweep "$sc/sweep_small.cfg" --out "$work/s1" --threads 1 > "$work/s1.out" 2> "$work/s1.err"
check "[ \$? -eq 0 ] && [ ! -s '$work/s1.err' ]" "serial sweep failed or wrote to stderr: $(cat "$work/s1.err")"
t="$work/s1/sweep_small.csv"
check "[ \$(wc -l < '$t') -eq 19 ]" "the table does not have 18 rows and a header"
check "head -1 '$t' | grep -q '^run,converter.stator_exit_angle_deg,gearbox.lockup_min_gear,vehicle.mass_kg,t_50kmh_s,v_final_kmh,fuel_kg,rpm_max,eff_mean,fluid_loss_J,status,message\$'" \
    "table header: $(head -1 "$t")"
check "[ \$(grep -c ',ok,\"\"\$' '$t') -eq 9 ] && [ \$(grep -c ',ATD_ERR_RANGE,\"vehicle.mass_kg = 2000000: out of range' '$t') -eq 9 ]" \
    "9 runs ok and 9 failed with their message expected: $(cat "$t")"
check "grep -q '18 runs (18 this time, 9 failed)' '$work/s1.out'" "summary: $(cat "$work/s1.out")"
OMP_NUM_THREADS=2 "$cli" sweep "$sc/sweep_small.cfg" --out "$work/s2" --quiet --format mat
check "cmp -s '$t' '$work/s2/sweep_small.csv'" "2 threads give another table than 1"
check "head -c 19 '$work/s2/sweep_small.mat' | grep -q 'MATLAB 5.0 MAT-file'" "--format mat wrote no MAT file"
if "$cli" sweep --help | grep -q 'This build: with MPI' && command -v mpirun > /dev/null 2>&1; then
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 \
        mpirun -np 2 --oversubscribe "$cli" sweep "$sc/sweep_small.cfg" --out "$work/s3" \
        > "$work/s3.out" 2>&1
    check "grep -q 'on 2 MPI ranks' '$work/s3.out' && cmp -s '$t' '$work/s3/sweep_small.csv'" \
        "mpirun -np 2 gives another table than the serial run: $(cat "$work/s3.out")"
    check "cmp -s '$work/s1/sweep_small_run4.csv' '$work/s3/sweep_small_run4.csv'" \
        "the series of run 4 differs under MPI"
    # A rank killed mid-sweep: mpirun ends the job and names the rank; the table keeps the
    # rows written, and --resume (here on one machine) completes it as if nothing happened.
    sed 's/samples = 600;/samples = 3000;/; s|"\.\./\.\./scenarios/|"'"$src"'/scenarios/|' \
        "$sc/sweep_lhs.cfg" > "$work/big.cfg"
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1 \
        mpirun -np 2 --oversubscribe "$cli" sweep "$work/big.cfg" --out "$work/dead" \
        > "$work/dead.out" 2>&1 &
    mpid=$!
    i=0
    while [ "$i" -lt 500 ]; do
        n=$(cat "$work/dead/sweep_lhs.csv" 2> /dev/null | wc -l)
        [ "$n" -ge 50 ] && break
        sleep 0.02
        i=$((i + 1))
    done
    victim=$(pgrep -f "^$cli sweep $work/big.cfg" | sort -n | tail -1)
    [ -n "$victim" ] && kill -9 "$victim"
    wait "$mpid"
    mst=$?
    rows=$(($(wc -l < "$work/dead/sweep_lhs.csv") - 1))
    check "[ $mst -ne 0 ] && grep -q 'rank 1' '$work/dead.out' && [ $rows -ge 49 ] && [ $rows -lt 3000 ]" \
        "a killed rank: mpirun exit $mst, $rows rows: $(cat "$work/dead.out")"
    "$cli" sweep "$work/big.cfg" --out "$work/dead" --resume --quiet
    "$cli" sweep "$work/big.cfg" --out "$work/bigfull" --quiet
    check "cmp -s '$work/dead/sweep_lhs.csv' '$work/bigfull/sweep_lhs.csv'" \
        "the table resumed after a dead rank is not the uninterrupted one"
else
    echo "note: atdrive-full built without MPI, or no mpirun: the MPI case is not run"
fi
# Run 4 (stator 56 deg, lock-up from gear 4, 1417 kg; the last factor varies fastest) is
# atdrive run with those values.
"$cli" run "$src/scenarios/fig07_accel_lockup.cfg" --out "$work/r4" --quiet --set duration_s=20 \
    --set converter.stator_exit_angle_deg=56 --set gearbox.lockup_min_gear=4 --set vehicle.mass_kg=1417 > /dev/null
check "cmp -s '$work/s1/sweep_small_run4.csv' '$work/r4/fig07_accel_lockup.csv'" \
    "the series of run 4 is not atdrive run's with its factors"
# Its final speed in the table is the last row's.
v4=$(awk -F, 'NR == 6 { print $6 }' "$t")
vr=$(tail -1 "$work/r4/fig07_accel_lockup.csv" | awk -F, -v h="$(head -1 "$work/r4/fig07_accel_lockup.csv")" \
    'BEGIN { n = split(h, c, ","); for (i = 1; i <= n; i++) if (c[i] == "vehicle_speed_kmh") k = i } { print $k }')
check "[ '$v4' = '$vr' ]" "run 4's v_final_kmh $v4 is not the run's last speed $vr"
# An existing table is kept unless --resume or --force.
expect 1 'exists: --resume continues it, --force starts it anew' "$cli" sweep "$sc/sweep_small.cfg" --out "$work/s1"
cp "$t" "$work/s1/sweep_lhs.csv"
expect 1 'does not start with this sweep' "$cli" sweep "$sc/sweep_lhs.cfg" --out "$work/s1" --resume

# Resume after a kill: the uninterrupted table, no row lost or written twice.
"$cli" sweep "$sc/sweep_lhs.cfg" --out "$work/full" --threads 2 --quiet
"$cli" sweep "$sc/sweep_lhs.cfg" --out "$work/k" --threads 1 --quiet &
pid=$!
i=0
while [ "$i" -lt 400 ]; do
    n=$(cat "$work/k/sweep_lhs.csv" 2> /dev/null | wc -l)
    [ "$n" -ge 40 ] && break
    sleep 0.02
    i=$((i + 1))
done
kill -9 "$pid" 2> /dev/null
wait "$pid" 2> /dev/null
rows=$(($(wc -l < "$work/k/sweep_lhs.csv") - 1))
check "[ $rows -ge 39 ] && [ $rows -lt 600 ]" "the kill did not come mid-sweep ($rows rows of 600)"
# A line cut short, as a kill between two writes of a row would leave it.
printf '%s' "$(sed -n "$((rows + 2))p" "$work/full/sweep_lhs.csv" | cut -c1-20)" >> "$work/k/sweep_lhs.csv"
"$cli" sweep "$sc/sweep_lhs.cfg" --out "$work/k" --resume --threads 2 > "$work/k.out" 2>&1
check "grep -q \"600 runs ($((600 - rows)) this time\" '$work/k.out'" "resume did not run the $((600 - rows)) runs left: $(cat "$work/k.out")"
check "cmp -s '$work/full/sweep_lhs.csv' '$work/k/sweep_lhs.csv'" "the resumed table is not the uninterrupted one"
"$cli" sweep "$sc/sweep_lhs.cfg" --out "$work/k" --resume > "$work/k2.out" 2>&1
check "grep -q '600 runs (0 this time' '$work/k2.out' && cmp -s '$work/full/sweep_lhs.csv' '$work/k/sweep_lhs.csv'" \
    "a second resume changed the table: $(cat "$work/k2.out")"
# SIGINT mid-sweep: exit 130, the rows so far kept, the message says how to continue.
"$cli" sweep "$sc/sweep_lhs.cfg" --out "$work/i" --threads 1 > "$work/i.out" 2>&1 &
pid=$!
i=0
while [ "$i" -lt 400 ]; do
    n=$(cat "$work/i/sweep_lhs.csv" 2> /dev/null | wc -l)
    [ "$n" -ge 20 ] && break
    sleep 0.02
    i=$((i + 1))
done
kill -INT "$pid"
wait "$pid"
st=$?
check "[ $st -eq 130 ] && grep -q 'stopped by SIGINT after [0-9]* of 600 runs.*--resume continues' '$work/i.out'" \
    "SIGINT: exit $st: $(cat "$work/i.out")"
"$cli" sweep "$sc/sweep_lhs.cfg" --out "$work/i" --resume --quiet
check "cmp -s '$work/full/sweep_lhs.csv' '$work/i/sweep_lhs.csv'" "the table resumed after SIGINT differs"

# Sobol indices of the Ishigami function.
"$cli" sweep "$sc/sweep_ishigami.cfg" --out "$work/ishi" > "$work/ishi.out" 2>&1
s="$work/ishi/sweep_ishigami_sobol.csv"
check "[ \$(wc -l < '$s') -eq 4 ]" "the index table does not have 3 rows: $(cat "$work/ishi.out")"
within() { awk -F, -v f="$1" -v c="$2" -v want="$3" '$2 == f { d = $c - want; if (d < 0) d = -d; ok = d <= 0.02 } END { exit !ok }' "$s"; }
for row in 'x1 3 0.3139' 'x2 3 0.4424' 'x3 3 0' 'x1 4 0.5576' 'x2 4 0.4424' 'x3 4 0.2437'; do
    # shellcheck disable=SC2086 # three words
    check "within $row" "Sobol index $row out of 0.02: $(cat "$s")"
done
finish
