#!/usr/bin/env bash
# `scanrig fit` against Fast_RNRR (Yao et al., CVPR 2020) on the Zenobia pair, whole process:
# RUNS alternating paired runs (scanrig first in odd pairs, the peer first in even ones, so drift
# in the machine's load hits both alike), wall and CPU time of each process (/usr/bin/time), the
# medians and the median of the per-pair ratios, then the accuracy of both outputs by the same
# independent measure (fit_bench distance: 200k area-uniform samples of the fitted mesh, exact
# point-triangle distance to the statue). Both use 2 threads. A benchmark: prints a table,
# judges nothing.
#
#   bash tests/bench/fit_vs_peer.sh PATH/TO/Fast_RNRR [RUNS]      (default 21)
#
# The peer is built in Release outside this repository, run with its own defaults:
# Fast_RNRR SOURCE TARGET OUT_PREFIX writes OUT_PREFIXres.obj. Needs build/client/scanrig and
# build/tests/bench/fit_bench ($SCANRIG_BUILD_DIR), the pair under ../shared/data
# ($SCANRIG_SHARED_DATA). On a machine shared with other work, libgomp's default spin-waiting
# makes the peer's wall time balloon (1.7 s instead of 0.3 s at load 7) while it burns its time
# slices: OMP_WAIT_POLICY=passive in the environment keeps its threads from spinning. The table
# gives CPU time (user + sys) beside the wall time for the same reason; the load average before
# and after is printed.
set -euo pipefail
cd "$(dirname "$0")/../.."
peer=${1:?usage: fit_vs_peer.sh PATH/TO/Fast_RNRR [RUNS]}
runs=${2:-21}
build=${SCANRIG_BUILD_DIR:-build}
data=${SCANRIG_SHARED_DATA:-../shared/data}
source_mesh=$data/pairs/pair_zenobia_source.ply
target_mesh=$data/scans_fullbody/zenobia_figure.ply
for f in "$peer" "$build/client/scanrig" "$build/tests/bench/fit_bench"; do
  [ -x "$f" ] || { echo "fit_vs_peer: $f is not an executable" >&2; exit 2; }
done
for f in "$source_mesh" "$target_mesh"; do
  [ -f "$f" ] || { echo "fit_vs_peer: $f is missing" >&2; exit 2; }
done
work=$(mktemp -d "${TMPDIR:-/tmp}/fit_vs_peer.XXXXXX")
trap 'rm -rf "$work"' EXIT

# One timed process: appends "wall cpu" (seconds) to $1.
timed() {
  local log=$1
  shift
  /usr/bin/time -f "%e %U %S" -o "$work/t" "$@" >/dev/null 2>&1
  awk '{ printf "%s %.3f\n", $1, $2 + $3 }' "$work/t" >>"$log"
}
run_scanrig() {
  timed "$work/scanrig.txt" "$build/client/scanrig" fit "$source_mesh" "$target_mesh" \
    --out "$work/scanrig_fitted.ply" --threads 2 -q
}
run_peer() { OMP_NUM_THREADS=2 timed "$work/peer.txt" "$peer" "$source_mesh" "$target_mesh" "$work/peer_"; }

echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for ((i = 1; i <= runs; ++i)); do
  if ((i % 2)); then run_scanrig; run_peer; else run_peer; run_scanrig; fi
done
echo "load average after:  $(cut -d' ' -f1-3 /proc/loadavg)"

median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
s_wall=$(cut -d' ' -f1 "$work/scanrig.txt" | median)
p_wall=$(cut -d' ' -f1 "$work/peer.txt" | median)
s_cpu=$(cut -d' ' -f2 "$work/scanrig.txt" | median)
p_cpu=$(cut -d' ' -f2 "$work/peer.txt" | median)
pair_ratio=$(paste -d' ' "$work/scanrig.txt" "$work/peer.txt" | awk '{ print $1 / $3 }' | median)
accuracy() { "$build/tests/bench/fit_bench" distance "$1" | sed -n 's/.*: mean \([0-9.]*\) mm, RMS \([0-9.]*\) mm.*/\1 \2/p'; }
read -r s_mean s_rms <<<"$(accuracy "$work/scanrig_fitted.ply")"
read -r p_mean p_rms <<<"$(accuracy "$work/peer_res.obj")"

printf '%-10s %6s %14s %13s %9s %8s\n' tool runs median_wall_s median_cpu_s mean_mm rms_mm
printf '%-10s %6d %14.3f %13.3f %9s %8s\n' scanrig "$runs" "$s_wall" "$s_cpu" "$s_mean" "$s_rms"
printf '%-10s %6d %14.3f %13.3f %9s %8s\n' Fast_RNRR "$runs" "$p_wall" "$p_cpu" "$p_mean" "$p_rms"
awk -v a="$s_wall" -v b="$p_wall" -v r="$pair_ratio" \
  'BEGIN { printf "scanrig / Fast_RNRR: %.2fx of the median wall time (median of the %s per-pair ratios: %.2fx)\n", a / b, "'"$runs"'", r }'
