#!/usr/bin/env bash
# The embedded one-machine service: a front end with SQLite and a blob folder under DATA, plus N
# scanrig-worker processes it supervises (restarted if they die). Ctrl-C or SIGTERM drains.
#
#   bash deploy/launch.sh [DATA_DIR] [WORKERS] [LISTEN] [HTTP_LISTEN]
#       # defaults: ./scanrig-data 2 127.0.0.1:7443, no HTTP; with HTTP_LISTEN (127.0.0.1:8080)
#       # the HTTP/JSON gateway and the web page (web/, three.js from build/tools/threejs)
#   export SCANRIG_TOKEN=$(cat scanrig-data/client.token) SCANRIG_SERVER=$(cat scanrig-data/server.addr)
#   build/client/scanrig submit scan.drc --landmarks landmarks.json --wait
#   # or open http://127.0.0.1:8080/ and give the page the client token
set -euo pipefail
cd "$(dirname "$0")/.."
build=${SCANRIG_BUILD_DIR:-build}
data=${1:-scanrig-data}
workers=${2:-2}
listen=${3:-127.0.0.1:7443}
web=()
if [ -n "${4:-}" ]; then
  web=(--http-listen "$4" --web-dir web --three-dir "$build/tools/threejs/node_modules/three")
fi
exec "$build/server/scanrig-server" --data "$data" --workers "$workers" --listen "$listen" \
  --worker-exe "$build/worker/scanrig-worker" --runner-exe "$build/worker/scanrig-runner" "${web[@]}"
