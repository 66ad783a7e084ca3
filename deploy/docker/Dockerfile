# goniobias container image: one image for the service (`goniobias serve`), the simulator
# (`goniobias simulate`), the monitor and the Fast DDS discovery server (`fast-discovery-server`,
# from Debian's fastdds-tools, which the runtime packages include).
#
# Build from the repository root (the build context is the whole tree, filtered by /.dockerignore):
#   docker build -f deploy/docker/Dockerfile -t goniobias:dev .
#
# The image is built with the same scripts as the README and CI: scripts/install-deps.sh installs
# the Debian packages, scripts/build.sh configures and builds. tests/deploy checks that this file
# keeps calling them (ctest -L deploy).
#
# Runtime contract (docs/deploy.md):
#   /etc/goniobias/goniobias.json  JSON config (baked-in default: deploy/config/goniobias-k8s.json;
#                                  mount your own over it)
#   /etc/goniobias/qos.xml         Fast DDS XML profiles (baked-in default: deploy/qos/goniobias_qos.xml)
#   8080/tcp                       HTTP /healthz and /metrics (http.port in the config)
#   11811/udp                      discovery server, when the container runs fast-discovery-server
#   user 10001:10001, read-only root filesystem supported: the service writes nothing on disk.
#   Fast DDS shared memory (profiles goniobias_shm, goniobias_default) needs a writable /dev/shm
#   sized for its segments; the default profile of the image, goniobias_udp, uses UDP only.

ARG DEBIAN_IMAGE=debian:12-slim

# ---- build ----------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS build
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ARG DEBIAN_FRONTEND=noninteractive
WORKDIR /src
# The install script alone first, so the package layer is cached across source changes.
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# Release, no tests or benchmarks (option names from the top-level CMakeLists.txt). build.sh runs
# install-deps.sh again, which only checks that every package is present.
RUN BUILD_TYPE=Release scripts/build.sh -DGONIOBIAS_BUILD_TESTS=OFF -DGONIOBIAS_BUILD_BENCH=OFF \
 && install -D -m 0755 build/service/goniobias /out/usr/local/bin/goniobias \
 && install -D -m 0644 deploy/qos/goniobias_qos.xml /out/usr/local/share/goniobias/qos/goniobias_qos.xml \
 && install -D -m 0644 deploy/qos/goniobias_qos.xml /out/etc/goniobias/qos.xml \
 && install -D -m 0644 deploy/config/goniobias-k8s.json /out/etc/goniobias/goniobias.json

# ---- runtime --------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS runtime
ARG DEBIAN_IMAGE
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ARG DEBIAN_FRONTEND=noninteractive
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb /tmp/install-deps.sh
COPY --from=build /out/ /
# Fail the image build (not the first container start) when the runtime package list of
# install-deps.sh misses a library the binary links; then smoke-test the binary and the baked-in
# config (`serve --print-config` parses and validates without starting DDS).
RUN missing=$(ldd /usr/local/bin/goniobias | grep 'not found' || true); \
    if [[ -n $missing ]]; then \
      echo "goniobias links libraries no runtime package provides; add their packages to" \
           "runtime_pkgs in scripts/install-deps.sh:" >&2; \
      echo "$missing" >&2; exit 1; \
    fi \
 && /usr/local/bin/goniobias serve --config /etc/goniobias/goniobias.json --print-config >/dev/null \
 && command -v fast-discovery-server >/dev/null \
 && groupadd --system --gid 10001 goniobias \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin goniobias

# simulate and monitor take --qos-file; without it they read GONIOBIAS_QOS_FILE (dds_node.cc).
ENV GONIOBIAS_QOS_FILE=/etc/goniobias/qos.xml \
    GONIOBIAS_HTTP_PORT=8080 \
    PYTHONDONTWRITEBYTECODE=1
LABEL org.opencontainers.image.title="goniobias" \
      org.opencontainers.image.description="Elevation-bias (S_beta) estimation of goniometric sensors, Fast DDS service" \
      org.opencontainers.image.base.name="${DEBIAN_IMAGE}"
USER 10001:10001
WORKDIR /
EXPOSE 8080/tcp 11811/udp
# bash's /dev/tcp: no curl or wget (and their TLS stacks) in the image, nothing written to disk.
# GONIOBIAS_HTTP_PORT must match http.port of the mounted config. Kubernetes uses its own httpGet
# probes instead; the discovery-server container replaces this check (compose.yaml, k8s).
HEALTHCHECK --interval=10s --timeout=3s --start-period=15s --retries=3 \
  CMD ["/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/${GONIOBIAS_HTTP_PORT:-8080} && printf 'GET /healthz HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && IFS= read -r -t 2 status <&3 && [[ $status == *' 200 '* ]]"]
ENTRYPOINT ["/usr/local/bin/goniobias"]
CMD ["serve", "--config", "/etc/goniobias/goniobias.json"]
