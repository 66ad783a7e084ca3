#!/usr/bin/env bash
# Offline estimate at scale (docs/performance.md "Offline estimate at scale"): writes a
# station-like CSV of ~2.9 M rows (bench/station_csv.cc: 100 sensors x 2 channels, 12 passes of
# 3-5 min at 10 Hz per sensor over 30 days, rows in time order) and runs `goniobias estimate` on
# it under /usr/bin/time -v, printing rows/s and peak resident memory per executable given.
#
# Usage: bench/offline_estimate.sh [BUILD_DIR] [GONIOBIAS ...]
#   BUILD_DIR   the build holding bench/station_csv (default: build)
#   GONIOBIAS   executables to compare (default: BUILD_DIR/service/goniobias), e.g. a main build
#               first for the "before" figure.
# Environment: SENSORS (100), PASSES (12), SEED (1), EXTRA_ARGS (added to each estimate),
#              WORK (a scratch folder, default a new temp folder).
set -euo pipefail
build=${1:-build}
shift || true
exes=("$@")
[ ${#exes[@]} -eq 0 ] && exes=("$build/service/goniobias")
work=${WORK:-$(mktemp -d)}
csv="$work/station.csv"
if [ ! -s "$csv" ]; then
  "$build/bench/station_csv" "$csv" "${SENSORS:-100}" "${PASSES:-12}" "${SEED:-1}"
fi
rows=$(($(wc -l <"$csv") - 1))
echo "file: $csv, $rows rows, $(du -m "$csv" | cut -f1) MB"
for exe in "${exes[@]}"; do
  # shellcheck disable=SC2086
  /usr/bin/time -v "$exe" estimate --input "$csv" ${EXTRA_ARGS:-} >"$work/report.json" 2>"$work/time.txt"
  wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {print $2}' "$work/time.txt")
  secs=$(echo "$wall" | awk -F: '{s = 0; for (i = 1; i <= NF; i++) s = s * 60 + $i; print s}')
  rss_kb=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$work/time.txt")
  cpu=$(awk -F': ' '/Percent of CPU/ {print $2}' "$work/time.txt")
  awk -v exe="$exe" -v rows="$rows" -v s="$secs" -v kb="$rss_kb" -v cpu="$cpu" 'BEGIN {
    printf "%s: %.2f s, %.0f k rows/s, peak RSS %.0f MB (%.0f bytes/row), CPU %s\n",
           exe, s, rows / s / 1000, kb / 1024, kb * 1024 / rows, cpu }'
  python3 - "$work/report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
ok = sum(1 for s in r["sensors"] if s["status"] == "ok")
print(f"  channels {len(r['channels'])}, sensors ok {ok}/{len(r['sensors'])}")
PY
done
