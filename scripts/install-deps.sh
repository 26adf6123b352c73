#!/bin/sh
# Installs the Debian 12 packages atdrive needs to build, test and draw its figures.
# Run as root (or through sudo). Idempotent: apt-get skips what is already installed.
set -eu

# The figures are drawn by PLplot's cairo driver in DejaVu Sans (their layout assumes its
# metrics); the test suite, built by default, decodes the PNGs it checks with libpng;
# atdrive fit uses GSL's nonlinear least squares (libgsl-dev), atdrive sweep its Sobol
# sequence and random numbers; atdrive sweep runs over MPI ranks with Open MPI
# (libopenmpi-dev; openmpi-bin for mpirun, which the sweep test uses). The Python binding
# (python/, built by default when they are there) needs the interpreter's headers and NumPy;
# its tests (pytest, run by ctest) pandas for the frames, and python3-venv makes the
# environment that `pip install --no-build-isolation .` installs into (docs/python.md).
# atdrive fmu writes the FMU archive with libzip (libzip-dev), and its test reads it back.
packages="build-essential cmake pkg-config libsundials-dev libconfig-dev libplplot-dev
plplot-driver-cairo libmatio-dev fonts-dejavu-core libpng-dev libgsl-dev libopenmpi-dev
openmpi-bin python3-dev python3-numpy python3-pandas python3-pytest python3-setuptools
python3-venv libzip-dev"

# Optional groups: "test" adds what the test suite's checks use beyond the build: headless
# Chromium renders report.html (the test fails in CI without it); valgrind runs the paper
# scenarios under memcheck; clang with its runtimes (libFuzzer, sanitizers) builds the
# fuzzers of scripts/fuzz.sh; clang-tidy and cppcheck are scripts/static-analysis.sh; libxml2,
# minizip and zlib build fmusim, the independent FMU importer of tests/regression/fmu.sh,
# which lists the archives with unzip; matplotlib draws the Python example's figure (its test
# checks the PNG when matplotlib is there).
for group in "$@"; do
    case "$group" in
        test) packages="$packages chromium valgrind clang libclang-rt-14-dev clang-tidy cppcheck
                  python3-matplotlib libxml2-dev libminizip-dev zlib1g-dev unzip" ;;
        *) echo "install-deps.sh: unknown group '$group' (known: test)" >&2; exit 2 ;;
    esac
done

if [ "$(id -u)" -ne 0 ]; then
    SUDO=sudo
else
    SUDO=
fi

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $packages
