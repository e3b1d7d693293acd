#!/usr/bin/env bash
# Installs the dependencies, builds fbrl (Release) and runs every test with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --workflow --preset release
