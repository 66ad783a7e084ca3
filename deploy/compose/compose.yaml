---
# One station on one host: the Fast DDS discovery server, the goniobias service and a simulated
# station, all from the image of deploy/docker/Dockerfile. See docs/deploy.md.
#
#   docker compose -f deploy/compose/compose.yaml up -d             # or: podman-compose -f ... up -d
#   curl -s localhost:8080/metrics                                  # Prometheus text
#   docker compose -f deploy/compose/compose.yaml -f deploy/compose/monitor.yaml run --rm monitor
#   docker compose -f deploy/compose/compose.yaml down -t 30        # podman-compose: down -t 30 too
#
# Written in the subset of the Compose spec that Debian 12's podman-compose 1.0.3 carries out as
# Docker Compose does (scripts/container-test.sh runs it with podman-compose): no `profiles` (the
# monitor and the standby are files of their own: monitor.yaml, standby.yaml), `depends_on` as a
# list (start order only, no conditions: every DDS client waits for its peers by itself),
# healthchecks as one shell string or ["NONE"] (1.0.3 joins list forms into a broken command),
# `serve` inherits the image's HEALTHCHECK, no `init` (every process here stops on signals as
# PID 1). 1.0.3 also ignores stop_grace_period and stops with 1 s by default: `down -t 30`.
#
# Discovery: every DDS client (serve, simulate, monitor) gets ROS_DISCOVERY_SERVER=discovery:11811;
# Fast DDS 2.9 turns a participant whose profile keeps the default SIMPLE discovery into a client
# of that server (all goniobias_* profiles do). No multicast is needed. Transport: the profile
# goniobias_udp (UDPv4 on every interface, no shared memory), so /dev/shm is not used and keeps
# Docker's 64 MiB default. For shared memory between these containers instead: profile
# goniobias_default (UDP for discovery + SHM for data), `ipc: shareable` and `shm_size: 256m` on
# goniobias, `ipc: "service:goniobias"` on the others.
#
# Real sensors on the station LAN: DDS announces the container's own addresses, which a bridge
# network hides behind NAT; run the three services with `network_mode: host` instead (and
# ROS_DISCOVERY_SERVER=127.0.0.1:11811), see docs/deploy.md.
#
# Variables: GONIOBIAS_HTTP_HOST_PORT (host port of /healthz and /metrics on 127.0.0.1, default
# 8080), GONIOBIAS_DEBIAN_IMAGE (base of a build, e.g. debian:12-slim where a registry is reachable;
# default the debootstrap-made localhost/goniobias-base/debian:12 of scripts/container-test.sh).
# Compose interpolates "$" in every other string too; a literal dollar would be "$$".

name: goniobias

x-goniobias-image: &goniobias-image
  image: goniobias:dev
  # Build the image first where you can (podman build --format docker, docs/deploy.md): Compose
  # builds only a missing image, and podman-compose in the OCI format, without the HEALTHCHECK.
  build:
    context: ../..
    dockerfile: deploy/docker/Dockerfile
    args:
      DEBIAN_IMAGE: "${GONIOBIAS_DEBIAN_IMAGE:-localhost/goniobias-base/debian:12}"
  user: "10001:10001"
  read_only: true
  tmpfs:
    - /tmp:size=16m,mode=1777
  cap_drop:
    - ALL
  security_opt:
    - no-new-privileges
  networks:
    - dds

x-dds-client-env: &dds-client-env
  ROS_DISCOVERY_SERVER: "discovery:11811"
  GONIOBIAS_QOS_FILE: /etc/goniobias/qos.xml

x-config-volumes: &config-volumes
  - type: bind
    source: ../config/goniobias-k8s.json
    target: /etc/goniobias/goniobias.json
    read_only: true
  - type: bind
    source: ../qos/goniobias_qos.xml
    target: /etc/goniobias/qos.xml
    read_only: true

services:
  discovery:
    <<: *goniobias-image
    # The binary `fastdds discovery` runs, started directly: the Python wrapper does not pass
    # signals on. It stops on SIGINT only (the image's STOPSIGNAL; SIGTERM is ignored as PID 1).
    entrypoint: ["fast-discovery-server"]
    command: ["-i", "0", "-l", "0.0.0.0", "-p", "11811"]
    stop_signal: SIGINT
    stop_grace_period: 5s
    healthcheck:
      # Ready once UDP port 11811 (hex 2E23) is bound; the image's /healthz check does not apply.
      # One string: /bin/sh -c under Docker Compose and podman-compose alike.
      test: "grep -qsi ':2E23 ' /proc/net/udp /proc/net/udp6"
      interval: 5s
      timeout: 2s
      retries: 3
      start_period: 5s
    restart: unless-stopped

  # The service, SHARED ownership (the default): a consumer with default QoS plus RELIABLE and
  # TRANSIENT_LOCAL gets every channel's latest estimate (docs/service.md). standby.yaml turns it
  # into the primary of a standby pair (EXCLUSIVE ownership, strength 20).
  goniobias:
    <<: *goniobias-image
    command: ["serve", "--config", "/etc/goniobias/goniobias.json"]
    environment:
      <<: *dds-client-env
      GONIOBIAS_HTTP_PORT: "8080"
    # The config mounts, plus the window checkpoint's volume (checkpoint.dir): a restarted
    # container estimates from full windows at once.
    volumes:
      - type: bind
        source: ../config/goniobias-k8s.json
        target: /etc/goniobias/goniobias.json
        read_only: true
      - type: bind
        source: ../qos/goniobias_qos.xml
        target: /etc/goniobias/qos.xml
        read_only: true
      - type: volume
        source: goniobias-state
        target: /var/lib/goniobias
    ports:
      - "127.0.0.1:${GONIOBIAS_HTTP_HOST_PORT:-8080}:8080"
    depends_on:
      - discovery
    # No healthcheck key: the image's HEALTHCHECK (GET /healthz with bash's /dev/tcp) applies.
    # serve drains on SIGINT/SIGTERM: final estimates, final status, bounded wait for acks.
    stop_grace_period: 30s
    restart: unless-stopped

  # A simulated station: 100 channels at 20 Hz for 20 s, 90 degrees of arc in all, so a 256-sample
  # window spans about 58 degrees (over an hour at 10 Hz it would see under 1 degree, and every
  # estimate would be degenerate). Runs once; the service keeps every channel's last estimate for
  # late readers (TRANSIENT_LOCAL). The truth it used is its log: `compose logs simulate`.
  simulate:
    <<: *goniobias-image
    command:
      - simulate
      - --domain
      - "0"
      - --channels
      - "100"
      - --rate-hz
      - "20"
      - --duration-s
      - "20"
      - --seed
      - "4242"
      - --profile
      - goniobias_udp
      - --wait-match-s
      - "60"
    environment: *dds-client-env
    volumes: *config-volumes
    depends_on:
      - goniobias
    healthcheck:
      test: ["NONE"]
    restart: "no"

networks:
  dds:
    driver: bridge

volumes:
  goniobias-state:
