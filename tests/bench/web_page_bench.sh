#!/usr/bin/env bash
# The view page's load time for a 250k-triangle scan's result in headless Chromium (software
# WebGL), on this machine: a one-machine service (deploy/launch.sh, 2 workers, HTTP on) runs one
# job on a synthetic subject (scanrig synth --triangles TRIANGLES, levels 0-3), then the view
# page of that job is opened afresh RUNS times (tests/integration/web_page.js view: a new browser
# each time, the token already in the tab as a returning user's). Prints one table row per run:
# navigation to the first avatar drawn (avatar.glb, level 0: page, modules, job, download and
# parse), then each level's download and parse as the page reports it on switching ("... in N
# ms", the Draco files for L1-L3), with the machine's 1-minute load average before the run.
# A measurement, not a test: nothing is asserted.
#
#   bash tests/bench/web_page_bench.sh [RUNS=3] [TRIANGLES=250000]
#   # needs a build (bash deploy/build.sh), chromium, node and the pinned three.js/puppeteer-core
#   # (deploy/threejs-load.sh --install-only)
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${SCANRIG_BUILD_DIR:-build}
runs=${1:-3}
triangles=${2:-250000}
tools="$build/tools/threejs"
for tool in chromium node; do
  command -v "$tool" > /dev/null || { echo "web_page_bench: $tool is not installed" >&2; exit 2; }
done
SCANRIG_THREEJS_DIR="$tools" bash deploy/threejs-load.sh --install-only > /dev/null
work=$(mktemp -d /tmp/web_page_bench.XXXXXX)
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
grpc="127.0.0.1:$(free_port)"
http="127.0.0.1:$(free_port)"
bash deploy/launch.sh "$work/data" 2 "$grpc" "$http" > "$work/server.log" 2>&1 &
server=$!
trap 'kill "$server" 2> /dev/null; wait "$server" 2> /dev/null; rm -rf "$work"' EXIT
for _ in $(seq 100); do [ -s "$work/data/client.token" ] && break; sleep 0.2; done
export SCANRIG_TOKEN=$(cat "$work/data/client.token") SCANRIG_SERVER="$grpc"
cli="$build/client/scanrig"
"$cli" synth --seed 7 --triangles "$triangles" --out "$work/subject" > /dev/null
echo '{"max_level": 3}' > "$work/settings.json"
job=$("$cli" submit "$work/subject/scan.drc" --landmarks "$work/subject/landmarks.json" \
      --settings "$work/settings.json")
SECONDS=0
"$cli" watch "$job" > /dev/null || { "$cli" status "$job" >&2; exit 1; }
echo "job $job on a $triangles-triangle scan: succeeded after ${SECONDS} s"
mkdir -p "$work/view"
printf '%-4s %14s %10s %10s %10s %10s\n' run first_view_ms L1_ms L2_ms L3_ms load_avg
for run in $(seq "$runs"); do
  load=$(cut -d' ' -f1 /proc/loadavg)
  NODE_PATH="$tools/node_modules" node tests/integration/web_page.js view "http://$http" \
    "$SCANRIG_TOKEN" "$job" "$work/view" > "$work/view.json"
  python3 - "$work/view.json" "$run" "$load" <<'PY'
import json, re, sys
r = json.load(open(sys.argv[1]))
if r.get('error') or r.get('console'):
    sys.exit(f"web_page_bench: the page failed: {r.get('error') or r['console']}")
ms = [re.search(r' in (\d+) ms$', r['levels'][f'L{l}']['status']).group(1) for l in (1, 2, 3)]
print(f"{sys.argv[2]:<4} {r['view_first_level_ms']:>14} " + ' '.join(f'{m:>10}' for m in ms) +
      f" {sys.argv[3]:>10}")
PY
done
