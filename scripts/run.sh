#!/usr/bin/env bash
# Installs the dependencies, builds fbrl (Release) and runs the main job: the quick reproduction
# of the paper's Figure 1. The figure is written to results/figure1/figure1.png.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release --target fbrl
./build/release/apps/fbrl reproduce --figure 1 --preset quick --out results/figure1 --resume "$@"
