#!/bin/sh
# atdrive cycle: usage, a bad cycle file of each kind gets its message (file, line, column,
# value, allowed range) with exit status 1 and no output, a good file in each of the three
# forms runs, and the summary files agree with the time series.
# usage: sh cycle.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

expect 0 'usage: atdrive cycle' "$cli" cycle --help
expect 2 'missing cycle NAME or FILE' "$cli" cycle
expect 2 'unexpected argument' "$cli" cycle udds --frobnicate
expect 2 'needs --fixed-step' "$cli" cycle udds --fixed-events grid
expect 2 'coast-neutral is for the forward run' "$cli" cycle udds --coast-neutral 20 --backward
expect 2 'option --coast-neutral = -3 is out of range; allowed \[0, 360\]' "$cli" cycle udds --coast-neutral -3
expect 1 "no cycle 'nosuch'" "$cli" cycle nosuch --cycles "$src/cycles"

# bad FILE CONTENT STATUS PATTERN: the message, the status, and nothing written.
bad_cycle() {
    printf "$2" > "$work/$1"
    expect "$3" "$4" "$cli" cycle "$work/$1" --out "$work/out_$1"
    check "[ ! -e '$work/out_$1/${1%.*}.csv' ] && [ ! -e '$work/out_$1/${1%.*}_summary.json' ]" \
        "a bad cycle file $1 left output"
}
bad_cycle order.csv 'time_s,speed_kmh\n0,0\n3,10\n2,12\n' 1 \
    'order.csv:4: time_s = 2: times must increase; the previous time is 3 s'
bad_cycle negative.csv '# a comment\ntime_s,speed_kmh\n0,0\n1,-5\n' 1 \
    'negative.csv:4: speed_kmh = -5: out of range; allowed \[0, 500\] km/h'
bad_cycle gap.csv 'time_s,speed_kmh\n0,0\n3,10\n100,10\n' 1 \
    'gap.csv:4: time_s = 100: a gap of 97 s after 3 s; allowed at most 60 s between points'
bad_cycle hole.csv 'time_s,speed_kmh\n0,0\n1,\n2,3\n' 1 \
    'hole.csv:3: speed_kmh: no value \(a gap in the trace\)'
bad_cycle nounit.csv 'time_s,speed\n0,0\n1,2\n' 1 \
    "nounit.csv:1: column 'speed' has no unit"
bad_cycle grade.csv 'time_s,speed_kmh,grade_percent\n0,0,0\n1,5,60\n' 1 \
    'grade.csv:3: grade_percent = 60: out of range; allowed \[-30, 30\] %'
bad_cycle list.txt '0 1 2 3\n' 1 'list.txt:1: no header and no unit'
bad_cycle unknown.csv 'time_s,speed_kmh,slope\n0,0,0\n' 1 "unknown.csv:1: unknown column 'slope'"
bad_cycle short.csv 'time_s,speed_kmh\n0,0,1\n' 1 'short.csv:2: 3 values; the header has 2 columns'
bad_cycle word.csv 'time_s,speed_kmh\n0,zero\n' 1 "word.csv:2: speed_kmh = 'zero': not a finite number"
bad_cycle one.csv 'time_s,speed_kmh\n0,0\n' 1 'one.csv: 1 point; a cycle needs at least two'
bad_cycle twice.csv 'time_s,speed_kmh,speed_m_s\n0,0,0\n' 1 "columns 'speed_kmh' and 'speed_m_s' give the same quantity"
# atdrive check takes a cycle file too.
expect 0 'cycle udds: 1370 points, 1369 s, 11.99[0-9] km, 2 phases' "$cli" check "$src/cycles/udds.csv"
expect 0 'cycle nedc: 1180 points, 1179 s, 11.01[0-9] km, 2 phases' "$cli" check "$src/cycles/nedc_kmh.txt"
expect 1 'order.csv:4: time_s = 2: times must increase' "$cli" check "$work/order.csv"

# Hostile files: a NUL byte, a directory, a control character in a column name (escaped in
# the message, never written to the terminal as it is), an empty file.
printf 'time_s,speed_kmh\n0,0\000\n' > "$work/nul.csv"
expect 1 'nul.csv: contains a NUL byte' "$cli" cycle "$work/nul.csv" --out "$work/out_nul"
mkdir -p "$work/dir.csv"
expect 1 'dir.csv' "$cli" cycle "$work/dir.csv" --out "$work/out_dir"
printf 'time_s,speed\033[31m_kmh\n0,0\n' > "$work/esc.csv"
expect 1 "unknown column 'speed[?][[]31m_kmh'" "$cli" cycle "$work/esc.csv" --out "$work/out_esc"
check "! '$cli' cycle '$work/esc.csv' --out '$work/out_esc' 2>&1 | grep -q \"\$(printf '\\033')\"" \
    "a control character of a cycle file reached the terminal"
