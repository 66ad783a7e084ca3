#!/usr/bin/env bash
# The live system in one command: the goniobias service, a simulated station of many channels and
# the monitor, on an isolated DDS domain with loopback-only UDP. Shows the estimates converging
# (a refreshing table when stdout is a terminal), then prints estimate vs simulated truth per
# channel and a summary. Ends by itself after the run (or on Ctrl-C) and leaves no process and no
# shared-memory file behind.
#
# Usage: scripts/demo-live.sh [--channels K] [--rate-hz R] [--duration-s T] [--batch B]
#                             [--domain N] [--build-dir DIR] [--keep] [--secure]
# --secure: the DDS Security profile (docs/security.md) with a fresh test PKI
# (scripts/make-test-pki.sh): service, sensor A (channels A/...) and consumer identities.
# Environment: GONIOBIAS_EXE (use this binary instead of building).
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD_DIR="$ROOT/build"
CHANNELS=200
RATE_HZ=20
DURATION_S=15
BATCH=1
DOMAIN=$((100 + RANDOM % 120))   # isolated: a random domain in 100..219
KEEP=0
SECURE=0
while (($#)); do
  case "$1" in
    --channels) CHANNELS=$2; shift 2 ;;
    --rate-hz) RATE_HZ=$2; shift 2 ;;
    --duration-s) DURATION_S=$2; shift 2 ;;
    --batch) BATCH=$2; shift 2 ;;
    --domain) DOMAIN=$2; shift 2 ;;
    --build-dir) BUILD_DIR=$2; shift 2 ;;
    --keep) KEEP=1; shift ;;
    --secure) SECURE=1; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "demo-live: unknown argument $1" >&2; exit 2 ;;
  esac
done

EXE=${GONIOBIAS_EXE:-$BUILD_DIR/service/goniobias}
if [[ ! -x "$EXE" ]]; then
  echo "demo-live: building goniobias in $BUILD_DIR (first run only)"
  cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DGONIOBIAS_BUILD_TESTS=OFF -DGONIOBIAS_BUILD_BENCH=OFF >/dev/null
  cmake --build "$BUILD_DIR" -j2 --target goniobias
fi

WORK=$(mktemp -d -t goniobias-demo.XXXXXX)
PIDS=()
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  # Give children 3 s to exit cleanly, then force them.
  for _ in $(seq 30); do
    local alive=0
    for p in "${PIDS[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    ((alive)) || break
    sleep 0.1
  done
  for p in "${PIDS[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  fastdds shm clean >/dev/null 2>&1 || true
  if ((KEEP)); then echo "demo-live: outputs kept in $WORK"; else rm -rf "$WORK"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'echo; echo "demo-live: interrupted"; exit 130' INT TERM

PROFILE=(--profile goniobias_udp_loopback)
echo "demo-live: domain $DOMAIN, $CHANNELS channels at $RATE_HZ Hz for $DURATION_S s (loopback UDP)"
# The six --security-* flags of identity $1 in the test PKI (none without --secure).
SEC_SERVICE=() SEC_SENSOR=() SEC_CONSUMER=() PREFIX=(--prefix ch)
sec() {
  local p="$WORK/pki"
  echo --security-identity-ca "$p/ca_cert.pem" --security-cert "$p/$1_cert.pem" \
    --security-key "$p/$1_key.pem" --security-permissions-ca "$p/ca_cert.pem" \
    --security-governance "$p/governance.p7s" --security-permissions "$p/permissions.p7s"
}
if ((SECURE)); then
  "$ROOT/scripts/make-test-pki.sh" "$WORK/pki" >/dev/null
  read -r -a SEC_SERVICE <<<"$(sec service)"
  read -r -a SEC_SENSOR <<<"$(sec sensor_A)"
  read -r -a SEC_CONSUMER <<<"$(sec consumer)"
  PREFIX=(--prefix A/)
  echo "demo-live: DDS Security on (test PKI in $WORK/pki; sensor A publishes channels A/...)"
fi

"$EXE" serve --domain "$DOMAIN" "${PROFILE[@]}" --max-channels $((CHANNELS + 16)) \
  --estimate-period-ms 500 --status-period-ms 1000 --log-level info "${SEC_SERVICE[@]}" \
  >"$WORK/serve.out" 2>"$WORK/serve.log" &
