#!/bin/sh
# The studies of docs/studies.md, from runs of the built atdrive:
#   1. lock-up never / from gear 3 (the paper: gears 3 and 4) / from gear 2;
#   2. engine braking with the deceleration fuel cut (the paper's car) against no fuel cut,
#      against a cut from 1100 rpm, and against coasting in neutral whenever the driver lifts
#      off from 20 km/h (atdrive cycle --coast-neutral 20);
#   3. the paper's car against a 500 kg heavier one and an SUV-like body.
# Each on UDDS, HWFET and WLTC 3b (forward, the driver, CVODE at its default tolerances), the
# paper's car with its own parameters and each variant with one parameter file of this folder
# on top (--params), the keys it changes only.
#
# usage: docs/studies/run_studies.sh [--quick] ATDRIVE OUTDIR
#   ATDRIVE  the built atdrive (build/atdrive)
#   OUTDIR   where the runs and the table go (created); the table is OUTDIR/studies.csv
#   --quick  HWFET only (the CTest studies_script)
#
# studies.csv: one row a run, columns
#   study, variant, cycle, l_per_100km, diff_pct (to the study's reference: the paper's car,
#   lock-up from gear 3 and fuel cut), fuel_kg, fluid_loss_J, slip_loss_J, brake_work_J,
#   road_loss_J, engine_work_J, time_locked_s, time_fuel_cut_s (the time with the deceleration
#   fuel cut on), time_outside_tolerance_s, rmsse_kmh.
set -eu

quick=0
if [ "${1:-}" = "--quick" ]; then
    quick=1
    shift
fi
if [ $# -ne 2 ]; then
    echo "usage: $0 [--quick] ATDRIVE OUTDIR" >&2
    exit 2
fi
bin=$1
out=$2
here=$(cd "$(dirname "$0")" && pwd)
if [ ! -x "$bin" ]; then
    echo "$0: $bin: not an executable" >&2
    exit 2
fi
if [ "$quick" -eq 1 ]; then
    cycles="hwfet"
else
    cycles="udds hwfet wltc_3b"
fi
mkdir -p "$out"

# run VARIANT CYCLE [PARAMS_FILE | --OPTION VALUE]: the run's files in OUTDIR/VARIANT.
run() {
    v=$1
    c=$2
    mkdir -p "$out/$v"
    if [ $# -ge 4 ]; then
        "$bin" cycle "$c" --cycles "$here/../../cycles" "$3" "$4" --out "$out/$v" --quiet >/dev/null
    elif [ $# -ge 3 ]; then
        "$bin" cycle "$c" --cycles "$here/../../cycles" --params "$here/$3" --out "$out/$v" --quiet >/dev/null
    else
        "$bin" cycle "$c" --cycles "$here/../../cycles" --out "$out/$v" --quiet >/dev/null
    fi
}

# field FILE NAME: the value of column NAME in the second line of the summary CSV FILE (the
# whole cycle's value: the phases' columns carry their phase's name as a prefix).
field() {
    awk -F, -v name="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == name) col = i }
        NR == 2 { if (!col) { print "missing column " name > "/dev/stderr"; exit 1 }
                  print $col }' "$1"
}

csv="$out/studies.csv"
tmp="$csv.tmp"
echo "study,variant,cycle,l_per_100km,diff_pct,fuel_kg,fluid_loss_J,slip_loss_J,brake_work_J,road_loss_J,engine_work_J,time_locked_s,time_fuel_cut_s,time_outside_tolerance_s,rmsse_kmh" >"$tmp"

# row STUDY VARIANT CYCLE REF_L100: one line of the table from OUTDIR/VARIANT's run.
row() {
    s=$1
    v=$2
    c=$3
    ref=$4
    sum="$out/$v/${c}_summary.csv"
    l=$(field "$sum" l_per_100km)
    d=$(awk -v a="$l" -v b="$ref" 'BEGIN { printf "%+.2f", 100 * (a - b) / b }')
    line="$s,$v,$c,$(printf '%.3f' "$l"),$d"
    for k in fuel_kg fluid_loss_J slip_loss_J brake_work_J road_loss_J engine_work_J; do
        line="$line,$(printf '%.6g' "$(field "$sum" $k)")"
    done
    line="$line,$(printf '%.1f' "$(field "$sum" time_locked_s)")"
    line="$line,$(printf '%.1f' "$(field "$sum" time_fuel_cut_s)")"
    line="$line,$(printf '%.1f' "$(field "$sum" time_outside_tolerance_s)")"
    line="$line,$(printf '%.3f' "$(field "$sum" rmsse_kmh)")"
    echo "$line" >>"$tmp"
}

for c in $cycles; do
    run paper "$c"
    run lockup_never "$c" lockup_never.cfg
    run lockup_gear2 "$c" lockup_gear2.cfg
    run no_fuel_cut "$c" no_fuel_cut.cfg
    run fuel_cut_1100 "$c" fuel_cut_1100.cfg
    run neutral_coast "$c" --coast-neutral 20
    run heavier "$c" heavier.cfg
    run suv "$c" suv.cfg
    ref=$(field "$out/paper/${c}_summary.csv" l_per_100km)
    row lockup lockup_never "$c" "$ref"
    row lockup paper "$c" "$ref"
    row lockup lockup_gear2 "$c" "$ref"
    row fuel_cut paper "$c" "$ref"
    row fuel_cut no_fuel_cut "$c" "$ref"
    row fuel_cut fuel_cut_1100 "$c" "$ref"
    row fuel_cut neutral_coast "$c" "$ref"
    row mass paper "$c" "$ref"
    row mass heavier "$c" "$ref"
    row mass suv "$c" "$ref"
done
mv "$tmp" "$csv"
echo "$csv"
