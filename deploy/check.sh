#!/usr/bin/env bash
# The README's test command: install dependencies, check formatting, build, run every test,
# then a short run of every fuzz target (deploy/fuzz.sh; clang, libFuzzer, ASan + UBSan).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/check-format.sh
bash deploy/build.sh
build=${SCANRIG_BUILD_DIR:-build}
(cd "$build" && ctest --output-on-failure -j "${SCANRIG_TEST_JOBS:-2}" --timeout 900)
bash deploy/fuzz.sh "${SCANRIG_FUZZ_SECONDS:-3}"
