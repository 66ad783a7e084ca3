#!/usr/bin/env bash
# Builds the container image (deploy/docker/Dockerfile) with podman in the Docker image format and
# runs the live system in containers: discovery server, service, simulator and monitor, each in a
# container of its own (read-only root, uid 10001, --cap-drop=ALL) on a private podman network.
# Asserts: the image carries its HEALTHCHECK and STOPSIGNAL; the runtime-library guard of the
# Dockerfile fails a build when a library is missing (and passes under /bin/sh otherwise); every
# channel's final estimate is within 4 sigma of the simulator's truth; `podman healthcheck run`
# reports healthy; `podman stop` ends every container with exit code 0 within its grace period;
# `promtool check metrics` accepts /metrics; then the same for deploy/compose/compose.yaml run by
# podman-compose. Makes the Debian 12 base image with debootstrap when it is missing (cached).
#
# Usage: scripts/container-test.sh [--no-compose] [--no-cache] [--keep] [--base-only]
#   --no-compose  skip the podman-compose part     --no-cache  no layer cache (the ccache mount stays)
#   --keep        keep the work directory          --base-only make the base image and stop
# Exit status: 0 passed, 1 failed, 77 skipped (no container engine can run here; message says why).
# Environment: GONIOBIAS_IMAGE (default goniobias:dev), GONIOBIAS_BASE_IMAGE
#   (default localhost/goniobias-base/debian:12), CONTAINERS_CONF (default deploy/podman/containers.conf).
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
COMPOSE=1 NO_CACHE=0 KEEP=0 BASE_ONLY=0
while (($#)); do
  case "$1" in
    --no-compose) COMPOSE=0 ;;
    --no-cache) NO_CACHE=1 ;;
    --keep) KEEP=1 ;;
    --base-only) BASE_ONLY=1 ;;
    *) echo "container-test: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done

IMAGE=${GONIOBIAS_IMAGE:-goniobias:dev}
BASE=${GONIOBIAS_BASE_IMAGE:-localhost/goniobias-base/debian:12}
export CONTAINERS_CONF=${CONTAINERS_CONF:-$ROOT/deploy/podman/containers.conf}
T0=$(date +%s)
phase() { echo "container-test: [$(($(date +%s) - T0)) s] $*"; }
fail() { echo "container-test: FAIL: $*" >&2; FAILED=$((FAILED + 1)); }
skip() { echo "container-test: SKIP: $*"; exit 77; }
FAILED=0

# ---- engine ----------------------------------------------------------------------------------
phase "engine: podman, buildah, podman-compose, promtool"
if ! command -v podman >/dev/null || ! command -v podman-compose >/dev/null || ! command -v promtool >/dev/null \
   || ! command -v debootstrap >/dev/null; then
  "$ROOT/scripts/install-deps.sh" --containers || echo "container-test: installing the container packages failed"
fi
command -v podman >/dev/null || skip "podman is not installed and scripts/install-deps.sh --containers could not install it"
if ! info=$(podman info 2>&1); then
  skip "podman cannot run here (podman info failed: $(echo "$info" | tail -1))"
fi
phase "engine: $(podman --version), $(buildah --version 2>/dev/null | cut -d' ' -f1-3), runtime $(podman info --format '{{.Host.OCIRuntime.Name}}'), cgroups $(podman info --format '{{.Host.CgroupManager}}')"

WORK=$(mktemp -d -t goniobias-ct.XXXXXX)
chmod 0755 "$WORK"
RUN_ID=ct$$
NET=goniobias-$RUN_ID
PROJECT=goniobias$RUN_ID
CONTAINERS=()
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  for c in "${CONTAINERS[@]}"; do podman rm -f -t 2 "$c" >/dev/null 2>&1 || true; done
  if ((COMPOSE_UP)); then
    (cd "$ROOT/deploy/compose" && podman-compose -p "$PROJECT" -f compose.yaml down -t 5 >/dev/null 2>&1) || true
    podman ps -a --filter "label=io.podman.compose.project=$PROJECT" -q | xargs -r podman rm -f >/dev/null 2>&1 || true
    podman network rm -f "${PROJECT}_dds" >/dev/null 2>&1 || true
  fi
  podman network rm -f "$NET" >/dev/null 2>&1 || true
  podman rmi -f "localhost/goniobias-guard-$RUN_ID:ok" >/dev/null 2>&1 || true
  if ((KEEP)); then echo "container-test: outputs kept in $WORK"; else rm -rf "$WORK"; fi
  exit "$rc"
}
COMPOSE_UP=0
trap cleanup EXIT
trap 'echo "container-test: interrupted"; exit 130' INT TERM

