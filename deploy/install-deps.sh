#!/usr/bin/env bash
# Installs every build, test and runtime dependency of scanrig from Debian 12 packages, then the
# pinned npm tools the tests run (glTF-Validator; three.js and puppeteer-core, which drive the
# Debian chromium that loads the exported files) into the build dir's tools/.
# Idempotent and non-interactive; run as root on a fresh machine (apt skips what is there).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive

packages=(
  build-essential cmake ninja-build pkg-config ccache git clang-format clang-tidy
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libopenmesh-dev libdraco-dev libopenimageio-dev libspdlog-dev
  libceres-dev libnanoflann-dev libembree-dev libtinygltf-dev libsqlite3-dev
  libpq-dev postgresql-15 libcli11-dev nlohmann-json3-dev libcpp-httplib-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  chromium assimp-utils
  clang libclang-rt-14-dev
)

# kubectl parses the Kubernetes manifests in the tests (deploy/k8s/). Debian's
# kubernetes-client, unless a kubectl is already installed (a cloud SDK's package owns
# /usr/bin/kubectl and the two conflict).
command -v kubectl >/dev/null 2>&1 || packages+=(kubernetes-client)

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

# The npm tools, from the npm registry only (the browser is Debian's chromium above). Into the
# build dir the tests use (deploy/check.sh's SCANRIG_BUILD_DIR, default build/).
here=$(cd "$(dirname "$0")/.." && pwd)
tools=$here/${SCANRIG_BUILD_DIR:-build}/tools
case "${SCANRIG_BUILD_DIR:-}" in /*) tools=$SCANRIG_BUILD_DIR/tools ;; esac
SCANRIG_GLTF_VALIDATOR_DIR=$tools/gltf-validator bash "$here/deploy/gltf-validator.sh" --install-only
SCANRIG_THREEJS_DIR=$tools/threejs bash "$here/deploy/threejs-load.sh" --install-only
echo "install-deps: npm tools in $tools"
