# Example PostgreSQL 15 for crirl (one pod, a 20 Gi volume). For production
# prefer a managed PostgreSQL or an operator with replication and backups;
# crirl only needs the DSN in the crirl-store Secret (crirl.yaml).
apiVersion: v1
kind: Secret
metadata:
  name: crirl-postgres
type: Opaque
stringData:
  password: change-me
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: crirl-postgres
spec:
  serviceName: crirl-postgres
  replicas: 1
  selector:
    matchLabels: {app: crirl-postgres}
  template:
    metadata:
      labels: {app: crirl-postgres}
    spec:
      terminationGracePeriodSeconds: 60
      containers:
        - name: postgres
          image: postgres:15
          env:
            - {name: POSTGRES_USER, value: crirl}
            - {name: POSTGRES_DB, value: crirl}
            - name: POSTGRES_PASSWORD
              valueFrom:
                secretKeyRef: {name: crirl-postgres, key: password}
            - {name: PGDATA, value: /var/lib/postgresql/data/pgdata}
          ports:
            - {name: postgres, containerPort: 5432}
          readinessProbe:
            exec: {command: ["pg_isready", "-U", "crirl", "-d", "crirl"]}
            periodSeconds: 10
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /var/lib/postgresql/data}
  volumeClaimTemplates:
    - metadata: {name: data}
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests: {storage: 20Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: crirl-postgres
spec:
  selector: {app: crirl-postgres}
  ports:
    - {name: postgres, port: 5432, targetPort: 5432}
