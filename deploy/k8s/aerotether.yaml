# kubectl create secret generic aerotether-token \
#   --from-literal=aerotether_token="$(head -c 32 /dev/urandom | base64)"
# kubectl apply -f deploy/k8s/aerotether.yaml
# The pod listens on all its interfaces, so the service requires the token (mounted at
# /run/secrets/aerotether_token; it refuses to start without one). Set the names clients
# use in --allowed-hosts (the Service name below; add your Ingress host).
# One replica with a persistent volume: the embedded SQLite store is single-writer.
# (Several replicas need the PostgreSQL store, planned behind server/store.h.)
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: aerotether-data
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: aerotether
  labels: {app: aerotether}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app: aerotether}
  template:
    metadata:
      labels: {app: aerotether}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        fsGroup: 999
      terminationGracePeriodSeconds: 30
      containers:
        - name: aerotether
          image: aerotether:latest
          imagePullPolicy: IfNotPresent
          args: ["--workers", "2", "--queue", "64", "--retention-days", "30",
                 "--allowed-hosts", "aerotether,aerotether.default.svc.cluster.local"]
          ports:
            - {name: http, containerPort: 8080}
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {memory: 4Gi}
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
          volumeMounts:
            - {name: data, mountPath: /var/lib/aerotether}
            - {name: token, mountPath: /run/secrets, readOnly: true}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: aerotether-data}
        - name: token
          secret: {secretName: aerotether-token}
---
apiVersion: v1
kind: Service
metadata:
  name: aerotether
spec:
  selector: {app: aerotether}
  ports:
    - {name: http, port: 80, targetPort: http}
