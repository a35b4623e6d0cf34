#!/usr/bin/env bash
# Installs every build, test and runtime dependency of scanrig from Debian 12 packages.
# Idempotent and non-interactive; run as root on a fresh machine (apt skips what is there).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive

packages=(
  build-essential cmake ninja-build pkg-config ccache git clang-format clang-tidy
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libopenmesh-dev libdraco-dev libopenimageio-dev libspdlog-dev
  libceres-dev libnanoflann-dev libembree-dev libtinygltf-dev libsqlite3-dev
  libpq-dev libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
)

# Node.js runs the Khronos glTF-Validator in the tests. The machine image ships Node.js with
# npm bundled (which conflicts with Debian's npm package), so only add Debian's when absent.
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ "${#missing[@]}" -gt 0 ]; then
  sudo_cmd=()
  [ "$(id -u)" = 0 ] || sudo_cmd=(sudo)
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends -o DPkg::Lock::Timeout=300 "${missing[@]}"
else
  echo "install-deps: all ${#packages[@]} packages present"
fi
