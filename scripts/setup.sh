#!/bin/sh
# One command for a new machine: installs the Debian packages, builds atdrive and runs the
# main job, reproducing every experiment of the reference paper into ./paper/.
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
sh scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
mkdir -p paper
for f in scenarios/fig*.cfg; do
    ./build/atdrive run "$f" --out paper --quiet
done
echo "results in $here/paper/"
