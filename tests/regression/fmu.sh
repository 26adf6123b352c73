#!/bin/sh
# `atdrive fmu` on the command line, and the FMUs it writes run by an importer we did not
# write: the Modelica Association's fmusim (Reference-FMUs, BSD-2-Clause), which validates
# modelDescription.xml against the FMI schemas when it loads an FMU. fmusim is a test tool,
# not part of the project: it is built here from its sources in ../shared/tools/fmusim beside
# the source tree (or ATD_FMUSIM_DIR), with their build.sh, and that part is skipped, with a
# message, when they are not there (a clone of its own) or when the FMU library is built with
# the sanitizers (an uninstrumented fmusim cannot load it).
# Each of the paper's six scenarios is exported as FMI 2.0 and 3.0 and run by fmusim as model
# exchange with its CVODE (the scenario's tolerance) and as co-simulation (a step per output
# interval); the rig and one driveline also with its explicit Euler method (one step per
# output interval); a driveline FMU exported with --fixed-step is compared with
# `atdrive run --fixed-step`. tests/fmu/compare.py compares each with `atdrive run`: model
# exchange within 1e-3 of each column's scale, co-simulation and Euler within 3e-2, the fixed
# step within 1e-9 (docs/fmu.md).
# usage: sh fmu.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

# The command's own checks.
expect 2 "usage: atdrive fmu" "$cli" fmu
expect 0 "usage: atdrive fmu" "$cli" fmu --help
expect 2 "allowed 2 \(FMI 2.0\) or 3" "$cli" fmu "$src/scenarios/fig04_rig_open.cfg" --fmi 4 --out "$work/x.fmu"
expect 2 "allowed me, cs or both" "$cli" fmu "$src/scenarios/fig04_rig_open.cfg" --fmi 2 --kind xx --out "$work/x.fmu"
expect 2 "must end in .fmu" "$cli" fmu "$src/scenarios/fig04_rig_open.cfg" --fmi 2 --out "$work/x.zip"
expect 2 "fixed-step" "$cli" fmu "$src/scenarios/fig04_rig_open.cfg" --fmi 2 --fixed-step -1 --out "$work/x.fmu"
expect 1 "no_such.cfg" "$cli" fmu "$work/no_such.cfg" --fmi 2 --out "$work/x.fmu"
check "[ ! -e '$work/x.fmu' ]" "a failed export left a file"
expect 0 "FMI 3.0 model exchange, 8 states, 8 event indicators, 2 inputs" \
    "$cli" fmu "$src/scenarios/fig04_rig_open.cfg" --fmi 3 --kind me --out "$work/me3.fmu"
check "unzip -l '$work/me3.fmu' | grep -q 'binaries/x86_64-linux/fig04_rig_open.so'" "FMI 3 binary folder"
check "unzip -l '$work/me3.fmu' | grep -q 'resources/scenario.atdblob'" "the scenario in resources/"
check "unzip -p '$work/me3.fmu' modelDescription.xml | grep -q '<ModelExchange modelIdentifier=\"fig04_rig_open\"'" "ModelExchange element"
check "! unzip -p '$work/me3.fmu' modelDescription.xml | grep -q '<CoSimulation'" "no CoSimulation element for --kind me"
expect 0 "FMI 2.0 co-simulation" "$cli" fmu "$src/scenarios/fig04_rig_open.cfg" --fmi 2 --kind cs --out "$work/cs2.fmu"
check "unzip -l '$work/cs2.fmu' | grep -q 'binaries/linux64/fig04_rig_open.so'" "FMI 2 binary folder"
# the library inside needs libc and libm only
lib=$(dirname "$cli")/atdrive_fmu.so
if readelf -d "$lib" | grep -q 'libasan'; then
    echo "fmu.sh: the FMU library is built with the sanitizers: the fmusim runs are skipped"
    finish
    exit $?
fi
needed=$(readelf -d "$lib" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | sort | tr '\n' ' ')
check "[ '$needed' = 'libc.so.6 libm.so.6 ' ]" "atdrive_fmu.so needs only libc and libm, not: $needed"

fmusim_src=${ATD_FMUSIM_DIR:-}
if [ -z "$fmusim_src" ]; then
    for d in "$src/../shared/tools/fmusim" "$src/../../shared/tools/fmusim"; do
        if [ -f "$d/build.sh" ]; then
            fmusim_src=$d
            break
        fi
    done
fi
if [ -z "$fmusim_src" ] || [ ! -f "$fmusim_src/build.sh" ]; then
    echo "fmu.sh: fmusim's sources are not beside the source tree (../shared/tools/fmusim; or set ATD_FMUSIM_DIR): the runs through an independent importer are skipped"
    finish
    exit $?
fi
if ! sh "$fmusim_src/build.sh" "$work/fmusim" > "$work/fmusim-build.log" 2>&1; then
    bad "building fmusim from $fmusim_src failed: $(tail -5 "$work/fmusim-build.log")"
    finish
    exit $?
fi
fmusim=$work/fmusim/fmusim
py=/usr/bin/python3
compare=$src/tests/fmu/compare.py
# The energy residual is a difference of large sums at round-off; the converter's ratios are
# 0/0 at a vanishing flow; the direction flag of a flow held at zero (flow_mode) switches where
# a slow torque balance crosses, an instant the solver's tolerance moves by tenths of a second
# while the flow stays at zero.
skip=energy_residual_J,efficiency,torque_ratio,shaft_efficiency,flow_mode

