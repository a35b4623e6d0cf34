#!/usr/bin/env bash
# Runs the Khronos glTF-Validator (npm package gltf-validator) on .glb/.gltf files.
#
#   deploy/gltf-validator.sh [--install-only] FILE...
#
# Installs the pinned package on first use from the npm registry into
# $SCANRIG_GLTF_VALIDATOR_DIR (default: <repo>/build/tools/gltf-validator; the tests pass their
# own build dir). Needs node and npm (deploy/install-deps.sh). Prints one line per file
# ("file: N errors, M warnings") and the first messages of files with errors.
# Exit codes: 0 every file valid (0 errors), 1 a file has errors or cannot be read,
# 2 the validator could not be installed or run (no node/npm, no registry access).
set -euo pipefail
version=2.0.0-dev.3.10
here=$(cd "$(dirname "$0")/.." && pwd)
dir=${SCANRIG_GLTF_VALIDATOR_DIR:-$here/build/tools/gltf-validator}

install_only=0
if [ "${1:-}" = "--install-only" ]; then install_only=1; shift; fi

# shellcheck source=deploy/npm-tool.sh
source "$here/deploy/npm-tool.sh"
npm_tool_install "$dir" "gltf-validator@$version" || exit 2
[ "$install_only" = 1 ] && exit 0
if [ "$#" -eq 0 ]; then
  echo "usage: deploy/gltf-validator.sh [--install-only] FILE..." >&2
  exit 2
fi

NODE_PATH=$dir/node_modules exec node - "$@" <<'JS'
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');
(async () => {
  let failed = false;
  for (const file of process.argv.slice(2)) {
    let data;
    try {
      data = new Uint8Array(fs.readFileSync(file));
    } catch (e) {
      console.log(`${file}: cannot read: ${e.message}`);
      failed = true;
      continue;
    }
    const report = await validator.validateBytes(data, {
      uri: path.basename(file),
      maxIssues: 100,
      externalResourceFunction: (uri) =>
        new Promise((resolve, reject) => {
          fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)),
                      (err, d) => (err ? reject(err.toString()) : resolve(new Uint8Array(d))));
        }),
    });
    const i = report.issues;
    console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos`);
    for (const m of i.messages.filter((m) => m.severity <= 1).slice(0, 20)) {
      console.log(`  ${m.severity === 0 ? 'error' : 'warning'} ${m.code} ${m.pointer || ''}: ${m.message}`);
    }
    if (i.numErrors > 0) failed = true;
  }
  process.exit(failed ? 1 : 0);
})().catch((e) => {
  console.error(`gltf-validator.sh: ${e}`);
  process.exit(2);
});
JS
