#!/usr/bin/env bash
# Runs every test: installs what is needed, builds, and runs ctest (unit tests, the CLI contract
# tests, and the DDS integration tests on loopback). This is the README's test command and what
# CI runs (.ci/run).
# Usage: scripts/test.sh [ctest args...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
cd "$build_dir"
ctest --output-on-failure --timeout 900 "$@"
