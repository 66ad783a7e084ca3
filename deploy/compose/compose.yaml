---
# One station on one host: the Fast DDS discovery server, the goniobias service and the simulator,
# all from the image of deploy/docker/Dockerfile. See docs/deploy.md.
#
#   docker compose -f deploy/compose/compose.yaml up --build            # discovery, service, simulator
#   docker compose -f deploy/compose/compose.yaml run --rm monitor      # estimates as JSON lines
#   curl -s localhost:8080/metrics                                      # Prometheus text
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
# Note: Compose interpolates "$" in every string; a literal dollar (the healthchecks' shell) is "$$".

name: goniobias

x-goniobias-image: &goniobias-image
  image: goniobias:dev
  build:
    context: ../..
    dockerfile: deploy/docker/Dockerfile
  user: "10001:10001"
  read_only: true
  tmpfs:
    - /tmp:size=16m,mode=1777
  cap_drop:
    - ALL
  security_opt:
    - no-new-privileges:true
  init: true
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
    # signals on. It stops on SIGINT only (SIGTERM is not handled and, as PID 1, ignored).
    entrypoint: ["fast-discovery-server"]
    command: ["-i", "0", "-l", "0.0.0.0", "-p", "11811"]
    stop_signal: SIGINT
    stop_grace_period: 5s
    healthcheck:
      # Ready once UDP port 11811 (hex 2E23) is bound; the image's /healthz check does not apply.
      test: ["CMD", "/bin/bash", "-c", "grep -qsi ':2E23 ' /proc/net/udp /proc/net/udp6"]
      interval: 5s
      timeout: 2s
      retries: 3
      start_period: 5s
    restart: unless-stopped

  # Primary of a standby pair (the standby below is started with `--profile standby`): EXCLUSIVE
  # ownership, the stronger writer; readers see the standby's estimates only while this one is
  # down (1 s lease). After a restart it holds each channel until its window is full or spans
  # 20 s of samples, then takes the channel back (docs/deploy.md "Standby pair").
  goniobias:
    <<: *goniobias-image
    command: ["serve", "--config", "/etc/goniobias/goniobias.json",
              "--ownership-strength", "20", "--warmup-ms", "20000"]
    environment:
      <<: *dds-client-env
      GONIOBIAS_HTTP_PORT: "8080"
    volumes: *config-volumes
    ports:
      - "127.0.0.1:8080:8080"
    depends_on:
      discovery:
        condition: service_healthy
    healthcheck:
      test:
        - CMD
        - /bin/bash
        - -c
        - >-
          exec 3<>/dev/tcp/127.0.0.1/8080 &&
          printf 'GET /healthz HTTP/1.0\r\nHost: localhost\r\n\r\n' >&3 &&
          IFS= read -r -t 2 status <&3 && [[ $$status == *' 200 '* ]]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 15s
    # serve drains on SIGTERM: final estimates, final status, bounded wait for acknowledgments.
    stop_grace_period: 30s
    restart: unless-stopped

  goniobias-standby:
    <<: *goniobias-image
    profiles: ["standby"]
    command: ["serve", "--config", "/etc/goniobias/goniobias.json",
              "--ownership-strength", "10", "--warmup-ms", "20000",
              "--service-name", "goniobias-standby"]
    environment:
      <<: *dds-client-env
      GONIOBIAS_HTTP_PORT: "8080"
    volumes: *config-volumes
    ports:
      - "127.0.0.1:8081:8080"
    depends_on:
      discovery:
        condition: service_healthy
    healthcheck:
      test:
        - CMD
        - /bin/bash
        - -c
        - >-
          exec 3<>/dev/tcp/127.0.0.1/8080 &&
          printf 'GET /healthz HTTP/1.0\r\nHost: localhost\r\n\r\n' >&3 &&
          IFS= read -r -t 2 status <&3 && [[ $$status == *' 200 '* ]]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 15s
    stop_grace_period: 30s
    restart: unless-stopped

  simulate:
    <<: *goniobias-image
    command:
      - simulate
      - --domain
      - "0"
      - --channels
      - "100"
      - --rate-hz
      - "10"
      - --duration-s
      - "3600"
      - --profile
      - goniobias_udp
      - --wait-match-s
      - "30"
      - --no-truth-stdout
    environment: *dds-client-env
    volumes: *config-volumes
    depends_on:
      goniobias:
        condition: service_healthy
    healthcheck:
      disable: true
    restart: "no"

  monitor:
    <<: *goniobias-image
    profiles: ["tools"]
    command: ["monitor", "--domain", "0", "--duration-s", "30", "--json", "--profile", "goniobias_udp"]
    environment: *dds-client-env
    volumes: *config-volumes
    depends_on:
      goniobias:
        condition: service_healthy
    healthcheck:
      disable: true
    restart: "no"

networks:
  dds:
    driver: bridge
