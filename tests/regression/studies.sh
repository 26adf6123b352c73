#!/bin/sh
# docs/studies/run_studies.sh in its quick mode (HWFET only): the table's shape, and the
# orderings docs/studies.md states from it, so that the studies cannot silently go stale.
# usage: sh studies.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

expect 2 'usage:' sh "$src/docs/studies/run_studies.sh" --quick
expect 0 'studies.csv' sh "$src/docs/studies/run_studies.sh" --quick "$cli" "$work/out"
csv="$work/out/studies.csv"
check "[ -f '$csv' ] && [ ! -e '$csv.tmp' ]" "no table $csv"

# Shape: the header and ten rows (3 lock-up, 4 fuel cut, 3 mass), 15 columns each, on HWFET.
check "[ \"\$(wc -l < '$csv')\" -eq 11 ]" "studies.csv: not 11 lines"
check "awk -F, 'NF != 15 { exit 1 }' '$csv'" "studies.csv: a line without 15 columns"
check "head -1 '$csv' | grep -q '^study,variant,cycle,l_per_100km,diff_pct,fuel_kg,'" \
    "studies.csv: header"
check "awk -F, 'NR > 1 && \$3 != \"hwfet\" { exit 1 }' '$csv'" "studies.csv: a cycle not hwfet"

# v STUDY VARIANT COLUMN: one value of the table.
v() {
    awk -F, -v s="$1" -v n="$2" -v c="$3" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == c) k = i }
        $1 == s && $2 == n { print $k }' "$csv"
}
# cmp_gt A B: A > B as numbers.
gt() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a + 0 > b + 0) }'; }

never=$(v lockup lockup_never fuel_kg)
paper=$(v lockup paper fuel_kg)
gear2=$(v lockup lockup_gear2 fuel_kg)
# docs/studies.md: never costs 3.5 % on HWFET; from gear 2 saves a little (0.01 %) there.
check "gt '$never' '$paper' && gt '$paper' '$gear2'" \
    "lock-up fuels not ordered never > gears 3-4 > from gear 2: $never $paper $gear2"
check "gt \"\$(v lockup lockup_never diff_pct)\" 3 && gt 4 \"\$(v lockup lockup_never diff_pct)\"" \
    "lock-up never: not 3-4 % more fuel on HWFET"
check "gt \"\$(v lockup lockup_gear2 diff_pct)\" -0.5" "lock-up from gear 2: more than 0.5 % less"
check "[ \"\$(v lockup lockup_never time_locked_s)\" = 0.0 ] && [ \"\$(v lockup lockup_never slip_loss_J)\" = 0 ]" \
    "lock-up never: locked or slipping"
check "gt \"\$(v lockup lockup_gear2 time_locked_s)\" \"\$(v lockup paper time_locked_s)\"" \
    "lock-up from gear 2: not longer locked"

# Fuel cut: without it no time in cut and more fuel, more brake work; from 1100 rpm less fuel.
check "[ \"\$(v fuel_cut no_fuel_cut time_fuel_cut_s)\" = 0.0 ] && gt \"\$(v fuel_cut paper time_fuel_cut_s)\" 0" \
    "fuel cut times"
check "gt \"\$(v fuel_cut no_fuel_cut fuel_kg)\" '$paper' && gt '$paper' \"\$(v fuel_cut fuel_cut_1100 fuel_kg)\"" \
    "fuel cut: not ordered no cut > paper > cut from 1100 rpm"
check "gt \"\$(v fuel_cut no_fuel_cut brake_work_J)\" \"\$(v fuel_cut paper brake_work_J)\"" \
    "no fuel cut: not more brake work"

# Coasting in neutral: more fuel than engine braking with the cut (the engine idles where it
# was cut), more brake work (the engine's drag is missing), time in N.
check "gt \"\$(v fuel_cut neutral_coast fuel_kg)\" '$paper' && gt \"\$(v fuel_cut neutral_coast brake_work_J)\" \"\$(v fuel_cut paper brake_work_J)\"" \
    "neutral coasting: not more fuel and more brake work than engine braking"
check "gt \"\$(v fuel_cut paper time_fuel_cut_s)\" \"\$(v fuel_cut neutral_coast time_fuel_cut_s)\"" \
    "neutral coasting: not less time in the fuel cut"
# Mass: heavier costs fuel, the SUV body more; the road loss grows with both.
check "gt \"\$(v mass suv fuel_kg)\" \"\$(v mass heavier fuel_kg)\" && gt \"\$(v mass heavier fuel_kg)\" '$paper'" \
    "mass: not ordered suv > heavier > paper"
check "gt \"\$(v mass heavier road_loss_J)\" \"\$(v mass paper road_loss_J)\"" \
    "heavier: no more road loss"
finish
