#!/usr/bin/env bash
# Runs every test: installs what is needed, builds, and runs ctest (unit tests, the CLI contract
# tests, the deploy lint tests and the DDS integration tests on loopback), then the worker pool's
# stress tests under ThreadSanitizer in a build of their own (build-tsan/). This is the README's
# test command and what CI runs (.ci/run).
# Usage: scripts/test.sh [ctest args...]        env: BUILD_DIR, GONIOBIAS_SKIP_TSAN=1
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
(cd "$build_dir" && ctest --output-on-failure --timeout 900 "$@")
if [[ "${GONIOBIAS_SKIP_TSAN:-0}" != 1 ]]; then
  tsan_dir=${TSAN_BUILD_DIR:-$root/build-tsan}
  echo "test: worker pool under ThreadSanitizer ($tsan_dir)"
  cmake -S "$root" -B "$tsan_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DGONIOBIAS_SANITIZE=thread -DGONIOBIAS_BUILD_SERVICE=ON -DGONIOBIAS_BUILD_BENCH=OFF >/dev/null
  cmake --build "$tsan_dir" -j"$(nproc)" --target pool_tests
  ctest --test-dir "$tsan_dir" -L pool --output-on-failure --timeout 900
fi
# Image build and the live system in containers (podman); exit 77 = skipped, no engine can run here.
rc=0; "$root/scripts/container-test.sh" || rc=$?; if ((rc == 77)); then echo "test: container test SKIPPED (reason above)"; elif ((rc != 0)); then exit "$rc"; fi
