#!/usr/bin/env bash
# Style and static checks of our own C++ (core/, service/, tests/, bench/; not generated code):
# clang-format (.clang-format, Google base, 100 columns) in dry-run mode, then clang-tidy with the
# curated check list of .clang-tidy over core/ and service/ sources, warnings as errors. Needs a
# configured build dir with compile_commands.json (scripts/build.sh makes one).
# Usage: scripts/lint.sh [--format-only|--fix-format]    env: BUILD_DIR (default build/)
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
cd "$root"
"$root/scripts/install-deps.sh" --dev >/dev/null
mapfile -t files < <(git ls-files -- 'core/*.cc' 'core/*.h' 'service/*.cc' 'service/*.h' \
  'tests/*.cc' 'tests/*.h' 'bench/*.cc' 'bench/*.h' 'fuzz/*.cc' 'fuzz/*.h')
if [[ "${1:-}" == "--fix-format" ]]; then
  clang-format -i "${files[@]}"
  echo "lint: formatted ${#files[@]} files"
  exit 0
fi
echo "lint: clang-format --dry-run -Werror on ${#files[@]} files"
clang-format --dry-run -Werror "${files[@]}"
[[ "${1:-}" == "--format-only" ]] && exit 0

if [[ ! -f "$build_dir/compile_commands.json" ]]; then
  echo "lint: $build_dir/compile_commands.json missing: run scripts/build.sh first" >&2
  exit 1
fi
# The sources clang-tidy reads: ours only (the generated IDL code sits in the build tree).
mapfile -t tus < <(git ls-files -- 'core/src/*.cc' 'service/*.cc')
echo "lint: clang-tidy (.clang-tidy) on ${#tus[@]} translation units"
run-clang-tidy -quiet -p "$build_dir" -j "$(nproc)" \
  "${tus[@]/#/$root/}" >"$build_dir/clang-tidy.log" 2>&1 || {
  grep -E 'warning:|error:' "$build_dir/clang-tidy.log" | sort -u | head -50 >&2
  echo "lint: clang-tidy found problems (full log: $build_dir/clang-tidy.log)" >&2
  exit 1
}
echo "lint: clean"
