# Single-replica deployment on the embedded SQLite store (one writer).
# Multi-replica needs the PostgreSQL JobStore (server/jobs/job_store.h).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: crirl-data
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 10Gi
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: crirl
spec:
  serviceName: crirl
  replicas: 1
  selector:
    matchLabels: {app: crirl}
  template:
    metadata:
      labels: {app: crirl}
    spec:
      terminationGracePeriodSeconds: 30
      containers:
        - name: crirl
          image: crirl:latest
          # Tokens and the TLS pair come from the secret below
          # (kubectl create secret generic crirl-auth --from-file=tokens
          #  --from-file=tls.crt --from-file=tls.key); two workers x 3 GiB
          # per job stay under the 8Gi limit; the grace is below the pod's 30 s.
          args: ["--listen=0.0.0.0:50051", "--store=/var/lib/crirl/crirl.db", "--workers=2",
                 "--max_queued_jobs=1000", "--max_dataset_mb=256", "--max_job_memory_mb=3072",
                 "--max_attempts=3", "--shutdown_grace_seconds=25", "--log_format=json",
                 "--auth_tokens_file=/etc/crirl/tokens",
                 "--tls_cert=/etc/crirl/tls.crt", "--tls_key=/etc/crirl/tls.key"]
          ports:
            - {name: grpc, containerPort: 50051}
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 10
          livenessProbe:
            grpc: {port: 50051}
            periodSeconds: 30
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 8Gi}
          volumeMounts:
            - {name: data, mountPath: /var/lib/crirl}
            - {name: auth, mountPath: /etc/crirl, readOnly: true}
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: crirl-data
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
