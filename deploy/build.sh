#!/usr/bin/env bash
# Configures and builds scanrig into ./build (or $SCANRIG_BUILD_DIR). Extra args go to cmake.
# SCANRIG_TARGETS="demo" builds only those targets (default: everything, tests included).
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
# shellcheck disable=SC2086  # a list of target names
cmake --build "$build" -j "$jobs" ${SCANRIG_TARGETS:+--target $SCANRIG_TARGETS}
