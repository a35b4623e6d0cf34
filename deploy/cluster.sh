#!/usr/bin/env bash
# A local cluster on one machine: a throwaway PostgreSQL server (initdb + pg_ctl in a folder of
# its own, on a Unix socket only), two front ends sharing it on two loopback addresses, and N
# workers given both front ends (a round-robin target), so that either front end can be
# stopped and the other carries on. Ctrl-C or SIGTERM stops everything cleanly: workers give
# their jobs back, the front ends drain, PostgreSQL stops and its folder is removed.
#
#   bash deploy/cluster.sh [DIR] [WORKERS]          # defaults: ./scanrig-cluster 2
#   export SCANRIG_SERVER=ipv4:127.0.0.2:7443,127.0.0.3:7443 SCANRIG_TOKEN=$(cat DIR/client.token)
#   build/client/scanrig submit scan.drc --landmarks landmarks.json --wait
#   curl -s http://127.0.0.2:9464/metrics            # each front end's; workers on 9470 + i
#
# Environment: SCANRIG_BUILD_DIR (build), SCANRIG_CLUSTER_HOSTS ("127.0.0.2 127.0.0.3"),
# SCANRIG_CLUSTER_PORT (7443: clients; +1 workers; +2 metrics on each front end's address),
# SCANRIG_CLUSTER_WORKER_METRICS_PORT (9470: worker i's metrics on 127.0.0.1, port + i),
# SCANRIG_WORKER_ARGS (more scanrig-worker options, e.g. "--pipeline-until decode").
# DIR keeps the configs, tokens, logs (fe1.log, fe2.log, worker<i>.log, postgres.log) and the
# shared blob folder; a second run on the same DIR starts with a fresh database.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${SCANRIG_BUILD_DIR:-build}
case "$build" in /*) ;; *) build=$here/$build ;; esac
dir=${1:-scanrig-cluster}
workers=${2:-2}
read -r -a hosts <<<"${SCANRIG_CLUSTER_HOSTS:-127.0.0.2 127.0.0.3}"
port=${SCANRIG_CLUSTER_PORT:-7443}
worker_metrics_port=${SCANRIG_CLUSTER_WORKER_METRICS_PORT:-9470}
read -r -a worker_args <<<"${SCANRIG_WORKER_ARGS:-}"

die() {
  echo "cluster: $*" >&2
  exit 1
}
[ "${#hosts[@]}" = 2 ] || die "SCANRIG_CLUSTER_HOSTS must name two addresses"
[[ "$workers" =~ ^[0-9]+$ ]] || die "WORKERS must be a number"
for exe in server/scanrig-server worker/scanrig-worker worker/scanrig-runner; do
  [ -x "$build/$exe" ] || die "$build/$exe is missing (bash deploy/build.sh)"
done
pg_bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1)
[ -x "$pg_bin/initdb" ] || die "PostgreSQL is not installed (deploy/install-deps.sh installs postgresql-15)"

mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
# The database folder is short and outside DIR: the socket path must stay under 108 bytes,
# and when this runs as root the server runs as the postgres user (initdb refuses root),
# which must be able to reach it.
pg=$(mktemp -d /tmp/scanrig-cluster-pg.XXXXXX)
chmod 755 "$pg"
as_postgres=()
if [ "$(id -u)" = 0 ]; then
  chown postgres: "$pg"
  as_postgres=(runuser -u postgres --)
fi
pids=()

stop_all() {
  trap - INT TERM EXIT
  echo "cluster: stopping (workers give their jobs back, front ends drain)"
  # Workers first, so that none is left retrying against front ends that are gone.
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[$i]}" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  (cd / && "${as_postgres[@]}" "$pg_bin/pg_ctl" -D "$pg/data" -m fast -w -s stop >/dev/null 2>&1) || true
  rm -rf "$pg"
  echo "cluster: stopped"
}
trap stop_all EXIT
trap 'exit 0' INT TERM

(cd / && "${as_postgres[@]}" "$pg_bin/initdb" -D "$pg/data" -U scanrig --auth=trust -E UTF8 \
  --locale=C >"$dir/initdb.log" 2>&1) || die "initdb failed: $(cat "$dir/initdb.log")"
(cd / && "${as_postgres[@]}" "$pg_bin/pg_ctl" -D "$pg/data" -l "$pg/postgres.log" -w -t 60 -s \
  -o "-k $pg -c listen_addresses=" start) || die "PostgreSQL did not start: $(cat "$pg/postgres.log")"
ln -sfn "$pg/postgres.log" "$dir/postgres.log"
"$pg_bin/createdb" -h "$pg" -U scanrig scanrig
database="host=$pg user=scanrig dbname=scanrig connect_timeout=5"

token() { od -An -tx1 -N16 /dev/urandom | tr -d ' \n'; }
umask 077
for role in client operator worker; do token >"$dir/$role.token"; done
cat >"$dir/tokens.json" <<EOF
[{"token": "$(cat "$dir/client.token")", "tenant": "local", "role": "client"},
 {"token": "$(cat "$dir/operator.token")", "tenant": "ops", "role": "operator"},
 {"token": "$(cat "$dir/worker.token")", "tenant": "workers", "role": "worker"}]
EOF
umask 022
mkdir -p "$dir/blobs"

for n in 1 2; do
  host=${hosts[$((n - 1))]}
  mkdir -p "$dir/fe$n"
  rm -f "$dir/fe$n/server.addr"
  cat >"$dir/fe$n/config.json" <<EOF
{"listen": "$host:$port",
 "worker_listen": "$host:$((port + 1))",
 "metrics_listen": "$host:$((port + 2))",
 "data_dir": "$dir/fe$n",
 "database": "$database",
 "blob_dir": "$dir/blobs",
 "tokens_file": "$dir/tokens.json",
 "drain_grace_ms": 10000}
EOF
  "$build/server/scanrig-server" --config "$dir/fe$n/config.json" >"$dir/fe$n.log" 2>&1 &
  pids+=($!)
done
# Targets naming both front ends: calls are spread round robin over those that answer.
client_target=ipv4:${hosts[0]}:$port,${hosts[1]}:$port
worker_target=ipv4:${hosts[0]}:$((port + 1)),${hosts[1]}:$((port + 1))
for n in 1 2; do
  for _ in $(seq 600); do
    [ -s "$dir/fe$n/server.addr" ] && break
    kill -0 "${pids[$((n - 1))]}" 2>/dev/null || die "front end $n exited: $(tail -n 5 "$dir/fe$n.log")"
    sleep 0.1
  done
  [ -s "$dir/fe$n/server.addr" ] || die "front end $n did not start: $(tail -n 5 "$dir/fe$n.log")"
done

for ((i = 0; i < workers; i++)); do
  SCANRIG_TOKEN=$(cat "$dir/worker.token") "$build/worker/scanrig-worker" \
    --server "$worker_target" --runner "$build/worker/scanrig-runner" \
    --work-dir "$dir/work/w$i" --worker-id "cluster-$i" \
    --metrics-listen "127.0.0.1:$((worker_metrics_port + i))" "${worker_args[@]}" \
    >"$dir/worker$i.log" 2>&1 &
  pids+=($!)
done

echo "$client_target" >"$dir/server.addr"
cat <<EOF
cluster: PostgreSQL in $pg, front ends on ${hosts[0]}:$port and ${hosts[1]}:$port, $workers worker(s)
  export SCANRIG_SERVER=$client_target SCANRIG_TOKEN=\$(cat $dir/client.token)
  metrics: http://${hosts[0]}:$((port + 2))/metrics http://${hosts[1]}:$((port + 2))/metrics, workers on 127.0.0.1:$worker_metrics_port+
  logs in $dir; Ctrl-C stops everything
EOF
# Wait for a signal; a front end or worker that exits meanwhile is reported, the rest go on.
while [ "${#pids[@]}" -gt 0 ]; do
  gone=
  wait -n -p gone "${pids[@]}" || true
  [ -n "$gone" ] || continue
  echo "cluster: process $gone exited (see the logs in $dir)" >&2
  alive=()
  for pid in "${pids[@]}"; do [ "$pid" = "$gone" ] || alive+=("$pid"); done
  pids=("${alive[@]}")
done
die "every front end and worker exited"