# ---- base image ------------------------------------------------------------------------------
if podman image exists "$BASE"; then
  phase "base image $BASE: cached"
else
  phase "base image $BASE: debootstrap --variant=minbase bookworm (first run only)"
  command -v debootstrap >/dev/null || skip "debootstrap is missing (scripts/install-deps.sh --containers)"
  rootfs=$WORK/rootfs
  mirror=${GONIOBIAS_DEBIAN_MIRROR:-http://deb.debian.org/debian}
  debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$WORK/debootstrap.log" 2>&1 \
    || { tail -20 "$WORK/debootstrap.log" >&2; echo "container-test: debootstrap failed" >&2; exit 1; }
  printf '%s\n' "deb $mirror bookworm main" "deb $mirror bookworm-updates main" \
    "deb ${mirror%/debian}/debian-security bookworm-security main" >"$rootfs/etc/apt/sources.list"
  rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/log/*.log \
    "$rootfs"/tmp/*
  tar --numeric-owner -C "$rootfs" -c . | podman import --change 'CMD ["/bin/bash"]' - "$BASE" >/dev/null
  rm -rf "$rootfs"
  phase "base image $BASE: made ($(podman image inspect --format '{{.Size}}' "$BASE" | awk '{printf "%.0f MB", $1/1e6}'))"
fi
((BASE_ONLY)) && exit 0

# ---- image -----------------------------------------------------------------------------------
build_args=(--format docker --ulimit nofile=20000:20000 --build-arg "DEBIAN_IMAGE=$BASE"
            -f deploy/docker/Dockerfile -t "$IMAGE")
((NO_CACHE)) && build_args+=(--no-cache)
phase "image $IMAGE: podman build ${build_args[*]} ."
tb=$(date +%s)
if ! (cd "$ROOT" && podman build "${build_args[@]}" .) >"$WORK/build.log" 2>&1; then
  tail -40 "$WORK/build.log" >&2
  echo "container-test: FAIL: the image build failed (log above)" >&2
  exit 1
fi
size=$(podman image inspect --format '{{.Size}}' "$IMAGE")
phase "image $IMAGE: built in $(($(date +%s) - tb)) s, $(awk -v s="$size" 'BEGIN{printf "%.0f MB", s/1e6}')"

hc=$(podman image inspect --format '{{json .HealthCheck}}' "$IMAGE" 2>/dev/null || echo null)
[[ "$hc" == *healthz* ]] || fail "the image has no HEALTHCHECK on /healthz (built in the OCI format?): $hc"
sig=$(podman image inspect --format '{{.Config.StopSignal}}' "$IMAGE")
[[ "$sig" == SIGINT ]] || fail "image StopSignal is '$sig', expected SIGINT"
user=$(podman image inspect --format '{{.Config.User}}' "$IMAGE")
[[ "$user" == 10001:10001 ]] || fail "image User is '$user', expected 10001:10001"

# ---- the runtime-library guard ---------------------------------------------------------------
# The guard instruction of the Dockerfile, verbatim (from its marker comment to the end of the
# RUN), on top of the finished image: passes as is; fails with its message when a library the
# binary links is removed. Built in the default OCI format, i.e. under /bin/sh (dash) with no
# SHELL: the same meaning as under Docker.
phase "guard: the Dockerfile's runtime-library check under /bin/sh, intact and with libspdlog removed"
guard=$(awk '/^# guard: runtime libraries/{g=1} g&&/^RUN /{r=1} r{print; if ($0 !~ /\\$/) exit}' \
  "$ROOT/deploy/docker/Dockerfile")
if [[ -z "$guard" ]]; then
  fail "no '# guard: runtime libraries' RUN instruction in deploy/docker/Dockerfile"
else
  mkdir -p "$WORK/guard"
  printf 'FROM %s\nUSER 0\n%s\n' "$IMAGE" "$guard" >"$WORK/guard/Dockerfile.ok"
  printf 'FROM %s\nUSER 0\nRUN rm -f /usr/lib/*/libspdlog.so.1*\n%s\n' "$IMAGE" "$guard" >"$WORK/guard/Dockerfile.broken"
  if ! podman build --no-cache --ulimit nofile=20000:20000 -f "$WORK/guard/Dockerfile.ok" \
       -t "localhost/goniobias-guard-$RUN_ID:ok" "$WORK/guard" >"$WORK/guard/ok.log" 2>&1; then
    tail -10 "$WORK/guard/ok.log" >&2
    fail "the guard fails on the intact image"
  fi
  if podman build --no-cache --ulimit nofile=20000:20000 -f "$WORK/guard/Dockerfile.broken" \
       "$WORK/guard" >"$WORK/guard/broken.log" 2>&1; then
    fail "the build with libspdlog removed passed: the guard guards nothing"
  elif ! grep -q "runtime_pkgs in scripts/install-deps.sh" "$WORK/guard/broken.log" \
       || ! grep -q "libspdlog.*not found" "$WORK/guard/broken.log"; then
    tail -10 "$WORK/guard/broken.log" >&2
    fail "the build with libspdlog removed failed, but not with the guard's message"
  else
    echo "container-test: guard: build failed as it should: $(grep -m1 'libspdlog.*not found' "$WORK/guard/broken.log" | xargs)"
  fi
fi

# ---- the live system in containers -----------------------------------------------------------
SECURE=(--read-only --user 10001:10001 --cap-drop=ALL --security-opt no-new-privileges
        --ulimit nofile=20000:20000 --ulimit nproc=4096:4096 --tmpfs /tmp:size=16m,mode=1777)
CHANNELS=60 RATE_HZ=20 DURATION_S=20 SEED=4242
DS_HEALTH="grep -qsi ':2E23 ' /proc/net/udp /proc/net/udp6"
phase "live: network $NET, discovery + serve + monitor + simulate ($CHANNELS channels, $RATE_HZ Hz, $DURATION_S s)"
podman network create "$NET" >/dev/null

run_bg() {  # name, podman run args...
  local name=$1; shift
  CONTAINERS+=("$name")
  podman run -d --name "$name" --network "$NET" "${SECURE[@]}" "$@" >/dev/null
}
# Healthy = `podman healthcheck run` exits 0 (no systemd here: podman's timers never fire).
wait_healthy() {  # name, timeout seconds
  local end=$(($(date +%s) + $2))
  while (($(date +%s) < end)); do
    if podman healthcheck run "$1" >/dev/null 2>&1; then return 0; fi
    sleep 1
  done
  return 1
}
# podman stop with the grace period; prints "seconds exitcode".
stop_timed() {  # name, grace seconds
  local t=$(date +%s%N)
  podman stop -t "$2" "$1" >/dev/null
  local ms=$((($(date +%s%N) - t) / 1000000))
  echo "$ms $(podman inspect --format '{{.State.ExitCode}}' "$1")"
}
check_stop() {  # name, grace seconds
  local r ms code
  r=$(stop_timed "$1" "$2"); ms=${r% *}; code=${r#* }
  if [[ "$code" != 0 ]]; then fail "$1: exit code $code after podman stop -t $2 (137 = killed at the end of the grace period)"
  elif ((ms >= $2 * 1000)); then fail "$1: podman stop took $ms ms, the whole grace period"
  else echo "container-test: $1 stopped: exit 0 after $ms ms (grace $2 s)"; fi
}

# Inside a running container: uid 10001, no effective capability, the root filesystem read-only.
check_hardening() {  # name
  local r
  r=$(podman exec "$1" /bin/sh -c 'id -u; grep ^CapEff: /proc/self/status | tr -d "[:space:]"; echo;
       if (echo >/probe) 2>/dev/null; then echo writable; else echo read-only; fi' 2>&1 | tr '\n' ' ') || true
  if [[ "$r" == "10001 CapEff:0000000000000000 read-only " ]]; then
    echo "container-test: $1: uid 10001, no capabilities, read-only root"
  else
    fail "$1: expected 'uid 10001, CapEff 0, read-only root', got: $r"
  fi
}

DDS_ENV=(-e ROS_DISCOVERY_SERVER=discovery:11811)
run_bg "$RUN_ID-discovery" --network-alias discovery --health-cmd "$DS_HEALTH" \
  --entrypoint fast-discovery-server "$IMAGE" -i 0 -l 0.0.0.0 -p 11811
wait_healthy "$RUN_ID-discovery" 20 || fail "discovery: not healthy within 20 s"
run_bg "$RUN_ID-serve" --network-alias goniobias "${DDS_ENV[@]}" "$IMAGE" \
  serve --config /etc/goniobias/goniobias.json --estimate-period-ms 500 --status-period-ms 1000
if wait_healthy "$RUN_ID-serve" 60; then
  echo "container-test: serve: healthy (the image's HEALTHCHECK, podman healthcheck run)"
else
  fail "serve: the image's health check did not pass within 60 s"; podman logs "$RUN_ID-serve" 2>&1 | tail -5
fi
check_hardening "$RUN_ID-discovery"
check_hardening "$RUN_ID-serve"
run_bg "$RUN_ID-monitor" "${DDS_ENV[@]}" "$IMAGE" \
  monitor --domain 0 --profile goniobias_udp --json --duration-s 300
run_bg "$RUN_ID-simulate" "${DDS_ENV[@]}" "$IMAGE" \
  simulate --domain 0 --profile goniobias_udp --channels "$CHANNELS" --rate-hz "$RATE_HZ" \
  --duration-s "$DURATION_S" --seed "$SEED" --wait-match-s 60
sim_rc=$(timeout $((DURATION_S + 120)) podman wait "$RUN_ID-simulate" || echo timeout)
[[ "$sim_rc" == 0 ]] || { fail "simulate exited with $sim_rc"; podman logs "$RUN_ID-simulate" 2>&1 | tail -5; }
podman logs "$RUN_ID-simulate" 2>/dev/null >"$WORK/truth.json"
podman logs "$RUN_ID-simulate" 2>&1 >/dev/null | tail -2 | sed 's/^/container-test: simulate: /'

# /metrics from inside the service's network namespace (no port published: nothing to clash
# with other users of the host): bash's /dev/tcp in the container, promtool on the host.
phase "metrics: /metrics of the service through promtool check metrics"
podman exec "$RUN_ID-serve" /bin/bash -c 'exec 3<>/dev/tcp/127.0.0.1/8080 &&
  printf "GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n" >&3 && cat <&3' >"$WORK/metrics.http" || true
sed '1,/^\r\{0,1\}$/d' "$WORK/metrics.http" >"$WORK/metrics.txt"
if ! grep -q '^goniobias_' "$WORK/metrics.txt"; then
  fail "no goniobias_ metric in /metrics: $(head -3 "$WORK/metrics.http")"
elif command -v promtool >/dev/null; then
  if promtool check metrics <"$WORK/metrics.txt" >"$WORK/promtool.txt" 2>&1; then
    echo "container-test: promtool check metrics: ok"
  else
    fail "promtool check metrics: $(tr '\n' ' ' <"$WORK/promtool.txt")"
  fi
else
  fail "promtool is missing (scripts/install-deps.sh --containers installs prometheus)"
fi

# Stop in the order a station shuts down: the service drains (final estimates, shutdown notice),
# then the monitor and the discovery server.
phase "stop: podman stop, STOPSIGNAL SIGINT of the image"
sleep 1
check_stop "$RUN_ID-serve" 30
sleep 2
check_stop "$RUN_ID-monitor" 10
check_stop "$RUN_ID-simulate" 10
check_stop "$RUN_ID-discovery" 10
podman logs "$RUN_ID-monitor" 2>/dev/null >"$WORK/estimates.jsonl"

judge() {  # truth.json estimates.jsonl label
  python3 - "$@" <<'PY'
import json, math, sys
truth_path, est_path, label = sys.argv[1:4]
text = open(truth_path).read()
try:
    truth = json.loads(text[text.index("{"):])["channels"]
except (ValueError, KeyError) as e:
    print(f"container-test: FAIL: {label}: no truth JSON from the simulator ({e})")
    sys.exit(1)
last = {}
for line in open(est_path):
    line = line.strip()
    if not line.startswith("{"):
        continue
    e = json.loads(line)
    if e.get("type", "estimate") == "estimate" and "channel_id" in e:
        last[e["channel_id"]] = e
numbers, within, worst, bad = 0, 0, 0.0, []
for cid, t in truth.items():
    e = last.get(cid)
    if e is None:
        bad.append(f"{cid}: no estimate")
        continue
    if e["status"] not in ("ok", "weak_geometry", "non_planar", "segmented", "model_sensitive") \
            or not e["sigma_s_beta_rad"] > 0:
        bad.append(f"{cid}: {e['status']} ({e.get('reason', '')})")
        continue
    numbers += 1
    z = (e["s_beta_rad"] - t["s_beta_rad"]) / e["sigma_s_beta_rad"]
    worst = max(worst, abs(z))
    if abs(z) <= 4:
        within += 1
    else:
        bad.append(f"{cid}: {z:.2f} sigma")
ok = sum(1 for e in last.values() if e["status"] == "ok")
print(f"container-test: {label}: {len(truth)} channels, {len(last)} with an estimate, {ok} ok, "
      f"{within} within 4 sigma, worst {worst:.2f} sigma")
for b in bad[:10]:
    print(f"container-test: FAIL: {label}: {b}")
sys.exit(0 if not bad and numbers == len(truth) else 1)
PY
}
judge "$WORK/truth.json" "$WORK/estimates.jsonl" "live" || FAILED=$((FAILED + 1))

# Kubernetes sends SIGTERM whatever the image says: the preStop hook of deploy/k8s/discovery.yaml
# must stop the discovery server in this image (exit 0) before that.
phase "k8s: the discovery server's preStop hook, run in the image"
prestop=$(python3 -c 'import json,sys,yaml
for d in yaml.safe_load_all(open(sys.argv[1])):
    if d and d.get("kind") == "Deployment":
        for c in d["spec"]["template"]["spec"]["containers"]:
            print(json.dumps(c["lifecycle"]["preStop"]["exec"]["command"]))' "$ROOT/deploy/k8s/discovery.yaml" 2>/dev/null || true)
if [[ -z "$prestop" ]]; then
  fail "no preStop exec command in deploy/k8s/discovery.yaml"
else
  run_bg "$RUN_ID-prestop" --entrypoint fast-discovery-server "$IMAGE" -i 0 -l 0.0.0.0 -p 11811
  sleep 1
  mapfile -t hook < <(python3 -c 'import json,sys; print("\n".join(json.loads(sys.argv[1])))' "$prestop")
  podman exec "$RUN_ID-prestop" "${hook[@]}" || fail "preStop ${hook[*]} failed in the image"
  code=$(timeout 10 podman wait "$RUN_ID-prestop" || echo "still running")
  if [[ "$code" == 0 ]]; then echo "container-test: preStop ${hook[*]}: the discovery server exited 0"
  else fail "preStop ${hook[*]}: the discovery server did not exit 0 within 10 s ($code)"; fi
  podman rm -f "$RUN_ID-prestop" >/dev/null 2>&1 || true
fi

for c in "${CONTAINERS[@]}"; do podman rm -f "$c" >/dev/null 2>&1 || true; done
CONTAINERS=()
podman network rm -f "$NET" >/dev/null 2>&1 || true

# ---- compose ---------------------------------------------------------------------------------
# deploy/compose/compose.yaml as written, run by podman-compose (Debian 12: 1.0.3): up, the
# service healthy, the station's estimates within 4 sigma of the truth it logs, /metrics on the
# published host port, stop with exit code 0 in the grace period, down.
if ((COMPOSE)) && ! command -v podman-compose >/dev/null; then
  fail "podman-compose is missing (scripts/install-deps.sh --containers); the compose file was not run"
elif ((COMPOSE)); then
  CDIR=$ROOT/deploy/compose
  HOST_PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  pc() { (cd "$CDIR" && GONIOBIAS_HTTP_HOST_PORT=$HOST_PORT podman-compose -p "$PROJECT" -f compose.yaml "$@"); }
  phase "compose: $(podman-compose --version 2>/dev/null | grep -i 'podman-compose' | head -1): up -d (project $PROJECT, /metrics on 127.0.0.1:$HOST_PORT)"
  COMPOSE_UP=1
  if ! pc up -d >"$WORK/compose-up.log" 2>&1; then
    tail -20 "$WORK/compose-up.log" >&2
    fail "compose: podman-compose up -d failed"
  fi
  c_disc=${PROJECT}_discovery_1 c_serve=${PROJECT}_goniobias_1 c_sim=${PROJECT}_simulate_1
  for c in "$c_disc" "$c_serve" "$c_sim"; do
    podman container exists "$c" || fail "compose: no container $c after up"
  done
  if wait_healthy "$c_disc" 30; then echo "container-test: compose: discovery healthy"; else fail "compose: discovery not healthy"; fi
  if wait_healthy "$c_serve" 60; then echo "container-test: compose: goniobias healthy (the image's HEALTHCHECK)"
  else fail "compose: goniobias not healthy within 60 s"; fi
  check_hardening "$c_disc"
  check_hardening "$c_serve"
  sim_rc=$(timeout 180 podman wait "$c_sim" || echo timeout)
  [[ "$sim_rc" == 0 ]] || { fail "compose: simulate exited with $sim_rc"; podman logs "$c_sim" 2>&1 | tail -5; }
  podman logs "$c_sim" 2>/dev/null >"$WORK/compose-truth.json"
  n_ch=$(python3 -c 'import json,sys; t=open(sys.argv[1]).read(); print(len(json.loads(t[t.index("{"):])["channels"]))' \
    "$WORK/compose-truth.json" 2>/dev/null || echo 0)
  # A reader that joins after the station stopped gets every channel's latest estimate.
  timeout 120 podman run --rm --network "${PROJECT}_dds" "${SECURE[@]}" -e ROS_DISCOVERY_SERVER=discovery:11811 \
    "$IMAGE" monitor --domain 0 --profile goniobias_udp --json --until-channels "$n_ch" --duration-s 90 \
    >"$WORK/compose-estimates.jsonl" 2>"$WORK/compose-monitor.log" || true
  judge "$WORK/compose-truth.json" "$WORK/compose-estimates.jsonl" "compose" || FAILED=$((FAILED + 1))
  if python3 - "$HOST_PORT" <<'PY'
import sys, urllib.request
body = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=5).read().decode()
sys.exit(0 if "goniobias_" in body else 1)
PY
  then echo "container-test: compose: /metrics answers on the published port 127.0.0.1:$HOST_PORT"
  else fail "compose: no /metrics on the published port 127.0.0.1:$HOST_PORT"; fi
  # podman-compose 1.0.3 ignores stop_grace_period (1 s by default for down): -t 30 explicitly.
  phase "compose: stop -t 30, exit codes, down"
  t=$(date +%s%N)
  pc stop -t 30 >"$WORK/compose-stop.log" 2>&1 || fail "compose: podman-compose stop failed"
  ms=$((($(date +%s%N) - t) / 1000000))
  for c in "$c_sim" "$c_serve" "$c_disc"; do
    code=$(podman inspect --format '{{.State.ExitCode}}' "$c" 2>/dev/null || echo none)
    [[ "$code" == 0 ]] || fail "compose: $c exit code $code after stop (137 = killed at the end of the grace period)"
  done
  echo "container-test: compose: stop took $ms ms in all; exit codes: simulate, goniobias, discovery 0"
  pc down -t 30 >"$WORK/compose-down.log" 2>&1 || fail "compose: podman-compose down failed"
  COMPOSE_UP=0
  podman network rm -f "${PROJECT}_dds" >/dev/null 2>&1 || true
fi

if ((FAILED)); then
  phase "FAILED: $FAILED check(s)"
  exit 1
fi
phase "passed"