SERVE_PID=$!
PIDS+=("$SERVE_PID")

# The record of every estimate (JSON lines) until the service announces its shutdown.
"$EXE" monitor --domain "$DOMAIN" "${PROFILE[@]}" --json --until-shutdown "${SEC_CONSUMER[@]}" \
  --duration-s $((DURATION_S + 60)) >"$WORK/estimates.jsonl" 2>"$WORK/monitor.log" &
RECORD_PID=$!
PIDS+=("$RECORD_PID")

# The live view, only on a terminal.
TABLE_PID=""
if [[ -t 1 ]]; then
  "$EXE" monitor --domain "$DOMAIN" "${PROFILE[@]}" --duration-s $((DURATION_S + 5)) \
    "${SEC_CONSUMER[@]}" 2>/dev/null &
  TABLE_PID=$!
  PIDS+=("$TABLE_PID")
fi

"$EXE" simulate --domain "$DOMAIN" "${PROFILE[@]}" --channels "$CHANNELS" --rate-hz "$RATE_HZ" \
  --duration-s "$DURATION_S" --batch "$BATCH" --seed 4242 --truth-out "$WORK/truth.json" \
  "${PREFIX[@]}" "${SEC_SENSOR[@]}" --no-truth-stdout 2>"$WORK/simulate.log"

# Let the wall-clock cadence (500 ms) re-estimate the last samples, then stop the service: it
# drains, publishes final estimates and announces its shutdown to the recording monitor.
sleep 1
[[ -n "$TABLE_PID" ]] && kill -TERM "$TABLE_PID" 2>/dev/null || true
kill -TERM "$SERVE_PID"
SERVE_RC=0
wait "$SERVE_PID" || SERVE_RC=$?
wait "$RECORD_PID" || true
[[ -n "$TABLE_PID" ]] && { wait "$TABLE_PID" 2>/dev/null || true; }
PIDS=()
echo
grep -E "serve: (signal|stopped)" "$WORK/serve.log" || true
echo "demo-live: service exit code $SERVE_RC"

python3 - "$WORK/truth.json" "$WORK/estimates.jsonl" <<'PY'
import json, math, sys
truth = json.load(open(sys.argv[1]))["channels"]
last = {}
for line in open(sys.argv[2]):
    line = line.strip()
    if not line:
        continue
    e = json.loads(line)
    if e.get("type") == "estimate":
        last[e["channel_id"]] = e
arcsec = 180 / math.pi * 3600
print("%-10s %-14s %10s %10s %8s %6s %5s" % ("channel", "status", "truth\"", "estimate\"",
                                          "sigma\"", "z", "n"))
within3 = within4 = numbers = 0
errs = []
ids = sorted(truth)
for i, cid in enumerate(ids):
    t = truth[cid]["s_beta_rad"]
    e = last.get(cid)
    if e is None:
        if i < 20: print(f"{cid:<10} {'(none)':<14} {t*arcsec:10.2f}")
        continue
    has = e["status"] in ("ok", "weak_geometry", "non_planar", "segmented", "model_sensitive")
    z = (e["s_beta_rad"] - t) / e["sigma_s_beta_rad"] if has and e["sigma_s_beta_rad"] > 0 else float("nan")
    if has:
        numbers += 1
        errs.append((e["s_beta_rad"] - t) * arcsec)
        within3 += abs(z) <= 3
        within4 += abs(z) <= 4
    if i < 20:
        print(f"{cid:<10} {e['status']:<14} {t*arcsec:10.2f} {e['s_beta_rad']*arcsec:10.2f} "
              f"{e['sigma_s_beta_rad']*arcsec:8.2f} {z:6.2f} {e['n_samples']:5d}")
if len(ids) > 20:
    print(f"... {len(ids) - 20} more channels")
rms = math.sqrt(sum(x * x for x in errs) / len(errs)) if errs else float("nan")
print(f"\nsummary: {len(ids)} channels simulated, {len(last)} with a final estimate, "
      f"{numbers} with numbers; within 3 sigma {within3}, within 4 sigma {within4}; "
      f"RMS error {rms:.2f} arcsec")
sys.exit(0 if len(last) == len(ids) and within4 == numbers else 1)
PY
