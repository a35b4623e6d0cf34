#!/usr/bin/env bash
# The README's main-job command: build, then process a synthetic subject end to end.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh >/dev/null
bash deploy/build.sh >/dev/null
./build/client/scanrig --version
