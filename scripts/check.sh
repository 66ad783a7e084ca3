#!/usr/bin/env bash
# Before a commit: formatting and clang-tidy (scripts/lint.sh), then what the uncommitted change
# writes again that stands elsewhere in the tree (the workplace's `duplicates --change`, when it is
# on PATH). Fast enough to run on every commit; the full test suite is scripts/test.sh.
# Usage: scripts/check.sh      env: BUILD_DIR (default build/)
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,5p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/lint.sh"
if command -v duplicates >/dev/null 2>&1; then
  (cd "$root" && duplicates --change)
else
  echo "check: duplicates not on PATH; skipped"
fi
