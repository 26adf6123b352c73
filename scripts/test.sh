#!/bin/sh
# Runs the whole test suite twice:
#   1. a warnings-as-errors build (build-test) and every CTest test, among them valgrind
#      memcheck of the paper scenarios (memcheck_paper) and every scenario through the CLI
#      (cli_scenarios);
#   2. the same suite in an AddressSanitizer + UndefinedBehaviorSanitizer build
#      (build-test-asan, -fno-sanitize-recover=all), which so runs every test and every
#      scenario under the sanitizers.
# Build directories: build-test and build-test-asan (override the first with
# ATD_TEST_BUILD_DIR; the second is its name plus -asan). ATD_TEST_SANITIZE=0 skips step 2.
# It first installs the packages the build and the tests need (scripts/install-deps.sh test;
# apt-get skips what is there already), so it runs on a fresh machine by itself; set
# ATD_SKIP_DEPS=1 to skip that step. The CI (.ci/run) runs this, then scripts/fuzz.sh and
# scripts/static-analysis.sh.
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
if [ "${ATD_SKIP_DEPS:-0}" != 1 ]; then
    sh scripts/install-deps.sh test
fi
dir=${ATD_TEST_BUILD_DIR:-build-test}
jobs=$(nproc)
# The optimization of the setup's Release build (-O3), with debug information: some warnings
# (-Wmaybe-uninitialized) appear only at the inlining of -O3, and the user's build must be as
# clean as this one.
cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DATD_WERROR=ON \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O3 -g -DNDEBUG" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
cmake --build "$dir" -j"$jobs"
ctest --test-dir "$dir" --output-on-failure -j"$jobs"

if [ "${ATD_TEST_SANITIZE:-1}" != 0 ]; then
    cmake -S . -B "$dir-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DATD_WERROR=ON -DATD_SANITIZE=ON
    cmake --build "$dir-asan" -j"$jobs"
    ctest --test-dir "$dir-asan" --output-on-failure -j"$jobs"
fi
