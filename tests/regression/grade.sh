#!/bin/sh
# driveline.grade in a scenario file: the road grade over time or over the distance driven,
# as rise over run, in percent or in degrees. The three forms of one grade give the same run
# bit for bit; a grade over distance follows the distance driven (the driver's grade column
# is the profile interpolated at distance_m); bad input gets its message and no output.
# usage: sh grade.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

scenario() { # NAME GRADE_GROUP [DRIVELINE_KEYS]
    printf 'kind = "driveline";\nduration_s = 30.0;\noutput_interval_s = 0.1;\ndriveline = {\n  %s\n  grade = %s;\n};\n' \
        "${3:-throttle_deg = 30.0;}" "$2" > "$work/$1.cfg"
}
# One constant grade of 5 %, four ways: over time or distance (a point, two points, km or m),
# as rise over run or in percent (5 x 0.01 is 0.05 exactly in doubles).
scenario time_ratio '{ time_s = [0.0]; grade = [0.05]; }'
scenario time_pct '{ time_s = [0.0]; grade_percent = [5.0]; }'
scenario dist_km '{ distance_km = [0.0]; grade_percent = [5.0]; }'
scenario dist_m '{ distance_m = [0.0, 50.0]; grade = [0.05, 0.05]; }'
for n in time_ratio time_pct dist_km dist_m; do
    expect 0 "scenario $n: 30 s simulated" "$cli" run "$work/$n.cfg" --out "$work/o" --quiet
done
for n in time_pct dist_km dist_m; do
    check "[ \"\$(tail -n +2 '$work/o/$n.csv' | md5sum)\" = \"\$(tail -n +2 '$work/o/time_ratio.csv' | md5sum)\" ]" \
        "the 5 % grade as $n is not the run of the grade as rise over run over time"
done
# The grade does work: the level road's run is faster.
scenario level '{ time_s = [0.0]; grade = [0.0]; }'
"$cli" run "$work/level.cfg" --out "$work/o" --quiet > /dev/null
col() { head -1 "$1" | tr ',' '\n' | grep -nx "$2" | cut -d: -f1; }
last() { awk -F, -v c="$(col "$1" "$2")" 'END { print $c }' "$1"; }
check "awk -v a='$(last "$work/o/level.csv" vehicle_speed_kmh)' -v b='$(last "$work/o/time_ratio.csv" vehicle_speed_kmh)' 'BEGIN { exit !(a > b + 5) }'" \
    "the 5 % grade did not slow the car"

# Over distance with a driver: a cycle without a grade on a route with a hill; the grade
# column is the route's grade at the distance driven (linear between its points).
printf 'time_s,speed_kmh\n0,0\n5,30\n60,60\n80,0\n90,0\n' > "$work/trace.csv"
scenario route '{ distance_m = [0.0, 200.0, 300.0, 600.0, 700.0]; grade_percent = [0.0, 0.0, 6.0, 6.0, -2.0]; }' \
    'cycle = "trace.csv";'
sed -i 's/duration_s = 30.0;//' "$work/route.cfg"
expect 0 'scenario route: 90 s simulated' "$cli" run "$work/route.cfg" --out "$work/o" --quiet
check "awk -F, -v d='$(col "$work/o/route.csv" distance_m)' -v g='$(col "$work/o/route.csv" grade)' '
    function at(x) { if (x <= 200) return 0; if (x <= 300) return 0.06 * (x - 200) / 100;
                     if (x <= 600) return 0.06; if (x <= 700) return 0.06 - 0.08 * (x - 600) / 100; return -0.02 }
    NR > 1 { e = \$g - at(\$d); if (e < 0) e = -e; if (e > m) m = e; if (\$d > 650) far = 1 }
    END { exit !(far && m < 1e-12) }' '$work/o/route.csv'" \
    "the grade column is not the route's grade at the distance driven (or the car did not reach 650 m)"
check "awk -F, -v c='$(col "$work/o/route.csv" potential_energy_J)' 'NR > 1 { p = \$c } END { exit !(p > 10000) }' '$work/o/route.csv'" \
    "no work against gravity on the route's hill"
# A cycle file with a grade and a route: one source of the grade.
printf 'time_s,speed_kmh,grade_percent\n0,0,0\n5,30,1\n10,0,1\n' > "$work/graded.csv"
scenario both '{ distance_m = [0.0]; grade = [0.0]; }' 'cycle = "graded.csv";'
sed -i 's/duration_s = 30.0;//' "$work/both.cfg"
expect 1 'both.cfg:6: driveline.grade: the cycle file of driveline.cycle gives the grade already' \
    "$cli" check "$work/both.cfg"

# bad_grade GROUP STATUS PATTERN: check's message and status, and run writes nothing.
bad_grade() {
    scenario bad "$1"
    expect "$2" "$3" "$cli" check "$work/bad.cfg"
    rm -rf "$work/bad_out"
    expect "$2" "$3" "$cli" run "$work/bad.cfg" --out "$work/bad_out" --quiet
    check "[ ! -e '$work/bad_out/bad.csv' ]" "a bad grade left output"
}
bad_grade '{ distance_m = [0.0, 100.0]; grade_percent = [0.0, 40.0]; }' 1 \
    'bad.cfg:6: driveline.grade.grade_percent\[1\] = 40: out of range; allowed \[-30, 30\] %'
bad_grade '{ distance_m = [0.0, 100.0]; grade_deg = [0.0, 17.0]; }' 1 \
    'driveline.grade.grade_deg\[1\] = 17: out of range; allowed \[-16.69, 16.69\] deg'
bad_grade '{ distance_m = [0.0, 100.0]; time_s = [0.0, 1.0]; grade = [0.0, 0.1]; }' 1 \
    'driveline.grade.distance_m: give one of time_s and distance_m, not both'
bad_grade '{ distance_m = [0.0, 100.0]; }' 1 \
    "missing required key 'driveline.grade.grade or grade_percent or grade_deg'"
bad_grade '{ distance_m = [100.0, 0.0]; grade = [0.0, 0.1]; }' 1 \
    'driveline.grade.distance_m\[1\] = 0: distances of a grade over distance must be >= 0 and increase'
bad_grade '{ distance_m = [0.0, 100.0, 100.0]; grade = [0.0, 0.1, 0.2]; }' 1 \
    'driveline.grade.distance_m\[2\] = 100: distances of a grade over distance must be >= 0 and increase \(no steps\)'
bad_grade '{ distance_mi = [0.0, 1.0]; grade = [0.0, 0.1]; }' 1 \
    "unknown key 'driveline.grade.distance_mi'; did you mean 'distance_m'"
bad_grade '{ time_s = [0.0, 1.0]; grade = [0.0, nan]; }' 1 'bad.cfg'
bad_grade '0.05' 1 'driveline.grade = 0.05: expected a group'
bad_grade '{ distance_m = [0.0, 1.0]; grade = [0.0]; }' 1 'has 1 elements but .* has 2'

finish
