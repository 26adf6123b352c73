#!/bin/sh
# docs/studies/table_vs_dynamic.sh and the headline claims of docs/studies/table-vs-dynamic.md,
# so that they cannot silently go stale: the table converter made from the dynamic model's
# own characteristic agrees with it where the operation is slow and fuel alike, and departs
# from it in the tip-out transients (engine braking, the neutral coast) and in the start of
# reverse flow, and at the rig's lock-up; a lag of 0.1 s makes the slow parts worse.
# usage: sh table_study.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

expect 2 'usage:' sh "$src/docs/studies/table_vs_dynamic.sh"
expect 0 'table_vs_dynamic.csv' sh "$src/docs/studies/table_vs_dynamic.sh" "$cli" "$work/out"
csv="$work/out/table_vs_dynamic.csv"
check "[ -f '$csv' ] && [ ! -e '$csv.tmp' ]" "no table $csv"

# v SCENARIO VARIANT METRIC: one value of the table.
v() {
    awk -F, -v s="$1" -v n="$2" -v m="$3" '$1 == s && $2 == n && $3 == m { print $4 }' "$csv"
}
lt() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && b != "" && a + 0 < b + 0) }'; }
# claim TEXT A < B
claim() { if lt "$2" "$3"; then ok; else bad "$1: $2 is not below $3"; fi; }

for sc in fig07_accel_lockup fig07_accel_no_lockup; do
    # Slow operation (the launch 0-5 s, the settled last seconds): the table is the model.
    for w in transient settled; do
        claim "$sc $w: engine speed" "$(v $sc table_lag0 engine_speed_rpm_max_$w)" 2
        claim "$sc $w: turbine torque" "$(v $sc table_lag0 turbine_torque_Nm_max_$w)" 0.1
    done
    # A lag of 0.1 s on top of the inertias makes the launch worse, tenfold and more.
    claim "$sc launch, lag 0.1 s against none" \
        "$(awk -v a="$(v $sc table_lag0 engine_speed_rpm_rms_transient)" 'BEGIN { print 10 * a }')" \
        "$(v $sc table_lag0.1 engine_speed_rpm_rms_transient)"
    # Lock-up and shifts within 30 ms.
    for e in lock1_s lock2_s shift1_s shift2_s shift3_s; do
        d=$(v $sc dynamic $e)
        t=$(v $sc table_lag0 $e)
        if [ -n "$d" ]; then
            claim "$sc $e" "$(awk -v a="$d" -v b="$t" 'BEGIN { x = a - b; print x < 0 ? -x : x }')" 0.03
        fi
    done
done
for sc in fig07_accel_lockup fig07_accel_no_lockup fig11_engine_braking fig11_neutral_coast; do
    # Fuel alike to 0.02 %, the fluid loss lower by less than 3 %.
    f=$(v $sc table_lag0 fuel_diff_pct)
    claim "$sc fuel" "$(awk -v a="$f" 'BEGIN { print a < 0 ? -a : a }')" 0.02
    claim "$sc fluid loss below the dynamic's" "$(v $sc table_lag0 fluid_loss_diff_pct)" 0
    claim "$sc fluid loss within 3 %" -3 "$(v $sc table_lag0 fluid_loss_diff_pct)"
done
# The rig: the open converter within 10 rpm; the lock-up's torque-ratio dip only with the
# dynamic converter, the table locking more than 50 ms later, and the locked shaft more than
# 100 rpm apart at the end.
claim "rig open: pump speed" "$(v fig04_rig_open table_lag0 pump_speed_rpm_max)" 10
claim "rig lock-up: the dynamic converter's dip" "$(v fig04_rig_lockup dynamic min_torque_ratio)" 0.95
claim "rig lock-up: no dip with the table" 0.999 "$(v fig04_rig_lockup table_lag0 min_torque_ratio)"
claim "rig lock-up: the table locks later" \
    "$(awk -v a="$(v fig04_rig_lockup dynamic lock_s)" 'BEGIN { print a + 0.05 }')" \
    "$(v fig04_rig_lockup table_lag0 lock_s)"
claim "rig lock-up: the locked shafts apart" 100 \
    "$(awk -v a="$(v fig04_rig_lockup dynamic final_pump_speed_rpm)" -v b="$(v fig04_rig_lockup table_lag0 final_pump_speed_rpm)" 'BEGIN { print b - a }')"
# Over the drive cycles: fuel within 0.1 %, the fluid loss lower.
for cy in udds hwfet us06 wltc_3b; do
    f=$(v cycle_$cy table_lag0 fuel_diff_pct)
    claim "cycle $cy fuel" "$(awk -v a="$f" 'BEGIN { print a < 0 ? -a : a }')" 0.1
    claim "cycle $cy fluid loss below the dynamic's" "$(v cycle_$cy table_lag0 fluid_loss_diff_pct)" 0
done
# The tip-out into engine braking: tens of rpm and of N m apart; the pump torque turns
# negative (engine braking through the converter) more than 0.1 s before the dynamic model's
# flow has reversed.
claim "engine braking tip-out: engine speed" 30 "$(v fig11_engine_braking table_lag0 engine_speed_rpm_max_transient)"
claim "engine braking tip-out: engine torque" 15 "$(v fig11_engine_braking table_lag0 engine_torque_Nm_max_transient)"
claim "engine braking: coast onset" \
    "$(v fig11_engine_braking table_lag0 coast_s)" \
    "$(awk -v a="$(v fig11_engine_braking dynamic coast_s)" 'BEGIN { print a - 0.1 }')"
# The neutral coast: the free turbine's run-down is the torus flow's, which a table lacks.
claim "neutral coast: turbine speed" 150 "$(v fig11_neutral_coast table_lag0 turbine_speed_rpm_max_transient)"
finish
