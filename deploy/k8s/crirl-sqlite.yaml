# Single-replica deployment on the embedded SQLite store (one writer). For
# several replicas use crirl.yaml (PostgreSQL).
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
          args: ["--listen=0.0.0.0:50051", "--store=/var/lib/crirl/crirl.db", "--workers=2",
                 "--max-queued-jobs=1000", "--max-dataset-mb=256"]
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
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: crirl-data
---
apiVersion: v1
kind: Service
metadata:
  name: crirl
spec:
  selector: {app: crirl}
  ports:
    - {name: grpc, port: 50051, targetPort: 50051}
