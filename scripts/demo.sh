#!/usr/bin/env bash
# The main job on a built-in default: installs what is needed, builds goniobias, then runs the live
# system (scripts/demo-live.sh): the service, a simulated station of 200 channels and the monitor
# on an isolated DDS domain over loopback UDP; shows the estimates converging to the simulated
# truth, ends by itself after ~20 s (or on Ctrl-C) and leaves no process behind.
# Usage: scripts/demo.sh [demo-live.sh options: --channels K --rate-hz R --duration-s T --batch B]
# The offline estimator on a recorded file: scripts/demo-offline.sh
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
"$root/scripts/build.sh" >/dev/null
GONIOBIAS_EXE="$build_dir/service/goniobias" exec "$root/scripts/demo-live.sh" "$@"
