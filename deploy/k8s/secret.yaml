# Tokens and the database password. The values here are placeholders: replace every one
# (openssl rand -hex 16) before applying, or make the Secret from files:
#   kubectl -n scanrig create secret generic scanrig-secrets --from-file=tokens.json \
#     --from-literal=worker-token=... --from-literal=pg-password=...
# tokens.json is the config's token array (server/config.h); worker-token must be the worker
# entry's token; pg-password is read by libpq as PGPASSWORD and by the KEDA scaler.
apiVersion: v1
kind: Secret
metadata:
  name: scanrig-secrets
  namespace: scanrig
type: Opaque
stringData:
  tokens.json: |
    [{"token": "replace-client-token-0001", "tenant": "booth-1", "role": "client"},
     {"token": "replace-operator-token-01", "tenant": "ops", "role": "operator"},
     {"token": "replace-worker-token-0001", "tenant": "workers", "role": "worker"}]
  worker-token: replace-worker-token-0001
  pg-password: replace-pg-password
