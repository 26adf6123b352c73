#!/bin/sh
# Installs the build into a temporary prefix and builds the embedding example against it, once
# through the CMake package and once through pkg-config; both programs must run a scenario.
# The installed command-line tool is bin/atdrive, which links neither PLplot, matio nor GSL,
# and libexec/atdrive/atdrive-full, to which atdrive hands paper, plot, fit and --format mat: both
# must work from the prefix, and from the prefix moved elsewhere. The installed `atdrive
# paper` must find the installed scenarios.
# usage: sh install.sh ATDRIVE SOURCE_DIR WORK_DIR
set -eu
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"
build=$(dirname "$cli")
# step CMD...: runs CMD with its output in $work/log, shown when it fails.
step() {
    if "$@" > "$work/log" 2>&1; then
        ok
    else
        bad "$*"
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
# The library needs neither PLplot nor matio: the result writers belong to the tool.
so=$(find "$work/prefix" -name 'libatdrive.so.*' | head -n 1)
check "[ -n '$so' ] && ! readelf -d '$so' | grep -E -q 'NEEDED.*(plplot|matio|hdf5)'" \
    "libatdrive.so links no PLplot, matio or HDF5"

bin="$work/prefix/bin/atdrive"
full=$(find "$work/prefix" -path '*/libexec/atdrive/atdrive-full' | head -n 1)
check "[ -x '$bin' ] && [ -n '$full' ] && [ -x '$full' ]" \
    "bin/atdrive and libexec/atdrive/atdrive-full installed"
check "! readelf -d '$bin' | grep -E -q 'NEEDED.*(plplot|matio|hdf5|gsl)'" \
    "bin/atdrive links no PLplot, matio, HDF5 or GSL"
check "readelf -d '$full' | grep -q 'NEEDED.*plplot' && readelf -d '$full' | grep -q 'NEEDED.*matio'" \
    "atdrive-full links PLplot and matio"
step "$bin" --version
step "$bin" run "$src/scenarios/fig04_rig_lockup.cfg" --out "$work/csv" --quiet
check "[ -s '$work/csv/fig04_rig_lockup.csv' ]" "installed run wrote no CSV"
step "$bin" run "$src/scenarios/fig04_rig_lockup.cfg" --out "$work/mat" --format mat --quiet
check "head -c 19 '$work/mat/fig04_rig_lockup.mat' | grep -q 'MATLAB 5.0 MAT-file'" \
    "installed run --format mat wrote no MAT file"
step "$bin" paper --out "$work/paper"
check "[ -s '$work/paper/report.html' ] && [ -s '$work/paper/fig12_engine_speed_braking.png' ]" \
    "installed paper wrote no report or figure"
# fit needs GSL: atdrive hands it over too.
"$bin" fit --help > "$work/log" 2>&1 && st=0 || st=$?
check "[ $st -eq 0 ] && grep -q 'usage: atdrive fit' '$work/log'" \
    "installed fit --help exited $st: $(cat "$work/log")"
# Exit statuses come through the hand-over unchanged: 2 for bad usage, 1 for a bad file.
"$bin" run "$src/scenarios/fig04_rig_lockup.cfg" --format mat --bogus > /dev/null 2>&1 && st=0 || st=$?
check "[ $st -eq 2 ]" "run --format mat with a bad option exited $st, expected 2"
"$bin" plot "$work/missing.csv" --x a --y b > /dev/null 2>&1 && st=0 || st=$?
check "[ $st -eq 1 ]" "plot of a missing file exited $st, expected 1"
# Without atdrive-full the commands that need it fail with the paths it was looked for at.
mkdir -p "$work/lonely/bin"
cp "$bin" "$work/lonely/bin/atdrive"
"$work/lonely/bin/atdrive" paper --out "$work/lonely/out" > "$work/log" 2>&1 && st=0 || st=$?
check "[ $st -eq 1 ] && grep -qF \"'$work/lonely/bin/atdrive-full'\" '$work/log' \
    && grep -qE \"'$work/lonely/bin/[^']*/atdrive/atdrive-full'\" '$work/log' \
    && [ ! -e '$work/lonely/out' ]" "a missing atdrive-full: status $st, $(cat "$work/log")"
step "$work/lonely/bin/atdrive" run "$src/scenarios/fig04_rig_lockup.cfg" --out "$work/lonely/csv" --quiet

step cmake -S "$src/examples/embed" -B "$work/embed" -DCMAKE_PREFIX_PATH="$work/prefix" \
    -DCMAKE_C_FLAGS="$san" -DCMAKE_EXE_LINKER_FLAGS="$san"
step cmake --build "$work/embed"
step "$work/embed/embed" "$src/scenarios/fig04_rig_lockup.cfg"
check "grep -q '^speed_ratio = 1\$' '$work/log'" "locked SR"
pcdir=$(find "$work/prefix" -name atdrive.pc -exec dirname {} \;)
step sh -c "cc -std=c11 $san \$(PKG_CONFIG_PATH='$pcdir' pkg-config --cflags atdrive) '$src/examples/embed/embed.c' -o '$work/embed_pc' \$(PKG_CONFIG_PATH='$pcdir' pkg-config --libs --static atdrive) -Wl,-rpath,'$work/prefix/lib'"
step "$work/embed_pc" "$src/scenarios/fig11_engine_braking.cfg"
# The installed tool reads the scenarios installed beside it, not those of the source tree it
# was built from (which it would find too): run from a folder without ./scenarios, it names
# the folder it reads, and that must be the installed one.
installed=$(cd "$work/prefix/share/atdrive/scenarios" && pwd -P)
rm -rf "$work/paper"
step sh -c "cd '$work' && '$work/prefix/bin/atdrive' paper --out '$work/paper'"
check "grep -q '^atdrive paper: scenarios from $installed, results into ' '$work/log'" \
    "installed atdrive paper does not read $installed: $(head -n 1 "$work/log")"
check "[ -f '$work/paper/report.html' ] && [ -f '$work/paper/converter_characteristic.csv' ]" \
    "installed atdrive paper wrote no report"
# The installed atdrive cycle reads the installed cycles (from bin/, without atdrive-full).
step sh -c "cd '$work' && '$work/prefix/bin/atdrive' cycle hwfet --out '$work/cycle' --quiet"
cycles=$(cd "$work/prefix/share/atdrive/cycles" && pwd -P)
check "grep -q '^  read $cycles/hwfet.csv; wrote ' '$work/log'" \
    "installed atdrive cycle does not read the installed cycles: $(head -n 1 "$work/log")"
# The Python binding, when the build has it (and is not instrumented: the interpreter would
# need the sanitizer runtime preloaded): the installed package imports, runs a scenario and
# finds the installed scenarios and cycles.
python=$(sed -n 's/^Python3_EXECUTABLE:[A-Z]*=//p' "$build/CMakeCache.txt" 2>/dev/null)
if grep -q '^ATD_PYTHON:BOOL=ON$' "$build/CMakeCache.txt" 2>/dev/null && [ -z "$san" ] &&
    [ -n "$python" ]; then
    pkg=$(find "$work/prefix" -path '*/dist-packages/atdrive/__init__.py' | head -n 1)
    check "[ -n '$pkg' ]" "the Python package atdrive is installed under lib/python3.X/dist-packages"
    if [ -n "$pkg" ]; then
        step env -u ATD_SOURCE_DIR PYTHONPATH="$(dirname "$(dirname "$pkg")")" "$python" -c "
import os, atdrive
d = atdrive.scenarios_dir()
assert d is not None and d.startswith('$work/prefix'), d
assert atdrive.cycles_dir().startswith('$work/prefix')
r = atdrive.load(os.path.join(d, 'fig04_rig_lockup.cfg')).run()
assert len(r.rows) == 5013, len(r.rows)
"
    fi
fi
# atdrive finds atdrive-full relative to itself: a moved prefix works as well.
mv "$work/prefix" "$work/moved"
step "$work/moved/bin/atdrive" run "$src/scenarios/fig04_rig_lockup.cfg" --out "$work/moved_mat" \
    --format mat --quiet
check "[ -s '$work/moved_mat/fig04_rig_lockup.mat' ]" "moved prefix: run --format mat wrote nothing"
finish
