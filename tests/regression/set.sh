#!/bin/sh
# --set KEY=VALUE on the commands that read a scenario (run, check, cycle, map, stand): the
# files' checks and messages (unknown key with a suggestion, wrong type, out of range, not
# finite, a rule between values), nothing written on a refusal, and a value set equal to the
# file's giving the file's run bit for bit, the lock-up switched off the paper's run without it.
# usage: sh set.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

acc="$src/scenarios/fig07_accel_lockup.cfg"
expect 1 "atdrive run: --set vehicle.mass_kg=-5: vehicle.mass_kg = -5: out of range; allowed \\(0, 1e\\+06\\] kg" \
    "$cli" run "$acc" --out "$work/r" --set vehicle.mass_kg=-5
check "[ ! -e '$work/r' ]" "a refused --set left output"
expect 1 "--set vehicle.mas_kg=1: unknown parameter 'vehicle.mas_kg' of the driveline; did you mean 'vehicle.mass_kg'" \
    "$cli" run "$acc" --out "$work/r" --set vehicle.mas_kg=1
expect 1 "--set driveline.lockup_enabled=1: driveline.lockup_enabled = 1: expected a boolean; allowed true or false" \
    "$cli" check "$acc" --set driveline.lockup_enabled=1
expect 1 "gearbox.lockup_min_gear = 2.5: expected an integer; allowed \\[1, 10\\]" \
    "$cli" check "$acc" --set gearbox.lockup_min_gear=2.5
expect 1 "converter.stator_exit_angle_deg = inf: not a finite number; allowed range \\(-90, 90\\) deg" \
    "$cli" check "$acc" --set converter.stator_exit_angle_deg=inf
expect 1 "vehicle.mass_kg = abc: expected a number" "$cli" check "$acc" --set vehicle.mass_kg=abc
expect 1 "driveline.start = \"fast\": not an allowed value; allowed values \"idle_drive\", \"rolling_neutral\"" \
    "$cli" check "$acc" --set driveline.start=fast
expect 1 "with --set output_interval_s=100: output_interval_s = 100: out of range; allowed \\(0, 30\\] s" \
    "$cli" check "$acc" --set output_interval_s=100
expect 1 "with --set gearbox.upshift_speeds_kmh\\[0\\]=200.*upshift" \
    "$cli" check "$acc" --set 'gearbox.upshift_speeds_kmh[0]=200'
expect 2 "--set vehicle.mass_kg: expected KEY=VALUE" "$cli" check "$acc" --set vehicle.mass_kg
expect 2 "--set needs KEY=VALUE" "$cli" run "$acc" --set
expect 0 "ok with 4 --set values" "$cli" check "$acc" --set converter.stator_exit_angle_deg=62 \
    --set vehicle.mass_kg=1600 --set driveline.lockup_enabled=false --set solver.max_num_steps=5000
expect 1 "atdrive cycle: --set vehicle.mass_kg=1e9: vehicle.mass_kg = 1e\\+09: out of range" \
    "$cli" cycle udds --out "$work/c" --set vehicle.mass_kg=1e9
check "[ ! -e '$work/c' ]" "a refused cycle --set left output"
expect 1 "atdrive map: --set converter.pump_radius_m=2: converter.pump_radius_m = 2: out of range; allowed \\(0, 1\\] m" \
    "$cli" map --set converter.pump_radius_m=2
expect 1 "unknown key 'vehicle.mass_kg' here; allowed the converter parameters" \
    "$cli" map --set vehicle.mass_kg=2
expect 1 "atdrive stand: --set converter.density_kg_m3=0" "$cli" stand --set converter.density_kg_m3=0

# The same value as the file's: the same run, bit for bit; the lock-up off: the paper's
# reference run without lock-up.
mkdir -p "$work/a" "$work/b" "$work/n"
"$cli" run "$acc" --out "$work/a" --quiet > /dev/null 2>&1
"$cli" run "$acc" --out "$work/b" --quiet --set vehicle.mass_kg=1417 \
    --set driveline.lockup_enabled=true > /dev/null 2>&1
check "cmp -s '$work/a/fig07_accel_lockup.csv' '$work/b/fig07_accel_lockup.csv'" \
    "--set with the file's values changed the run"
"$cli" run "$acc" --out "$work/n" --quiet --set driveline.lockup_enabled=false > /dev/null 2>&1
"$cli" run "$src/scenarios/fig07_accel_no_lockup.cfg" --out "$work/a" --quiet > /dev/null 2>&1
check "cmp -s '$work/n/fig07_accel_lockup.csv' '$work/a/fig07_accel_no_lockup.csv'" \
    "--set driveline.lockup_enabled=false is not the run without lock-up"
# A converter parameter reaches map: the stall torque ratio changes with the stator angle.
"$cli" map > "$work/m0.csv" 2>&1
"$cli" map --set converter.stator_exit_angle_deg=62 > "$work/m1.csv" 2>&1
check "! cmp -s '$work/m0.csv' '$work/m1.csv'" "map --set converter.stator_exit_angle_deg changed nothing"
finish
