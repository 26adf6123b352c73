#!/bin/sh
# Runs every paper scenario (scenarios/fig*.cfg) once under valgrind memcheck: no invalid
# access, no use of uninitialised values, no definitely or indirectly lost block, and the run
# itself must succeed. Registered only in builds without sanitizers (valgrind cannot run
# AddressSanitizer binaries).
# usage: sh memcheck.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=testlib.sh
. "$(dirname "$0")/testlib.sh"
if ! command -v valgrind > /dev/null 2>&1; then
    echo "FAIL: valgrind is not installed (sh scripts/install-deps.sh test installs it)" >&2
    exit 1
fi
for f in "$src"/scenarios/fig*.cfg; do
    name=$(basename "$f" .cfg)
    log="$work/$name.log"
    valgrind --tool=memcheck --error-exitcode=99 --leak-check=full \
        --errors-for-leak-kinds=definite,indirect --show-leak-kinds=definite,indirect \
        --log-file="$log" "$cli" run "$f" --out "$work/out" --quiet > /dev/null 2>&1
    status=$?
    if [ "$status" -eq 0 ] && grep -q 'ERROR SUMMARY: 0 errors' "$log" && [ -s "$work/out/$name.csv" ]; then
        ok
        echo "ok: $name: $(grep 'ERROR SUMMARY' "$log" | sed 's/^==[0-9]*== //')"
    else
        bad "$name: exit status $status under valgrind"
        cat "$log" >&2
    fi
done
finish