: > "$work/empty.csv"
expect 1 'empty.csv: empty file' "$cli" cycle "$work/empty.csv" --out "$work/out_empty"
for d in nul dir esc empty; do
    check "[ ! -e '$work/out_$d' ] || [ -z \"\$(ls -A '$work/out_$d')\" ]" "cycle $d left output"
done
printf 'time_s,speed_kmh\n0,0\n10,0\n' > "$work/phased.csv"
printf 'phase,start_s,end_s\nlate,5,20\n' > "$work/phased.phases.csv"
expect 1 'phased.phases.csv:2: phase late = \[5, 20\] s: out of range' \
    "$cli" cycle "$work/phased.csv" --out "$work/out_phased"
printf 'phase,start_s,end_s\n"a,b",0,5\n' > "$work/phased.phases.csv"
expect 1 "phased.phases.csv:2: expected NAME,START_S,END_S" "$cli" cycle "$work/phased.csv" --out "$work/out_phased"
printf 'phase,start_s,end_s\nlow;er,0,5\n' > "$work/phased.phases.csv"
expect 1 "phased.phases.csv:2: phase name 'low;er': allowed" "$cli" cycle "$work/phased.csv" --out "$work/out_phased"

# A short cycle in each form runs: a launch, a cruise, a stop.
printf '# ours\ntime_s,speed_kmh,grade_percent\n0,0,0\n2,0,0\n12,40,0\n30,40,2\n40,0,2\n46,0,0\n' \
    > "$work/hill.csv"
expect 0 'cycle hill: 46 s simulated' "$cli" cycle "$work/hill.csv" --out "$work/o"
printf 'cycSecs,cycMps,cycGrade,cycRoadType\r\n0,0,0,0\r\n2,0,0,0\r\n12,10,0,0\r\n20,0,0,0\r\n25,0,0,0' \
    > "$work/fastsim.csv"
expect 0 'cycle fastsim: 25 s simulated' "$cli" cycle "$work/fastsim.csv" --out "$work/o"
printf '0 0 2 4 6 8 10 12\n14 16 12 8 4 0 0 0\n' > "$work/short_kmh.txt"
expect 0 'cycle short: 15 s simulated' "$cli" cycle "$work/short_kmh.txt" --out "$work/o"
for f in hill fastsim short; do
    check "[ -s '$work/o/$f.csv' ] && [ -s '$work/o/${f}_summary.json' ] && [ \$(wc -l < '$work/o/${f}_summary.csv') -eq 2 ]" \
        "cycle $f: time series or summary missing"
done
# The summary's fuel is the last row's fuel_used_kg.
col() { head -1 "$1" | tr ',' '\n' | grep -nx "$2" | cut -d: -f1; }
fuel=$(awk -F, -v c="$(col "$work/o/hill.csv" fuel_used_kg)" 'END { print $c }' "$work/o/hill.csv")
sfuel=$(awk -F, -v c="$(col "$work/o/hill_summary.csv" fuel_kg)" 'NR == 2 { print $c }' "$work/o/hill_summary.csv")
check "awk -v a='$fuel' -v b='$sfuel' 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= 1e-9 * a) }'" \
    "summary fuel $sfuel is not the time series' $fuel"
# Every column of a cycle's time series is documented in docs/file-formats.md.
for c in $(head -1 "$work/o/hill.csv" | tr ',' ' '); do
    check "grep -q '^| \`$c\` |' '$src/docs/file-formats.md'" "docs/file-formats.md lacks the cycle column $c"
done

# epa: UDDS and HWFET and their 55/45 combination by distance (fuel per distance weighted).
expect 0 'EPA combined \(55 % UDDS, 45 % HWFET by distance\)' "$cli" cycle epa --cycles "$src/cycles" --out "$work/epa" --quiet
j="$work/epa/epa_combined_summary.json"
check "awk -F': ' '/udds_l/ { u = \$2 + 0 } /hwfet_l/ { h = \$2 + 0 } /combined_l_per/ { c = \$2 + 0 } /combined_mpg/ { m = \$2 + 0 } END { d = c - (0.55 * u + 0.45 * h); e = m - 1 / (0.55 / (235.2145833 / u) + 0.45 / (235.2145833 / h)); exit !(u > 0 && h > 0 && d * d < 1e-18 && e * e < 1e-10) }' '$j'" \
    "the EPA combination is not 55/45 by distance"
check "[ -s '$work/epa/udds_summary.json' ] && [ -s '$work/epa/hwfet_summary.json' ]" "epa wrote no cycle summaries"
# The time in the fuel cut is the time series' (each row's state held to the next row), and
# UDDS has some; the JSON and the CSV summary give the same number, the same text.
u="$work/epa/udds"
cut=$(awk -F, -v c="$(col "$u.csv" fuel_cut)" 'NR > 2 && pc == 1 { s += $1 - pt } NR > 1 { pt = $1; pc = $c } END { printf "%.9f", s }' "$u.csv")
scut=$(awk -F, -v c="$(col "${u}_summary.csv" time_fuel_cut_s)" 'NR == 2 { print $c }' "${u}_summary.csv")
check "awk -v a='$cut' -v b='$scut' 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(a > 10 && d <= 1e-6) }'" \
    "UDDS summary time_fuel_cut_s $scut is not the time series' $cut s (or none)"
