# Sourced by the scripts that run an npm tool (gltf-validator.sh, threejs-load.sh):
#   npm_tool_install DIR PACKAGE@VERSION...
# installs the pinned packages from the npm registry into DIR unless each is there at its version.
# A lock keeps parallel test processes from installing into the same folder at once. Returns 2
# (the scripts' "could not run" status) without node/npm or when the install fails.

npm_tool_present() {
  local dir=$1 spec pkg
  shift
  for spec in "$@"; do
    pkg=$dir/node_modules/${spec%@*}/package.json
    [ -f "$pkg" ] && grep -q "\"version\": \"${spec##*@}\"" "$pkg" || return 1
  done
}

npm_tool_install() {
  local dir=$1
  shift
  if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    echo "$(basename "$0"): node and npm are required (deploy/install-deps.sh installs them)" >&2
    return 2
  fi
  npm_tool_present "$dir" "$@" && return 0
  mkdir -p "$dir"
  (
    flock 9
    npm_tool_present "$dir" "$@" && exit 0
    echo "$(basename "$0"): installing $* into $dir" >&2
    npm install --prefix "$dir" --no-audit --no-fund --no-save --loglevel=error "$@" >&2 || {
      echo "$(basename "$0"): npm install $* failed" >&2
      exit 2
    }
  ) 9>"$dir/.install.lock"
}