# run NAME SCENARIO FMI INTERFACE TOLERANCE [fmusim options]: one fmusim run and its comparison.
run() {
    name=$1 scn=$2 fmi=$3 iface=$4 tol=$5
    shift 5
    dt=$(sed -n 's/^output_interval_s *= *\([0-9.eE+-]*\);.*/\1/p' "$src/scenarios/$scn.cfg")
    out=$work/$name.csv
    if ! "$fmusim" --interface-type "$iface" "$@" --output-file "$out" "$work/${scn}_$fmi.fmu" \
            > "$work/$name.log" 2>&1; then
        bad "fmusim $name failed: $(tail -3 "$work/$name.log")"
        return
    fi
    if result=$("$py" "$compare" "$work/run/$scn.csv" "$out" "$tol" "$dt" --skip "$skip"); then
        ok
    else
        bad "fmusim $name differs from atdrive run: $(printf '%s' "$result" | tail -1)"
    fi
    echo "$name: $(printf '%s' "$result" | tail -1)"
}

for scn in fig04_rig_open fig04_rig_lockup fig07_accel_no_lockup fig07_accel_lockup \
           fig11_neutral_coast fig11_engine_braking; do
    if ! "$cli" run "$src/scenarios/$scn.cfg" --out "$work/run" > /dev/null; then
        bad "atdrive run $scn failed"
        continue
    fi
    rtol=$(sed -n 's/^ *rtol *= *\([0-9.eE+-]*\);.*/\1/p' "$src/scenarios/$scn.cfg")
    rtol=${rtol:-1e-8}
    for fmi in 2 3; do
        if ! "$cli" fmu "$src/scenarios/$scn.cfg" --fmi $fmi --kind both \
                --out "$work/${scn}_$fmi.fmu" > /dev/null; then
            bad "atdrive fmu $scn --fmi $fmi failed"
            continue
        fi
        run "${scn}_fmi${fmi}_me_cvode" "$scn" $fmi me 1e-3 --solver cvode --tolerance "$rtol"
        run "${scn}_fmi${fmi}_cs" "$scn" $fmi cs 3e-2
    done
done
run fig04_rig_lockup_fmi2_me_euler fig04_rig_lockup 2 me 3e-2 --solver euler
run fig07_accel_lockup_fmi3_me_euler fig07_accel_lockup 3 me 3e-2 --solver euler --output-interval 0.001
# A tunable parameter set by fmusim before the run (--start-value; modelDescription.xml
# declares it variability="tunable"): the run with that value, in both interfaces.
if "$cli" run "$src/scenarios/fig07_accel_lockup.cfg" --set vehicle.mass_kg=1873.25 \
        --out "$work/run_heavy" > /dev/null; then
    for iface in me cs; do
        name=fig07_accel_lockup_fmi2_${iface}_mass
        set -- --start-value vehicle.mass_kg 1873.25
        [ "$iface" = me ] && set -- "$@" --solver cvode --tolerance 1e-8
        if ! "$fmusim" --interface-type $iface "$@" --output-file "$work/$name.csv" \
                "$work/fig07_accel_lockup_2.fmu" > "$work/$name.log" 2>&1; then
            bad "fmusim $name failed: $(tail -3 "$work/$name.log")"
            continue
        fi
        # co-simulation: the lock-up clutch locks 0.3 ms later in the steps of 10 ms, and the
        # ramping clutch torque one row apart is 3 % of its scale (test_fmu: the same)
        tol=1e-3
        [ "$iface" = cs ] && tol=5e-2
        if result=$("$py" "$compare" "$work/run_heavy/fig07_accel_lockup.csv" "$work/$name.csv" \
                "$tol" 0.01 --skip "$skip"); then
            ok
        else
            bad "fmusim $name differs from atdrive run --set vehicle.mass_kg=1873.25: $(printf '%s' "$result" | tail -1)"
        fi
        echo "$name: $(printf '%s' "$result" | tail -1)"
    done
else
    bad "atdrive run --set vehicle.mass_kg=1873.25 failed"
fi
# Co-simulation with the fixed-step mode (--fixed-step), steps of ten grid steps: the run of
# `atdrive run --fixed-step` on the same grid, to round-off.
if "$cli" fmu "$src/scenarios/fig07_accel_lockup.cfg" --fmi 3 --kind cs --fixed-step 1e-3 \
        --out "$work/fig07_accel_lockup_fixed_3.fmu" > /dev/null &&
    "$cli" run "$src/scenarios/fig07_accel_lockup.cfg" --fixed-step 1e-3 --out "$work/run_fixed" > /dev/null &&
    "$fmusim" --interface-type cs --output-interval 0.01 --output-file "$work/fixed.csv" \
        "$work/fig07_accel_lockup_fixed_3.fmu" > "$work/fixed.log" 2>&1 &&
    result=$("$py" "$compare" "$work/run_fixed/fig07_accel_lockup.csv" "$work/fixed.csv" 1e-9 0.01 --skip "$skip"); then
    ok
else
    bad "co-simulation with the fixed-step mode differs from atdrive run --fixed-step: $(printf '%s' "${result:-}" | tail -1)"
fi
echo "fig07_accel_lockup_fmi3_cs_fixed_step: $(printf '%s' "${result:-}" | tail -1)"
finish
