#!/bin/sh
# Runs every scenario shipped (scenarios/*.cfg) and every test scenario (tests/scenarios/*.cfg)
# through the CLI: each must succeed, write its CSV and report an energy residual. In the
# sanitizer build this puts every scenario under AddressSanitizer and UBSan.
# usage: sh scenarios.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"
for f in "$src"/scenarios/*.cfg "$src"/tests/scenarios/*.cfg; do
    name=$(basename "$f" .cfg)
    if out=$("$cli" run "$f" --out "$work" --quiet 2>&1) && [ -s "$work/$name.csv" ] &&
        printf '%s' "$out" | grep -q 'energy residual'; then
        ok
    else
        bad "$name: $out"
    fi
done
finish
