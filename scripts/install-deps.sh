#!/usr/bin/env bash
# Installs the Debian 12 packages goniobias needs to build, test and benchmark.
# Idempotent: packages already present are skipped, so a second run costs only a dpkg query.
# Usage: scripts/install-deps.sh [--runtime]   (--runtime: only what the built binary needs)
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n '2,4p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi

build_pkgs=(
  build-essential cmake ninja-build pkg-config git ccache
  libeigen3-dev libboost-math-dev
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libspdlog-dev libfmt-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libconcurrentqueue-dev libcpp-httplib-dev libcli11-dev
  yamllint libxml2-utils iproute2 procps python3 gnuplot-nox
)
runtime_pkgs=(libfastrtps2.9 libspdlog1.10 libcpp-httplib0.11 fastdds-tools ca-certificates)

pkgs=("${build_pkgs[@]}")
if [[ "${1:-}" == "--runtime" ]]; then pkgs=("${runtime_pkgs[@]}"); fi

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
