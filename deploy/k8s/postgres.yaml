# PostgreSQL 15 for the replicas (deploy/k8s/aerotether.yaml): one StatefulSet pod with a
# persistent volume; the password comes from the aerotether-db secret (see aerotether.yaml).
# Back it up with pg_dump (docs/operations.md); for high availability use a managed
# PostgreSQL or an operator instead, and put its URL in the secret.
apiVersion: v1
kind: Service
metadata:
  name: aerotether-postgres
spec:
  clusterIP: None
  selector: {app: aerotether-postgres}
  ports:
    - {name: postgres, port: 5432, targetPort: postgres}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: aerotether-postgres
  labels: {app: aerotether-postgres}
spec:
  serviceName: aerotether-postgres
  replicas: 1
  selector:
    matchLabels: {app: aerotether-postgres}
  template:
    metadata:
      labels: {app: aerotether-postgres}
    spec:
      securityContext:
        fsGroup: 999
      terminationGracePeriodSeconds: 60
      containers:
        - name: postgres
          image: postgres:15-bookworm
          env:
            - {name: POSTGRES_USER, value: aerotether}
            - {name: POSTGRES_DB, value: aerotether}
            - name: POSTGRES_PASSWORD
              valueFrom:
                secretKeyRef: {name: aerotether-db, key: password}
            - {name: PGDATA, value: /var/lib/postgresql/data/pgdata}
          ports:
            - {name: postgres, containerPort: 5432}
          resources:
            requests: {cpu: 500m, memory: 512Mi}
            limits: {memory: 2Gi}
          readinessProbe:
            exec: {command: ["pg_isready", "-U", "aerotether", "-d", "aerotether"]}
            periodSeconds: 5
          livenessProbe:
            exec: {command: ["pg_isready", "-U", "aerotether", "-d", "aerotether"]}
            periodSeconds: 20
            failureThreshold: 6
          volumeMounts:
            - {name: pg-data, mountPath: /var/lib/postgresql/data}
  volumeClaimTemplates:
    - metadata:
        name: pg-data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
