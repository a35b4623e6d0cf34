#!/usr/bin/env bash
# Configures and builds scanrig into ./build (or $SCANRIG_BUILD_DIR). Extra args go to cmake.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${SCANRIG_BUILD_DIR:-build}
jobs=${SCANRIG_JOBS:-$(nproc)}
export CCACHE_DIR=${CCACHE_DIR:-$HOME/.cache/ccache} CCACHE_BASEDIR=$PWD CCACHE_MAXSIZE=${CCACHE_MAXSIZE:-5G}
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=${SCANRIG_BUILD_TYPE:-Release} "$@"
elif [ "$#" -gt 0 ]; then
  cmake -S . -B "$build" "$@"
fi
cmake --build "$build" -j "$jobs"
