#!/usr/bin/env bash
# Installs every Debian 12 package that crirl's build, tests and benchmarks need.
# Used by README.md, .ci/run and the Dockerfile, so all three stay in step.
# Idempotent: re-running it on a machine that has everything is a no-op for apt.
#
#   install-deps.sh            build + test toolchain (also PostgreSQL 15, whose
#                              initdb/pg_ctl the tests run in a temp directory)
#   install-deps.sh --runtime  only the shared libraries the binaries load
#                              (crirl_server, crirl, crirl-eval): the runtime image
set -euo pipefail

MODE=build
case "${1:-}" in
  "") ;;
  --runtime) MODE=runtime ;;
  *) echo "usage: install-deps.sh [--runtime]" >&2; exit 2 ;;
esac

# What `ldd` of the three binaries resolves to (dpkg -S), minus libc & co.
RUNTIME_PACKAGES=(
  ca-certificates
  libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32
  libspdlog1.10 libfmt9 libsqlite3-0 libssl3
  libdsdp-5.8gf libglpk40 liblapack3 libblas3 libumfpack5
  libpqxx-6.4 libpq5 libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0
  libhdf5-103-1 libzip4 libmicrohttpd12 liblzf1
  librsvg2-2 libcairo2
)

BUILD_PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  clang
  libeigen3-dev libabsl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev
  libspdlog-dev libfmt-dev
  libprotobuf-dev protobuf-compiler libgrpc++-dev protobuf-compiler-grpc
  libsqlite3-dev libnanoflann-dev libssl-dev
  libdsdp-dev libglpk-dev liblapack-dev libblas-dev libsuitesparse-dev
  libpqxx-dev prometheus-cpp-dev libmicrohttpd-dev
  postgresql-15 postgresql-client-15
  libhdf5-dev libzip-dev liblzf-dev
  librsvg2-dev libcairo2-dev
  python3 python3-grpcio python3-protobuf python3-numpy python3-h5py python3-setuptools python3-pip
  python3-scipy python3-pytest
  chromium chromium-driver python3-selenium python3-pil
  curl openssl
)

if [ "$MODE" = runtime ]; then PACKAGES=("${RUNTIME_PACKAGES[@]}"); else PACKAGES=("${BUILD_PACKAGES[@]}"); fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} $MODE packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
