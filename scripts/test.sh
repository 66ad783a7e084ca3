#!/usr/bin/env bash
# Runs every test: installs what is needed, builds, and runs ctest (unit tests, the CLI contract
# tests, the deploy lint tests, the DDS adapter and the live integration tests on loopback); then
# the worker pool under ThreadSanitizer (build-tsan/); the unit, pool, CLI and DDS adapter tests
# under AddressSanitizer + UBSan (build-asan/); clang-format and clang-tidy (scripts/lint.sh); each
# libFuzzer target for a fixed number of executions, the same on every run (scripts/fuzz.sh); and the container image built and run
# (scripts/container-test.sh, skipped only where no container engine can run). This is the
# README's test command and what CI runs (.ci/run). A line per phase says how long it took.
# Usage: scripts/test.sh [--quick] [ctest args for the main build...]
#   --quick: the inner loop: build, then the unit tests of core, pipeline, pool, cli and the docs
#            checks, without the Monte Carlo and live-process suites; no sanitizer, lint, fuzz
#            or container phase. The full run is what CI runs.
# env: BUILD_DIR; GONIOBIAS_SKIP_{TSAN,ASAN,LINT,FUZZ,CONTAINERS}=1;
#      GONIOBIAS_ASAN_LABELS (core|cli|pool|dds); GONIOBIAS_ASAN_EXCLUDE (ctest -E; "" = none)
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
t0=$SECONDS
phase() { echo "test: [$((SECONDS - t0)) s] $*"; }
skip() { [[ "${!1:-0}" == 1 ]]; }

# The statistical Monte Carlo checks and the long scans: the same code paths as the exact tests.
statistical='MonteCarlo|^Noise\.|PassBinning\.WholePass|PassBinning\.TheManoeuvreScan|FalseAlarmRate'
if [[ "${1:-}" == "--quick" ]]; then
  shift
  phase "quick: build and the unit tests ($build_dir)"
  "$root/scripts/build.sh" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG"
  (cd "$build_dir" && ctest --output-on-failure --timeout 300 -j"$(nproc)" -L 'core|pool|cli|docs' \
    -E "$statistical|PeakMemory" "$@")
  phase "quick: passed (the full run: scripts/test.sh)"
  exit 0
fi

phase "build and ctest ($build_dir)"
"$root/scripts/install-deps.sh" --dev  # clang tools, Cyclone DDS for the interop test
# -g1 (line tables: failures and sanitizer-free backtraces keep file:line): the same -O2 code, a
# quarter less compile time on a heavy translation unit (dds/endpoints.cc: 13.8 s with -g, 10.5 s
# with -g1) and objects a quarter the size, so the links of the big test binaries shrink too.
"$root/scripts/build.sh" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG"
# -j: the unit suites run two at a time; the tests that spawn live processes or DDS participants
# are RUN_SERIAL (tests/CMakeLists.txt, SERIAL) and still run alone.
# A test that fails is run once more, alone, and the phase fails only if it fails again; the
# first failure stays in the log above and the retry is said on its own line, so a flaky test is
# seen, not hidden. The one flake it was added for (a reliable writer's deletion hanging in Fast
# DDS 2.9.1 while a killed reader was still matched) is fixed in dds/endpoints.cc DeleteWriter
# (docs/fastdds.md); the retry stays as a guard against load on a shared host.
if ! (cd "$build_dir" && ctest --output-on-failure --timeout 900 -j"$(nproc)" "$@"); then
  phase "ctest: retrying the failed tests once (the failures above are kept)"
  (cd "$build_dir" && ctest --rerun-failed --output-on-failure --timeout 900 "$@")
fi

sanitizer_build() {  # dir, sanitizer, targets...
  local dir=$1 sanitizer=$2
  shift 2
  # -O1 -g1 (line tables: reports keep file:line): about half the compile time of -O2 -g per
  # file under ASan (46 s against 25 s for the heaviest), the sanitizer builds being the long pole
  # of a cold CI run; -O1 is what the sanitizers' own documentation suggests.
  cmake -S "$root" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
    -DGONIOBIAS_SANITIZE="$sanitizer" -DGONIOBIAS_BUILD_SERVICE=ON -DGONIOBIAS_BUILD_BENCH=OFF >/dev/null
  cmake --build "$dir" -j"$(nproc)" --target "$@"
}
if ! skip GONIOBIAS_SKIP_TSAN; then
  phase "worker pool under ThreadSanitizer (build-tsan)"
  sanitizer_build "${TSAN_BUILD_DIR:-$root/build-tsan}" thread pool_tests
  ctest --test-dir "${TSAN_BUILD_DIR:-$root/build-tsan}" -L pool --output-on-failure --timeout 900
fi
if ! skip GONIOBIAS_SKIP_ASAN; then
  # The live integration tests (real processes, minutes) are left to the main build.
  # new_delete_type_mismatch=0: Debian's Fast DDS 2.9.1 deletes its StatisticsWriterImpl through a
  # base pointer of another size inside delete_contained_entities (a finding in the library, not
  # ours; docs/service.md, sanitizers). Every other ASan and UBSan check stays on.
  asan_labels=${GONIOBIAS_ASAN_LABELS:-core|cli|pool|dds}
  asan_targets=(core_tests cli_tests pool_tests goniobias)
  [[ $asan_labels == *dds* ]] && asan_targets+=(dds_tests app_tests)
  phase "tests labelled $asan_labels under ASan + UBSan (build-asan)"
  sanitizer_build "${ASAN_BUILD_DIR:-$root/build-asan}" address "${asan_targets[@]}"
  # The statistical Monte Carlo checks (13 tests, ~6.5 min under ASan, the same code paths as the
  # exact tests) run in the main build only; so do the 1,000-leg manoeuvre false-alarm count and
  # the peak-memory test (under ASan resident memory is the shadow and the quarantine's: +35 MB).
  asan_exclude=${GONIOBIAS_ASAN_EXCLUDE-$statistical|PeakMemory}
  ASAN_OPTIONS=new_delete_type_mismatch=0:detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir "${ASAN_BUILD_DIR:-$root/build-asan}" -L "$asan_labels" -j"$(nproc)" \
    ${asan_exclude:+-E "$asan_exclude"} --output-on-failure --timeout 900
fi
if ! skip GONIOBIAS_SKIP_LINT; then
  phase "clang-format and clang-tidy (scripts/lint.sh)"
  BUILD_DIR=$build_dir "$root/scripts/lint.sh"
fi
if ! skip GONIOBIAS_SKIP_FUZZ; then
  phase "fuzz targets, a fixed number of executions each (scripts/fuzz.sh)"
  "$root/scripts/fuzz.sh"
fi
if ! skip GONIOBIAS_SKIP_CONTAINERS; then
  # Image build and the live system in containers (podman); exit 77 = skipped, no engine runs here.
  phase "container image and the live system in containers (scripts/container-test.sh)"
  rc=0
  "$root/scripts/container-test.sh" || rc=$?
  if ((rc == 77)); then
    echo "test: container test SKIPPED (reason above)"
  elif ((rc != 0)); then
    exit "$rc"
  fi
fi
phase "all passed"
