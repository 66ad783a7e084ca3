#!/bin/sh
# `promtool check metrics` on the /metrics text of a running `goniobias serve` (ctest
# deploy_metrics_promtool). Starts serve on a spare TCP port and an unused DDS domain with
# loopback-only UDP, fetches /metrics once it answers, lets promtool lint it (metric names, HELP
# and TYPE lines, reserved suffixes such as _count on a gauge), stops serve with SIGTERM.
# Usage: metrics_promtool.sh GONIOBIAS_EXE QOS_FILE [DOMAIN]
# Exit: 0 promtool accepts the text, 1 it does not (its findings printed), 77 promtool is missing.
set -eu
exe=$1
qos=$2
domain=${3:-$((150 + $$ % 70))}
if ! command -v promtool >/dev/null 2>&1; then
  echo "SKIP: promtool not found: scripts/install-deps.sh --containers installs it (Debian package prometheus)"
  exit 77
fi
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
work=$(mktemp -d)
"$exe" serve --domain "$domain" --qos-file "$qos" --profile goniobias_udp_loopback --http-port "$port" \
  --log-level warn >"$work/serve.out" 2>"$work/serve.err" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null || true; wait $pid 2>/dev/null || true; rm -rf "$work"' EXIT
fetch() {
  python3 - "$port" "$work/metrics.txt" <<'PY'
import sys, urllib.request
try:
    body = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=2).read()
except Exception:
    sys.exit(1)
open(sys.argv[2], "wb").write(body)
PY
}
i=0
until fetch; do
  i=$((i + 1))
  if [ $i -ge 100 ] || ! kill -0 $pid 2>/dev/null; then
    echo "FAIL: no /metrics on 127.0.0.1:$port within 10 s"; cat "$work/serve.err"; exit 1
  fi
  sleep 0.1
done
echo "metrics: $(grep -c '^goniobias_' "$work/metrics.txt") goniobias_ samples from serve (domain $domain, port $port)"
if promtool check metrics <"$work/metrics.txt"; then
  echo "promtool check metrics: ok"
else
  echo "FAIL: promtool check metrics rejects the service's /metrics (above)"
  exit 1
fi