check "grep -q '\"time_fuel_cut_s\": $scut,' '${u}_summary.json'" "JSON and CSV summaries differ in time_fuel_cut_s"

# A driveline scenario that drives a cycle: driveline.cycle, relative to the scenario file;
# without duration_s the whole cycle; the driver's columns may be chosen.
printf 'kind = "driveline";\noutput_interval_s = 0.5;\ncolumns = ["time_s", "reference_speed_kmh", "vehicle_speed_kmh", "brake_Nm"];\ndriveline = {\n  cycle = "hill.csv";\n};\n' \
    > "$work/drive.cfg"
expect 0 'scenario drive \(driveline\), 46 s' "$cli" check "$work/drive.cfg"
expect 0 'scenario drive: 46 s simulated' "$cli" run "$work/drive.cfg" --out "$work/o"
check "head -1 '$work/o/drive.csv' | grep -qx 'time_s,reference_speed_kmh,vehicle_speed_kmh,brake_Nm'" \
    "the scenario's driver columns are not written"
printf 'kind = "driveline";\nduration_s = 20.0;\ndriveline = {\n  cycle = "hill.csv";\n  throttle_deg = 5.0;\n};\n' \
    > "$work/both.cfg"
expect 1 'both.cfg:5: driveline.throttle_deg: not used with driveline.cycle' "$cli" check "$work/both.cfg"
printf 'kind = "driveline";\ndriveline = {\n  cycle = "order.csv";\n};\n' > "$work/badref.cfg"
expect 1 'badref.cfg:3: in driveline.cycle = "order.csv": .*order.csv:4: time_s = 2: times must increase' \
    "$cli" check "$work/badref.cfg"
# The backward mode: the same cycle files, the same messages for bad ones and nothing written;
# its three files, the summary's fuel the last row's, its columns documented.
expect 2 '--step needs --backward' "$cli" cycle udds --step 0.1
expect 2 'leave out --backward' "$cli" cycle udds --backward --figures
expect 2 '--fixed-step is for the forward run' "$cli" cycle udds --backward --fixed-step 0.001
expect 1 'order.csv:4: time_s = 2: times must increase' "$cli" cycle "$work/order.csv" --backward --out "$work/out_bw_order"
expect 1 'grade.csv:3: grade_percent = 60' "$cli" cycle "$work/grade.csv" --backward --out "$work/out_bw_grade"
check "[ ! -e '$work/out_bw_order/order_backward.csv' ] && [ ! -e '$work/out_bw_grade/grade_backward_summary.json' ]" \
    "a bad cycle file left backward output"
expect 0 'cycle hill backward: 5 steps' "$cli" cycle "$work/hill.csv" --backward --out "$work/b"
expect 0 'cycle hill backward: 460 steps' "$cli" cycle "$work/hill.csv" --backward --step 0.1 --out "$work/b01"
check "[ -s '$work/b/hill_backward.csv' ] && [ -s '$work/b/hill_backward_summary.json' ] && [ \$(wc -l < '$work/b/hill_backward_summary.csv') -eq 2 ]" \
    "backward: time series or summary missing"
fuel=$(awk -F, -v c="$(col "$work/b/hill_backward.csv" fuel_used_kg)" 'END { print $c }' "$work/b/hill_backward.csv")
sfuel=$(awk -F, -v c="$(col "$work/b/hill_backward_summary.csv" fuel_kg)" 'NR == 2 { print $c }' "$work/b/hill_backward_summary.csv")
check "awk -v a='$fuel' -v b='$sfuel' 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(a > 0 && d <= 1e-9 * a) }'" \
    "backward summary fuel $sfuel is not the time series' $fuel"
for c in $(head -1 "$work/b/hill_backward.csv" | tr ',' ' '); do
    check "grep -q '^| \`$c\` |' '$src/docs/file-formats.md'" "docs/file-formats.md lacks the backward column $c"
done

# --figures (handed to atdrive-full): six figures in PNG and SVG and the report; the SVGs
# the same in a second run.
expect 0 'wrote 12 figure files and .*hill_report.html' "$cli" cycle "$work/hill.csv" --figures --quiet --out "$work/f1"
expect 0 'wrote 12 figure files' "$cli" cycle "$work/hill.csv" --figures --quiet --out "$work/f2"
for f in speed gear pedals engine_map fuel losses; do
    check "[ -s '$work/f1/hill_$f.png' ] && [ -s '$work/f1/hill_$f.svg' ]" "figure hill_$f missing or empty"
    check "cmp -s '$work/f1/hill_$f.svg' '$work/f2/hill_$f.svg'" "figure hill_$f.svg differs between two runs"
    check "grep -q 'hill_$f.png' '$work/f1/hill_report.html'" "the report lacks hill_$f"
done
check "grep -q 'L/100 km' '$work/f1/hill_report.html'" "the report has no summary table"
finish
