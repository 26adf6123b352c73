#!/bin/sh
# Builds the libFuzzer harnesses of fuzz/ with clang, AddressSanitizer and UBSan
# (build-fuzz), replays the inputs of earlier findings (tests/fuzz/<harness>/), then fuzzes
# each harness for SECONDS (default 60) from a seed corpus of the shipped files. Any crash,
# leak, timeout or sanitizer report fails the script and leaves the input in
# build-fuzz/artifacts/ (add it to tests/fuzz/<harness>/ once fixed).
# usage: sh scripts/fuzz.sh [SECONDS]
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
seconds=${1:-60}
dir=build-fuzz
CC=clang cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DATD_SANITIZE=ON \
    -DATD_FUZZ=ON -DBUILD_TESTING=OFF > /dev/null
cmake --build "$dir" -j"$(nproc)" --target fuzz_scenario fuzz_params fuzz_cycle fuzz_cli fuzz_fmi

# libconfig's own leaks (tests/lsan.supp) are not findings.
LSAN_OPTIONS="suppressions=$here/tests/lsan.supp:print_suppressions=0"
UBSAN_OPTIONS=print_stacktrace=1
export LSAN_OPTIONS UBSAN_OPTIONS
mkdir -p "$dir/artifacts"

# Seeds: the shipped scenario and parameter files; for the argument parsers, the command lines
# of the documentation (a command byte, then NUL-separated arguments).
rm -rf "$dir/seeds"
mkdir -p "$dir/seeds/fuzz_scenario" "$dir/seeds/fuzz_params" "$dir/seeds/fuzz_cycle" "$dir/seeds/fuzz_cli" \
    "$dir/seeds/fuzz_fmi"
cp scenarios/*.cfg tests/scenarios/*.cfg "$dir/seeds/fuzz_scenario/"
cp params/*.cfg "$dir/seeds/fuzz_params/"
cp cycles/*.csv cycles/*.txt data/converters/*.csv "$dir/seeds/fuzz_cycle/"
s="$dir/seeds/fuzz_cli"
printf '\000scenarios/fig04_rig_lockup.cfg\000--out\000out\000--quiet' > "$s/run"
printf '\000--format\000mat\000a.cfg\000--out\000o' > "$s/run_mat"
printf '\000--help' > "$s/run_help"
printf '\000--fixed-step\0000.001\000a.cfg' > "$s/run_fixed"
printf '\001--pump-speed-rpm\0002000\000--sr-min\0000\000--sr-max\0002\000--sr-step\0000.01' > "$s/map"
printf '\001--params\000p.cfg\000--out\000m.csv\000--sr-step\0001e-6' > "$s/map_out"
printf '\002params/engine_2l.cfg' > "$s/check"

# FMI call sequences (fuzz/fuzz_fmi.c): instantiate, initialize, step, get; the model-exchange
# round of an importer; forbidden orders; FMU states.
f="$dir/seeds/fuzz_fmi"
printf '\002\000\000\000\000\000\000\001\000\000\000\000\000\002\000\000\000\000\000\016\000\000\000\003\000\003\002\000\002\000\000' > "$f/cs2"
printf '\003\000\000\000\000\000\000\001\000\000\000\000\000\002\000\000\000\000\000\016\000\000\000\003\000' > "$f/cs3"
printf '\000\000\000\000\000\000\000\001\000\000\000\000\000\002\000\000\000\000\000\013\000\000\001\000\000\014\000\000\000\000\000\005\000\000\000\003\000\010\000\000\000\000\010\015\000\000\001\000\000' > "$f/me2"
printf '\001\000\000\000\000\000\000\016\000\000\000\000\000\020\000\000\000\000\000\021' > "$f/order3"
# FMU state calls (op 19: get, set, free, a serialized round trip) among steps
printf '\002\000\000\000\000\000\000\001\000\000\000\000\000\002\000\000\000\000\000\016\000\000\000\003\000\023\000\000\000\000\000\016\000\000\000\003\000\023\000\000\001\000\000\023\000\000\003\000\000\023\000\001\003\000\000' > "$f/state2"

# A dictionary of every key the file formats document, and libconfig's syntax.
dict="$dir/seeds/keys.dict"
grep -oh '`[a-z_][a-z_0-9]*`' docs/file-formats.md | tr -d '`' | sort -u | sed 's/.*/"&"/' > "$dict"
printf '%s\n' '"@include"' '" = "' '";"' '"{"' '"}"' '"["' '"]"' '"("' '")"' '"1e999"' \
    '"99999999999"' '"0x7fffffffL"' '"true"' '"false"' '"\""' >> "$dict"

# fuzz_one HARNESS: the recorded inputs, then SECONDS of fuzzing; the result line (or the
# failure, with the log's tail) into $dir/HARNESS.result, the status into $dir/HARNESS.status.
fuzz_one() {
    h=$1
    bin="$dir/fuzz/$h"
    if [ -d "tests/fuzz/$h" ] && [ -n "$(ls "tests/fuzz/$h")" ]; then
        if ! "$bin" -close_fd_mask=3 "tests/fuzz/$h"/* > "$dir/$h-regressions.log" 2>&1; then
            { cat "$dir/$h-regressions.log"
              echo "fuzz: $h fails on a recorded input of tests/fuzz/$h"; } > "$dir/$h.result"
            echo 1 > "$dir/$h.status"
            return
        fi
    fi
    corpus="$dir/corpus/$h"
    mkdir -p "$corpus"
    extra=""
    if [ "$h" != fuzz_cli ] && [ "$h" != fuzz_fmi ]; then
        extra="-dict=$dict"
    fi
    # shellcheck disable=SC2086
    if ! "$bin" "$corpus" "$dir/seeds/$h" -max_total_time="$seconds" -timeout=10 \
        -rss_limit_mb=2048 -close_fd_mask=3 -print_final_stats=1 \
        -artifact_prefix="$dir/artifacts/$h-" $extra > "$dir/$h.log" 2>&1; then
        { tail -n 60 "$dir/$h.log"
          echo "fuzz: $h found a problem; input in $dir/artifacts/"; } > "$dir/$h.result"
        echo 1 > "$dir/$h.status"
        return
    fi
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/$h.log")
    units=$(ls "$corpus" | wc -l)
    echo "fuzz: $h: $runs executions in $seconds s, corpus $units inputs, no finding" \
        > "$dir/$h.result"
    echo "$runs" > "$dir/$h.runs"
    echo 0 > "$dir/$h.status"
}

# The harnesses side by side, as many at a time as there are processors (each is one
# process); the results in the order of the list.
harnesses="fuzz_scenario fuzz_params fuzz_cycle fuzz_cli fuzz_fmi"
jobs=$(nproc)
running=0
for h in $harnesses; do
    rm -f "$dir/$h.status" "$dir/$h.result" "$dir/$h.runs"
    fuzz_one "$h" &
    running=$((running + 1))
    if [ "$running" -ge "$jobs" ]; then
        wait
        running=0
    fi
done
wait
total=0
failed=0
for h in $harnesses; do
    if [ "$(cat "$dir/$h.status" 2>/dev/null)" = 0 ]; then
        cat "$dir/$h.result"
        total=$((total + $(cat "$dir/$h.runs")))
    else
        cat "$dir/$h.result" >&2 2>/dev/null || echo "fuzz: $h did not finish" >&2
        failed=1
    fi
done
[ "$failed" -eq 0 ] || exit 1
echo "fuzz: $total executions in all"
