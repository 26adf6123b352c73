#!/bin/sh
# Installs the Debian 12 packages atdrive needs to build, test and draw its figures.
# Run as root (or through sudo). Idempotent: apt-get skips what is already installed.
set -eu

packages="build-essential cmake pkg-config libsundials-dev libconfig-dev libplplot-dev
plplot-driver-cairo libmatio-dev"

# Optional groups: "test" adds what the test suite's checks use beyond the build.
for group in "$@"; do
    case "$group" in
        test) packages="$packages" ;;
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
