# The front end's configuration (server/config.h; every key is checked at start and by
# `scanrig-server --check-config`). Tokens and the database password are in secret.yaml.
apiVersion: v1
kind: ConfigMap
metadata:
  name: scanrig-config
  namespace: scanrig
data:
  config.json: |
    {"listen": "0.0.0.0:7443",
     "worker_listen": "0.0.0.0:7444",
     "metrics_listen": "0.0.0.0:9464",
     "data_dir": "/var/lib/scanrig",
     "database": "host=postgres.scanrig.svc.cluster.local port=5432 dbname=scanrig user=scanrig connect_timeout=5",
     "blob_store": "postgres",
     "tokens_file": "/etc/scanrig/secret/tokens.json",
     "templates": [{"name": "mannequin", "description": "generated humanoid control model"}],
     "limits": {"max_scan_bytes": 536870912, "max_concurrent_uploads_per_tenant": 4},
     "queue": {"lease_ttl_ms": 60000, "heartbeat_interval_ms": 10000, "sweep_interval_ms": 15000,
               "max_attempts": 3},
     "retention": {"files_ms": 2592000000},
     "drain_grace_ms": 30000}
