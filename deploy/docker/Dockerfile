# goniobias container image: one image for the service (`goniobias serve`), the simulator
# (`goniobias simulate`), the monitor and the Fast DDS discovery server (`fast-discovery-server`,
# from Debian's fastdds-tools, which the runtime packages include).
#
# Build from the repository root (the build context is the whole tree, filtered by /.dockerignore).
# The file means the same under Docker (BuildKit) and OCI builders (buildah, podman build): no
# SHELL (the OCI image format has no such field and buildah drops it), every RUN is POSIX sh.
# HEALTHCHECK exists only in the Docker image format, so build it with podman/buildah as:
#   podman build --format docker -f deploy/docker/Dockerfile -t goniobias:dev .
#   docker build -f deploy/docker/Dockerfile -t goniobias:dev .
# DEBIAN_IMAGE (default below) is any Debian 12 image; scripts/container-test.sh makes the default
# one locally with debootstrap when no registry is reachable (docs/deploy.md).
#
# The image is built with the same scripts as the README and CI: scripts/install-deps.sh installs
# the Debian packages, scripts/build.sh configures and builds. tests/deploy checks that this file
# keeps calling them (ctest -L deploy); scripts/container-test.sh builds and runs it.
#
# Runtime contract (docs/deploy.md):
#   /etc/goniobias/goniobias.json  JSON config (baked-in default: deploy/config/goniobias-k8s.json;
#                                  mount your own over it)
#   /etc/goniobias/qos.xml         Fast DDS XML profiles (baked-in default: deploy/qos/goniobias_qos.xml)
#   8080/tcp                       HTTP /healthz and /metrics (http.port in the config)
#   11811/udp                      discovery server, when the container runs fast-discovery-server
#   user 10001:10001, read-only root filesystem supported: the service writes nothing on disk.
#   Stop signal SIGINT: serve, simulate and monitor stop cleanly on SIGINT or SIGTERM,
#   fast-discovery-server on SIGINT only.
#   Fast DDS shared memory (profiles goniobias_shm, goniobias_default) needs a writable /dev/shm
#   sized for its segments; the default profile of the image, goniobias_udp, uses UDP only.

ARG DEBIAN_IMAGE=localhost/goniobias-base/debian:12

# ---- build ----------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS build
ARG DEBIAN_FRONTEND=noninteractive
WORKDIR /src
# The install script alone first, so the package layer is cached across source changes.
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
# Only what the Release build reads: editing tests/, bench/, docs/, the compose and Kubernetes
# files or the other scripts keeps the compiled layer.
COPY CMakeLists.txt ./
COPY idl idl
COPY core core
COPY service service
COPY deploy/qos deploy/qos
COPY deploy/config deploy/config
COPY scripts/build.sh scripts/build.sh
# Release, no tests or benchmarks (option names from the top-level CMakeLists.txt). build.sh runs
# install-deps.sh again, which only checks that every package is present. ccache (found by the
# top-level CMakeLists.txt) keeps its files in a build cache mount, outside the image: a rebuild
# after a source change recompiles only what changed.
RUN --mount=type=cache,target=/root/.ccache \
    CCACHE_DIR=/root/.ccache BUILD_TYPE=Release \
    scripts/build.sh -DGONIOBIAS_BUILD_TESTS=OFF -DGONIOBIAS_BUILD_BENCH=OFF \
 && install -D -m 0755 build/service/goniobias /out/usr/local/bin/goniobias \
 && install -D -m 0644 deploy/qos/goniobias_qos.xml /out/usr/local/share/goniobias/qos/goniobias_qos.xml \
 && install -D -m 0644 deploy/qos/goniobias_qos.xml /out/etc/goniobias/qos.xml \
 && install -D -m 0644 deploy/config/goniobias-k8s.json /out/etc/goniobias/goniobias.json

# ---- runtime --------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS runtime
ARG DEBIAN_IMAGE
ARG DEBIAN_FRONTEND=noninteractive
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb /var/log/apt /var/log/dpkg.log \
      /tmp/install-deps.sh
COPY --from=build /out/ /
# guard: runtime libraries. Fails the image build (not the first container start) when the
# runtime package list of install-deps.sh misses a library that goniobias or the discovery server
# links; then smoke-tests the binary and the baked-in config (`serve --print-config` parses and
# validates without starting DDS). POSIX sh; scripts/container-test.sh runs this very instruction
# on an image with a library removed and expects the build to fail with this message.
RUN missing=$(ldd /usr/local/bin/goniobias /usr/bin/fast-discovery-server | grep 'not found' || true); \
    if [ -n "$missing" ]; then \
      echo "goniobias links libraries no runtime package provides; add their packages to" \
           "runtime_pkgs in scripts/install-deps.sh:" >&2; \
      echo "$missing" >&2; exit 1; \
    fi; \
    /usr/local/bin/goniobias serve --config /etc/goniobias/goniobias.json --print-config >/dev/null
# /var/lib/goniobias: the window checkpoint's directory (checkpoint.dir in the deploy config),
# the service user's; a volume mounted there (compose: a named volume, k8s: an emptyDir) starts
# with this ownership.
RUN groupadd --system --gid 10001 goniobias \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin goniobias \
 && install -d -o 10001 -g 10001 -m 0750 /var/lib/goniobias
# Declared a volume: under a read-only root (--read-only, readOnlyRootFilesystem) `serve` refuses
# to start when checkpoint.dir cannot be written, so a container run without a mount of its own
# still gets a writable directory there (an anonymous volume, copied up with this ownership).
VOLUME ["/var/lib/goniobias"]

# simulate and monitor take --qos-file; without it they read GONIOBIAS_QOS_FILE (service/dds/participant.cc).
ENV GONIOBIAS_QOS_FILE=/etc/goniobias/qos.xml \
    GONIOBIAS_HTTP_PORT=8080 \
    PYTHONDONTWRITEBYTECODE=1
LABEL org.opencontainers.image.title="goniobias" \
      org.opencontainers.image.description="Elevation-bias (S_beta) estimation of goniometric sensors, Fast DDS service" \
      org.opencontainers.image.base.name="${DEBIAN_IMAGE}"
USER 10001:10001
WORKDIR /
EXPOSE 8080/tcp 11811/udp
# SIGINT, not the default SIGTERM: fast-discovery-server stops on SIGINT only (as PID 1 it ignores
# SIGTERM and would be killed at the end of the grace period); every goniobias command stops
# cleanly on either. Kubernetes sends SIGTERM regardless (deploy/k8s uses a preStop hook).
STOPSIGNAL SIGINT
# bash's /dev/tcp: no curl or wget (and their TLS stacks) in the image, nothing written to disk.
# Exec form with an explicit bash: the same under every builder. GONIOBIAS_HTTP_PORT must match
# http.port of the mounted config. Kubernetes uses its own httpGet probes instead; the
# discovery-server container replaces this check (compose.yaml, k8s).
HEALTHCHECK --interval=10s --timeout=3s --start-period=15s --retries=3 \
  CMD ["/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/${GONIOBIAS_HTTP_PORT:-8080} && printf 'GET /healthz HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && IFS= read -r -t 2 status <&3 && [[ $status == *' 200 '* ]]"]
ENTRYPOINT ["/usr/local/bin/goniobias"]
CMD ["serve", "--config", "/etc/goniobias/goniobias.json"]
