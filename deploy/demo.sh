#!/usr/bin/env bash
# The README's main-job command: install, build, then the main job through the network path on
# the embedded default -- a front end with SQLite and a blob folder plus 2 worker processes on
# this machine, a synthetic subject from the built-in mannequin template (known ground truth, no
# outside data) submitted with the CLI, watched to the end, fetched, and its per-level error
# report (the paper's Tables 1-2) printed. See deploy/service_demo.sh.
#
#   bash deploy/demo.sh [TRIANGLES]        (default 100000)
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== installing dependencies and building what the demo runs (first time: a few minutes)"
bash deploy/install-deps.sh >/dev/null
# The CLI, the server and the worker only; the tests are built by deploy/check.sh. A new build
# folder is a unity build (SCANRIG_UNITY_BUILD: each module's files compiled in batches, the
# heavy headers parsed once per batch); an existing one keeps its configuration.
first_build=()
[ -f "${SCANRIG_BUILD_DIR:-build}/CMakeCache.txt" ] || first_build=(-DSCANRIG_UNITY_BUILD=ON)
SCANRIG_TARGETS=demo bash deploy/build.sh "${first_build[@]}" >/dev/null
exec bash deploy/service_demo.sh "${1:-100000}"
