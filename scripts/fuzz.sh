#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang, ASan and UBSan in build-fuzz/ and runs each for
# a bounded time over its seed corpus (fuzz/corpus/<name>/, read-only: new inputs go to a scratch
# folder). Prints each target's execution count; exits non-zero on the first finding, leaving the
# crashing input in build-fuzz/findings/.
# Usage: scripts/fuzz.sh [--seconds N (default 60)] [target...]   env: FUZZ_BUILD_DIR
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=60
if [[ "${1:-}" == "--seconds" ]]; then seconds=$2; shift 2; fi
targets=("$@")
((${#targets[@]})) || targets=(fuzz_csv fuzz_tdm fuzz_config fuzz_ingest fuzz_checkpoint)
build_dir=${FUZZ_BUILD_DIR:-$root/build-fuzz}
"$root/scripts/install-deps.sh" >/dev/null
"$root/scripts/install-deps.sh" --dev >/dev/null
# -O1 -g1 as the sanitizer builds of scripts/test.sh: half the compile time, file:line kept.
CC=clang CXX=clang++ cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DGONIOBIAS_FUZZ=ON -DGONIOBIAS_BUILD_TESTS=OFF -DGONIOBIAS_BUILD_BENCH=OFF >/dev/null
cmake --build "$build_dir" -j"$(nproc)" --target "${targets[@]}"
mkdir -p "$build_dir/findings"
for t in "${targets[@]}"; do
  corpus_name=${t#fuzz_}
  scratch=$(mktemp -d)
  echo "fuzz: $t for ${seconds} s (seeds: fuzz/corpus/$corpus_name)"
  # A fixed seed: the same mutations on every run, so a CI result does not depend on chance (set
  # FUZZ_SEED=0 for a random one when hunting).
  if ! "$build_dir/fuzz/$t" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -timeout=10 \
      -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$build_dir/findings/$t-" \
      "$scratch" "$root/fuzz/corpus/$corpus_name" >"$build_dir/findings/$t.log" 2>&1; then
    tail -40 "$build_dir/findings/$t.log"
    echo "fuzz: $t FOUND A PROBLEM (input in $build_dir/findings/)" >&2
    rm -rf "$scratch"
    exit 1
  fi
  runs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$build_dir/findings/$t.log" | grep -Eo '[0-9]+$' || echo "?")
  echo "fuzz: $t clean, $runs executions"
  rm -rf "$scratch"
done
