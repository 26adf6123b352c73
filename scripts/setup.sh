#!/bin/sh
# One command for a new machine: installs the Debian packages, builds atdrive and runs the
# main job, reproducing every experiment of the reference paper into ./paper/.
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
sh scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
./build/atdrive paper --out paper
echo "results in $here/paper/ (open paper/report.html)"
