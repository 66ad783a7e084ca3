---
# The standby pair (docs/deploy.md "Standby pair"), added to deploy/compose/compose.yaml:
#   docker compose -f deploy/compose/compose.yaml -f deploy/compose/standby.yaml up -d
# (podman-compose 1.0.3 merges several -f files the same way; it ignores `profiles`, so the
# standby is a file of its own rather than a profile of compose.yaml.) Both replicas turn
# EXCLUSIVE ownership on explicitly (--exclusive-ownership): compose.yaml's `goniobias` becomes
# the primary (strength 20), `goniobias-standby` has strength 10, and readers take the standby's
# estimates only while the primary is down (1 s lease). After a restart each holds a channel
# until its window is full or spans 20 s of samples (--warmup-ms), then takes it back.
# Consumers of this deployment must request EXCLUSIVE ownership (RELIABLE, TRANSIENT_LOCAL,
# EXCLUSIVE: docs/service.md; `goniobias monitor --exclusive-ownership`); a SHARED reader
# matches neither replica. The standby's /healthz and /metrics:
# 127.0.0.1:${GONIOBIAS_STANDBY_HOST_PORT:-8081}.

services:
  # Overrides compose.yaml's command only (the merge keeps its image, volumes and the rest).
  goniobias:
    command: ["serve", "--config", "/etc/goniobias/goniobias.json", "--exclusive-ownership",
              "--ownership-strength", "20", "--warmup-ms", "20000"]

  goniobias-standby:
    image: goniobias:dev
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
    command: ["serve", "--config", "/etc/goniobias/goniobias.json", "--exclusive-ownership",
              "--ownership-strength", "10", "--warmup-ms", "20000",
              "--service-name", "goniobias-standby"]
    environment:
      ROS_DISCOVERY_SERVER: "discovery:11811"
      GONIOBIAS_QOS_FILE: /etc/goniobias/qos.xml
      GONIOBIAS_HTTP_PORT: "8080"
    volumes:
      - type: bind
        source: ../config/goniobias-k8s.json
        target: /etc/goniobias/goniobias.json
        read_only: true
      - type: bind
        source: ../qos/goniobias_qos.xml
        target: /etc/goniobias/qos.xml
        read_only: true
      - type: volume  # its own window checkpoint (checkpoint.dir), never the primary's
        source: goniobias-standby-state
        target: /var/lib/goniobias
    ports:
      - "127.0.0.1:${GONIOBIAS_STANDBY_HOST_PORT:-8081}:8080"
    depends_on:
      - discovery
    # No healthcheck key: the image's HEALTHCHECK on /healthz applies.
    stop_grace_period: 30s
    restart: unless-stopped

volumes:
  goniobias-standby-state:
