#!/bin/sh
# Static analysis of src/, tools/ and python/src/: clang-tidy with the checks of .clang-tidy (warnings are
# errors) on the compile commands of the test build, and cppcheck (options and reasons
# below). Exits non-zero on any finding.
# Build directory for compile_commands.json: build-test (override with ATD_TEST_BUILD_DIR).
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
dir=${ATD_TEST_BUILD_DIR:-build-test}
cmake -S . -B "$dir" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON > /dev/null
files=$(ls src/*/*.c tools/*.c)
# The Python binding's extension, when the build has it (it is in the compile commands then).
if grep -q '^ATD_PYTHON:BOOL=ON$' "$dir/CMakeCache.txt" 2>/dev/null; then
    files="$files
$(ls python/src/*.c)"
fi

echo "clang-tidy: $(echo "$files" | wc -l) files"
# shellcheck disable=SC2086
run-clang-tidy -quiet -p "$dir" -j "$(nproc)" $files > "$dir/clang-tidy.log" 2>&1 || {
    sed 's/\x1b\[[0-9;]*m//g' "$dir/clang-tidy.log" | grep -E '(warning|error):' | sort -u >&2
    echo "clang-tidy: findings above (full log: $dir/clang-tidy.log)" >&2
    exit 1
}
echo "clang-tidy: clean"

echo "cppcheck $(cppcheck --version | sed 's/Cppcheck //')"
# Everything but two style checks of taste (variableScope: declarations at the top of a
# block; constVariable: const on every local array not written). The defines are those the
# build gives; cppcheck needs no system headers. Single findings are suppressed in the code,
# each with its reason (--inline-suppr).
cppcheck --std=c11 --enable=warning,style,performance,portability --inline-suppr --quiet \
    -j "$(nproc)" --error-exitcode=1 --suppress=missingIncludeSystem \
    --suppress=variableScope --suppress=constVariable \
    -I include -I src -I tools -DATD_BUILDING_LIBRARY '-DATD_SCENARIO_DIR="scenarios"' \
    --template='{file}:{line}:{column}: {severity}: {message} [{id}]' src tools
# The binding: without the CPython headers, cppcheck is told the shape of the two macros
# that open and close a block and of the object header.
cppcheck --std=c11 --enable=warning,style,performance,portability --inline-suppr --quiet \
    -j "$(nproc)" --error-exitcode=1 --suppress=missingIncludeSystem \
    --suppress=variableScope --suppress=constVariable -I include -I tools \
    '-DPy_BEGIN_ALLOW_THREADS={' '-DPy_END_ALLOW_THREADS=}' '-DPyObject_HEAD=PyObject ob_base;' \
    --template='{file}:{line}:{column}: {severity}: {message} [{id}]' python/src
echo "cppcheck: clean"
