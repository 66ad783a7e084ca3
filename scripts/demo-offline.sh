#!/usr/bin/env bash
# The offline job on a built-in default: builds goniobias, writes a synthetic recorded station (known
# biases, 10 arcsec noise, a channel with unusable rows and one whose S_beta is unobservable),
# estimates every channel offline and prints the result beside the truth.
# Usage: scripts/demo-offline.sh
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,5p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
"$root/scripts/build.sh" >/dev/null
exe="$build_dir/service/goniobias"
out="$build_dir/demo"
mkdir -p "$out"
"$exe" example --channels 8 --samples 300 --seed 1 -o "$out/station.csv" --truth-out "$out/truth.json"
echo
echo "Offline estimate of $out/station.csv (error/sigma uses the simulated truth):"
"$exe" estimate --input "$out/station.csv" --truth "$out/truth.json" --table
"$exe" estimate --input "$out/station.csv" --truth "$out/truth.json" > "$out/estimate.json"
echo
echo "Full JSON report: $out/estimate.json"
