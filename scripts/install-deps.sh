#!/usr/bin/env bash
# Installs the Debian 12 packages goniobias needs to build, test and benchmark.
# Idempotent: packages already present are skipped, so a second run costs only a dpkg query.
# Usage: scripts/install-deps.sh [--runtime | --containers | --dev]
#   --runtime:    only what the built binary needs (the container image's runtime stage)
#   --containers: the container engine of scripts/container-test.sh (podman, buildah, runc,
#                 podman-compose, debootstrap for the base image, promtool from prometheus)
#   --dev:        clang (libFuzzer), clang-format, clang-tidy (scripts/fuzz.sh, lint.sh) and
#                 Cyclone DDS (the cross-vendor interop test)
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi

build_pkgs=(
  build-essential cmake ninja-build pkg-config git ccache
  libeigen3-dev libboost-math-dev
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libspdlog-dev libfmt-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev libsqlite3-dev
  libconcurrentqueue-dev libcpp-httplib-dev libcli11-dev libtinyxml2-dev
  yamllint libxml2-utils iproute2 iptables procps python3 gnuplot-nox openssl
)
runtime_pkgs=(libfastrtps2.9 libspdlog1.10 libcpp-httplib0.11 libtinyxml2-9 libsqlite3-0
  fastdds-tools
  ca-certificates)
# The checks of scripts/lint.sh and scripts/fuzz.sh, and Cyclone DDS for the cross-vendor test (not
# needed to build goniobias, so not in the image).
dev_pkgs=(clang libclang-rt-14-dev clang-format clang-tidy cyclonedds-dev cyclonedds-tools)
# runc: Debian's podman recommends crun, which --no-install-recommends leaves out (and
# deploy/podman/containers.conf selects runc); the CNI plugins and dnsname give a podman network
# its DNS names (compose service names).
container_pkgs=(podman buildah runc podman-compose debootstrap prometheus
  containernetworking-plugins golang-github-containernetworking-plugin-dnsname slirp4netns uidmap
  curl)

pkgs=("${build_pkgs[@]}")
if [[ "${1:-}" == "--runtime" ]]; then pkgs=("${runtime_pkgs[@]}"); fi
if [[ "${1:-}" == "--containers" ]]; then pkgs=("${container_pkgs[@]}"); fi
if [[ "${1:-}" == "--dev" ]]; then pkgs=("${dev_pkgs[@]}"); fi

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
