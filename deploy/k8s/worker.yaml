# The workers: one job at a time each, scaled by KEDA on the queue's depth in PostgreSQL.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: scanrig-worker
  namespace: scanrig
  labels: {app.kubernetes.io/name: scanrig-worker}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: scanrig-worker}
  template:
    metadata:
      labels: {app.kubernetes.io/name: scanrig-worker}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9465"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM: the job runner is stopped (2 s) and the attempt given back with Fail (retried
      # up to 5 times, 10 s each), so another worker takes it at once instead of after the
      # lease expires.
      terminationGracePeriodSeconds: 60
      containers:
        - name: worker
          image: scanrig:latest
          command: ["/usr/local/bin/scanrig-worker"]
          args:
            - --server
            - dns:///scanrig-frontend-workers.scanrig.svc.cluster.local:7444
            - --work-dir
            - /var/lib/scanrig-worker
            - --metrics-listen
            - 0.0.0.0:9465
            - --max-memory-mb
            - "6144"
            - --max-wall-seconds
            - "3600"
            - --log-level
            - info
          env:
            - name: SCANRIG_TOKEN
              valueFrom:
                secretKeyRef: {name: scanrig-secrets, key: worker-token}
          ports:
            - {name: metrics, containerPort: 9465}
          livenessProbe:
            httpGet: {path: /metrics, port: metrics}
            periodSeconds: 30
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {memory: 8Gi}
          volumeMounts:
            - {name: work, mountPath: /var/lib/scanrig-worker}
      volumes:
        - name: work
          emptyDir: {sizeLimit: 20Gi}
---
# At most one worker at a time is evicted by a voluntary disruption; its job is given back.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: scanrig-worker
  namespace: scanrig
spec:
  maxUnavailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: scanrig-worker}
---
apiVersion: keda.sh/v1alpha1
kind: TriggerAuthentication
metadata:
  name: scanrig-postgres
  namespace: scanrig
spec:
  secretTargetRef:
    - {parameter: password, name: scanrig-secrets, key: pg-password}
---
# One worker per job that is queued or running (the jobs table of server/pg_job_store.cpp:
# state 1 QUEUED, 2 RUNNING; each count is served by its partial index), between 1 and 16.
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: scanrig-worker
  namespace: scanrig
spec:
  scaleTargetRef:
    name: scanrig-worker
  minReplicaCount: 1
  maxReplicaCount: 16
  pollingInterval: 15
  # A worker whose job ended waits this long before the scale-down, so a burst that arrives
  # job by job does not churn pods.
  cooldownPeriod: 300
  triggers:
    - type: postgresql
      authenticationRef:
        name: scanrig-postgres
      metadata:
        host: postgres.scanrig.svc.cluster.local
        port: "5432"
        userName: scanrig
        dbName: scanrig
        sslmode: prefer
        query: "SELECT (SELECT COUNT(*) FROM jobs WHERE state = 1) + (SELECT COUNT(*) FROM jobs WHERE state = 2)"
        targetQueryValue: "1"
        activationTargetQueryValue: "0"
