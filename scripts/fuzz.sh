#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang, ASan and UBSan in build-fuzz/ and runs each over
# its seed corpus (fuzz/corpus/<name>/; the TDM target's seeds are the TDM reader's test files,
# tests/data/tdm/; read-only: new inputs go to a scratch folder). Prints each
# target's execution count; exits non-zero on the first finding, leaving the crashing input in
# build-fuzz/findings/.
# Default (what scripts/test.sh runs): a fixed number of executions per target with seed 1 and
# address randomisation off, so a result is the same on every run of the same commit (about 30 s
# each here). --seconds N runs each target for N s instead; with FUZZ_SEED=0 that is a hunt.
# Usage: scripts/fuzz.sh [--seconds N] [target...]   env: FUZZ_BUILD_DIR, FUZZ_SEED (default 1)
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=
if [[ "${1:-}" == "--seconds" ]]; then seconds=$2; shift 2; fi
# Executions per target in the default run: each about 30 s on 2 cores here (measured rates:
# csv ~900/s, tdm ~16,000/s, config ~15,000/s, ingest ~250/s, checkpoint ~150,000/s).
declare -A runs=([fuzz_csv]=25000 [fuzz_tdm]=400000 [fuzz_config]=400000 [fuzz_ingest]=7000
  [fuzz_checkpoint]=3000000)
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
# Comparisons libFuzzer traces include addresses: with ASLR on, the same seed mutates differently
# from run to run (measured: 15,028 vs 14,872 features after the same 8,000 executions).
norandom=()
if setarch "$(uname -m)" -R true 2>/dev/null; then
  norandom=(setarch "$(uname -m)" -R)
else
  echo "fuzz: setarch -R is not permitted here: address randomisation stays on, so a run need not repeat" >&2
fi
for t in "${targets[@]}"; do
  corpus_name=${t#fuzz_}
  seeds=$root/fuzz/corpus/$corpus_name
  [[ $corpus_name == tdm ]] && seeds=$root/tests/data/tdm  # one copy of the TDM fixtures
  scratch=$(mktemp -d)
  if [[ -n "$seconds" ]]; then
    budget=(-max_total_time="$seconds"); what="${seconds} s"
  else
    budget=(-runs="${runs[$t]:-100000}"); what="${runs[$t]:-100000} executions"
  fi
  echo "fuzz: $t for $what (seeds: ${seeds#"$root"/})"
  # -reload=0: the scratch corpus is not re-read on a timer (that would make the run time-dependent).
  if ! "${norandom[@]}" "$build_dir/fuzz/$t" -seed="${FUZZ_SEED:-1}" "${budget[@]}" -reload=0 \
      -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$build_dir/findings/$t-" \
      "$scratch" "$seeds" >"$build_dir/findings/$t.log" 2>&1; then
    tail -40 "$build_dir/findings/$t.log"
    echo "fuzz: $t FOUND A PROBLEM (input in $build_dir/findings/)" >&2
    rm -rf "$scratch"
    exit 1
  fi
  runs_done=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$build_dir/findings/$t.log" | grep -Eo '[0-9]+$' || echo "?")
  features=$(grep -Eo 'DONE +cov: [0-9]+ ft: [0-9]+' "$build_dir/findings/$t.log" | tail -1 | sed 's/DONE *//' || true)
  echo "fuzz: $t clean, $runs_done executions${features:+ ($features)}"
  rm -rf "$scratch"
done
