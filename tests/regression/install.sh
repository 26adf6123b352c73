#!/bin/sh
# Installs the build into a temporary prefix and builds the embedding example against it, once
# through the CMake package and once through pkg-config; both programs must run a scenario.
# usage: sh install.sh ATDRIVE SOURCE_DIR WORK_DIR
set -eu
cli=$1
src=$2
work=$3
build=$(dirname "$cli")
rm -rf "$work"
mkdir -p "$work"
passed=0
failed=0
step() {
    if "$@" > "$work/log" 2>&1; then
        passed=$((passed + 1))
    else
        failed=$((failed + 1))
        echo "FAIL: $*" >&2
        cat "$work/log" >&2
    fi
}
# A sanitizer build installs an instrumented library: its consumers need the runtime too.
san=""
if grep -q '^ATD_SANITIZE:BOOL=ON$' "$build/CMakeCache.txt" 2>/dev/null; then
    san="-fsanitize=address,undefined"
fi
step cmake --install "$build" --prefix "$work/prefix"
step test -f "$work/prefix/include/atdrive/atdrive.h"
step cmake -S "$src/examples/embed" -B "$work/embed" -DCMAKE_PREFIX_PATH="$work/prefix" \
    -DCMAKE_C_FLAGS="$san" -DCMAKE_EXE_LINKER_FLAGS="$san"
step cmake --build "$work/embed"
step "$work/embed/embed" "$src/scenarios/fig04_rig_lockup.cfg"
grep -q '^speed_ratio = 1$' "$work/log" && passed=$((passed + 1)) || { failed=$((failed + 1)); echo "FAIL: locked SR" >&2; }
pcdir=$(find "$work/prefix" -name atdrive.pc -exec dirname {} \;)
step sh -c "cc -std=c11 $san \$(PKG_CONFIG_PATH='$pcdir' pkg-config --cflags atdrive) '$src/examples/embed/embed.c' -o '$work/embed_pc' \$(PKG_CONFIG_PATH='$pcdir' pkg-config --libs --static atdrive) -Wl,-rpath,'$work/prefix/lib'"
step "$work/embed_pc" "$src/scenarios/fig11_engine_braking.cfg"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
