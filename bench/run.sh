#!/usr/bin/env bash
# One command for every benchmark table: builds goniobias in Release (build-bench/), then runs
# bench/run_bench.py. Usage: bench/run.sh [--quick] [--only LIST] [--out DIR]
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,3p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
export BUILD_DIR=${BUILD_DIR:-$root/build-bench}
BUILD_TYPE=Release "$root/scripts/build.sh" -DGONIOBIAS_BUILD_TESTS=OFF -DGONIOBIAS_BUILD_BENCH=ON
exec python3 "$root/bench/run_bench.py" --build-dir "$BUILD_DIR" "$@"
