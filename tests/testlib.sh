# Shared by the shell tests (tests/regression/*.sh, tests/memcheck.sh); sourced, not run.
# Each test is called as: sh TEST.sh ATDRIVE SOURCE_DIR WORK_DIR. Sourcing this sets cli, src
# and work, empties the work directory and provides the counters and checks below; the test
# ends with `finish`.
# shellcheck disable=SC2034 # cli, src and passed are read by the tests that source this
cli=$1
src=$2
work=$3
rm -rf "$work"
mkdir -p "$work"
passed=0
failed=0

ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*" >&2; }
# check CONDITION MESSAGE: CONDITION is evaluated by the shell.
check() { if eval "$1"; then ok; else bad "$2"; fi; }

# expect STATUS PATTERN CMD...: runs CMD, checks its exit status and that stderr+stdout match
# the extended regular expression PATTERN.
expect() {
    want=$1
    pattern=$2
    shift 2
    out=$("$@" 2>&1)
    got=$?
    if [ "$got" -ne "$want" ]; then
        bad "'$*' exited $got, expected $want: $out"
    elif ! printf '%s' "$out" | grep -Eq -- "$pattern"; then
        bad "'$*' output does not match '$pattern': $out"
    else
        ok
    fi
}

# The summary line; succeeds only when something passed and nothing failed.
finish() {
    echo "$passed passed, $failed failed"
    [ "$failed" -eq 0 ] && [ "$passed" -gt 0 ]
}
