---
# The monitor of deploy/compose/compose.yaml, as a file of its own (Debian's podman-compose 1.0.3
# ignores `profiles` and would start it with every `up`). Estimates as JSON lines, 30 s:
#   docker compose -f deploy/compose/compose.yaml -f deploy/compose/monitor.yaml run --rm monitor
#   podman run --rm --network goniobias_dds -e ROS_DISCOVERY_SERVER=discovery:11811 \
#     goniobias:dev monitor --domain 0 --duration-s 30 --json --profile goniobias_udp
# (podman-compose names the network PROJECT_dds, PROJECT = the directory name, `compose`, or -p.)
# A reader that joins late still gets every channel's latest estimate (TRANSIENT_LOCAL).

services:
  monitor:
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
    command: ["monitor", "--domain", "0", "--duration-s", "30", "--json", "--profile", "goniobias_udp"]
    environment:
      ROS_DISCOVERY_SERVER: "discovery:11811"
      GONIOBIAS_QOS_FILE: /etc/goniobias/qos.xml
    healthcheck:
      test: ["NONE"]
    restart: "no"
