#!/bin/sh
# Runs the whole test suite: a warnings-as-errors build and every CTest test.
# Build directory: build-test (override with ATD_TEST_BUILD_DIR).
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
dir=${ATD_TEST_BUILD_DIR:-build-test}
cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DATD_WERROR=ON
cmake --build "$dir" -j"$(nproc)"
ctest --test-dir "$dir" --output-on-failure -j"$(nproc)"
