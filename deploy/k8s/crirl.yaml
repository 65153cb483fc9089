# crirl_server replicas on PostgreSQL (docs/operations.md, "Replicas on
# PostgreSQL"). Stateless pods: any replica serves any call, claims queued
# jobs from the database (FOR UPDATE SKIP LOCKED) and holds them under a
# lease it renews; when a pod dies its leases expire after --lease-seconds
# and the other pods run those jobs again. Apply after postgres.yaml (or
# point the Secret at your own PostgreSQL 15):
#   kubectl apply -f deploy/k8s/postgres.yaml -f deploy/k8s/crirl.yaml
# The single-replica SQLite variant is crirl-sqlite.yaml.
apiVersion: v1
kind: Secret
metadata:
  name: crirl-store
type: Opaque
stringData:
  # libpq URI of the shared database; replace the password.
  dsn: postgresql://crirl:change-me@crirl-postgres:5432/crirl
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: crirl
spec:
  replicas: 3
  selector:
    matchLabels: {app: crirl}
  strategy:
    # Rolling upgrades: a stopping pod stores its running jobs back as
    # QUEUED, and the others pick them up at once.
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 1, maxSurge: 1}
  template:
    metadata:
      labels: {app: crirl}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # The drain on SIGTERM: health NOT_SERVING, in-flight calls get
      # --shutdown-grace-seconds (20), then running jobs stop at their next
      # progress report (within about a second) and are stored back QUEUED.
      # 30 s = 20 s grace + margin for the job write-back and store close.
      terminationGracePeriodSeconds: 30
      containers:
        - name: crirl
          image: crirl:latest
          env:
            - name: CRIRL_STORE
              valueFrom:
                secretKeyRef: {name: crirl-store, key: dsn}
          # Bearer tokens come from the secret crirl-auth
          # (kubectl create secret generic crirl-auth --from-file=tokens
          #  --from-file=metrics-token), the scrape token too: Prometheus
          # sends it as "authorization: {credentials_file: ...}";
          # two workers x 3 GiB per job stay under the 8Gi limit. TLS is
          # left to the mesh / ingress here: Kubernetes' gRPC probes speak
          # plaintext. To terminate TLS in crirl_server instead, add
          # tls.crt/tls.key to the secret, the flags
          # --tls-cert=/etc/crirl/tls.crt --tls-key=/etc/crirl/tls.key, and
          # switch both probes to tcpSocket: {port: 50051}.
          args: ["--listen=0.0.0.0:50051", "--store=$(CRIRL_STORE)", "--workers=2",
                 "--max-queued-jobs=1000", "--max-dataset-mb=256", "--lease-seconds=10",
                 "--max-job-memory-mb=3072", "--max-attempts=3", "--log-format=json",
                 "--auth-tokens-file=/etc/crirl/tokens",
                 "--shutdown-grace-seconds=20", "--metrics-listen=0.0.0.0:9464",
                 "--metrics-token-file=/etc/crirl/metrics-token"]
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 10
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 10
            periodSeconds: 30
          resources:
            # Two workers each use about one core; a 256 MiB dataset is held
            # once as a message plus the solver's matrices.
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 8Gi}
          volumeMounts:
            - {name: auth, mountPath: /etc/crirl, readOnly: true}
      volumes:
        - name: auth
          secret:
            secretName: crirl-auth
---
apiVersion: v1
kind: Service
metadata:
  name: crirl
spec:
  selector: {app: crirl}
  ports:
    - {name: grpc, port: 50051, targetPort: 50051}
    - {name: metrics, port: 9464, targetPort: 9464}
