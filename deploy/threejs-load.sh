#!/usr/bin/env bash
# Loads .glb/.gltf files with three.js (GLTFLoader, with DRACOLoader for Draco primitives) in
# Debian's headless Chromium, as a web viewer would, and renders each once where the browser
# has WebGL.
#
#   deploy/threejs-load.sh [--install-only] FILE...
#
# three and puppeteer-core come pinned from the npm registry into $SCANRIG_THREEJS_DIR (default:
# <repo>/build/tools/threejs; deploy/install-deps.sh installs them there, the tests pass their own
# build dir). Nothing is fetched at run time: a local HTTP server on 127.0.0.1 serves three.js's
# files (and the Draco decoder) from that node_modules and the files to load.
# Prints one line per file ("file: loaded, ..." or "file: FAILED: ...") with the console errors
# and warnings the page logged while loading it.
# Exit codes: 0 every file loaded without a console error, 1 a file failed or logged an error,
# 2 the loader could not run (no node/npm, no chromium, no registry access).
set -euo pipefail
three_version=0.187.0
puppeteer_version=24.43.1
here=$(cd "$(dirname "$0")/.." && pwd)
dir=${SCANRIG_THREEJS_DIR:-$here/build/tools/threejs}
chromium=${SCANRIG_CHROMIUM:-$(command -v chromium || true)}

install_only=0
if [ "${1:-}" = "--install-only" ]; then install_only=1; shift; fi

# shellcheck source=deploy/npm-tool.sh
source "$here/deploy/npm-tool.sh"
npm_tool_install "$dir" "three@$three_version" "puppeteer-core@$puppeteer_version" || exit 2
[ "$install_only" = 1 ] && exit 0
if [ "$#" -eq 0 ]; then
  echo "usage: deploy/threejs-load.sh [--install-only] FILE..." >&2
  exit 2
fi
if [ -z "$chromium" ] || [ ! -x "$chromium" ]; then
  echo "threejs-load.sh: chromium is required (deploy/install-deps.sh installs it)" >&2
  exit 2
fi

SCANRIG_CHROMIUM=$chromium NODE_PATH=$dir/node_modules exec node "$here/deploy/threejs-load.js" \
  "$dir/node_modules/three" "$@"
