#!/usr/bin/env bash
# Configures and builds goniobias into BUILD_DIR (default: build/). Installs the Debian packages it
# needs first (scripts/install-deps.sh, idempotent). Extra arguments go to the CMake configure step.
# Usage: scripts/build.sh [cmake args...]      env: BUILD_DIR, BUILD_TYPE (default RelWithDebInfo)
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,4p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
"$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-RelWithDebInfo}" "$@" >/dev/null
cmake --build "$build_dir" -j"$(nproc)"
