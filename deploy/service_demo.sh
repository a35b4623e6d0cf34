#!/usr/bin/env bash
# The main job through the network path: start the embedded service (front end + 2 workers) on a
# free port, make a synthetic subject, submit it with the CLI, wait, fetch the artifacts, print
# the per-level report, and stop the service. Needs a build (deploy/build.sh).
#
#   bash deploy/service_demo.sh [TRIANGLES]          # default 50000
set -euo pipefail
cd "$(dirname "$0")/.."
build=${SCANRIG_BUILD_DIR:-build}
triangles=${1:-50000}
work=$(mktemp -d /tmp/scanrig-demo.XXXXXX)
server_pid=
cleanup() {
  if [ -n "$server_pid" ]; then kill -TERM "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

"$build/server/scanrig-server" --data "$work/data" --workers 2 --listen 127.0.0.1:0 \
  --worker-exe "$build/worker/scanrig-worker" --runner-exe "$build/worker/scanrig-runner" \
  --log-level warn >"$work/server.out" 2>"$work/server.log" &
server_pid=$!
for _ in $(seq 100); do [ -s "$work/data/server.addr" ] && break; sleep 0.1; done
[ -s "$work/data/server.addr" ] || { cat "$work/server.log"; echo "service did not start" >&2; exit 1; }
export SCANRIG_SERVER=$(cat "$work/data/server.addr") SCANRIG_TOKEN=$(cat "$work/data/client.token")
echo "service on $SCANRIG_SERVER (front end + 2 workers, SQLite + blobs in $work/data)"

"$build/client/scanrig" synth --template mannequin --seed 7 --triangles "$triangles" --out "$work/subject" >/dev/null
job=$("$build/client/scanrig" submit "$work/subject/scan.drc" --landmarks "$work/subject/landmarks.json" --template mannequin)
echo "submitted $job"
"$build/client/scanrig" watch "$job"
"$build/client/scanrig" status "$job"
"$build/client/scanrig" fetch "$job" --out "$work/result" >/dev/null
echo "artifacts: $(cd "$work/result" && find . -type f | sort | tr '\n' ' ')"
