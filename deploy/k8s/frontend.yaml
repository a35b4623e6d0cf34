# The front ends: any number of replicas share the PostgreSQL queue and its blobs
# (blob_store "postgres" in config.yaml), so a pod needs no shared volume.
# Clients and workers reach them through headless services, so that their round-robin
# channels see every pod's address (dns:///...) rather than one virtual IP.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: scanrig-frontend
  namespace: scanrig
  labels: {app.kubernetes.io/name: scanrig-frontend}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: scanrig-frontend}
  strategy:
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: scanrig-frontend}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # grpc probes need Kubernetes 1.24 or later (GA in 1.27); they speak plaintext, as the
      # config does inside the cluster.
      # SIGTERM drains: NOT_SERVING at once, in-flight calls get drain_grace_ms (30 s in
      # config.yaml), then the process exits. The grace period covers that and a margin.
      terminationGracePeriodSeconds: 45
      containers:
        - name: frontend
          image: scanrig:latest
          command: ["/usr/local/bin/scanrig-server"]
          args: ["--config", "/etc/scanrig/config/config.json", "--log-level", "info"]
          ports:
            - {name: clients, containerPort: 7443}
            - {name: workers, containerPort: 7444}
            - {name: metrics, containerPort: 9464}
          env:
            - name: PGPASSWORD
              valueFrom:
                secretKeyRef: {name: scanrig-secrets, key: pg-password}
          # grpc.health.v1: service "" follows the job store (NOT_SERVING while PostgreSQL
          # does not answer, and from the start of a drain), so a pod that cannot serve gets
          # no calls; "liveness" stays SERVING while the process serves, so a database
          # outage does not restart every front end.
          readinessProbe:
            grpc: {port: 7443}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 7443, service: liveness}
            periodSeconds: 10
            failureThreshold: 3
          startupProbe:
            grpc: {port: 7443, service: liveness}
            periodSeconds: 2
            failureThreshold: 60
          resources:
            requests: {cpu: 500m, memory: 512Mi}
            limits: {memory: 2Gi}
          volumeMounts:
            # Side by side, not nested: a mount inside a read-only ConfigMap volume may fail.
            - {name: config, mountPath: /etc/scanrig/config, readOnly: true}
            - {name: secret, mountPath: /etc/scanrig/secret, readOnly: true}
            - {name: data, mountPath: /var/lib/scanrig}
      volumes:
        - name: config
          configMap: {name: scanrig-config}
        - name: secret
          secret: {secretName: scanrig-secrets, items: [{key: tokens.json, path: tokens.json}]}
        - name: data
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: scanrig-frontend
  namespace: scanrig
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: scanrig-frontend}
  ports:
    - {name: clients, port: 7443, targetPort: clients}
---
apiVersion: v1
kind: Service
metadata:
  name: scanrig-frontend-workers
  namespace: scanrig
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: scanrig-frontend}
  ports:
    - {name: workers, port: 7444, targetPort: workers}
---
# Voluntary disruptions (node drains, upgrades) leave at least one front end serving.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: scanrig-frontend
  namespace: scanrig
spec:
  minAvailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: scanrig-frontend}
