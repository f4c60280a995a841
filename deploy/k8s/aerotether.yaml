# N replicas of the service on one PostgreSQL (deploy/k8s/postgres.yaml, or your own).
#   kubectl create secret generic aerotether-token \
#     --from-literal=aerotether_token="$(head -c 32 /dev/urandom | base64)"
#   PW="$(head -c 24 /dev/urandom | base64 | tr -d /+=)"
#   kubectl create secret generic aerotether-db --from-literal=password="$PW" \
#     --from-literal=url="postgresql://aerotether:$PW@aerotether-postgres:5432/aerotether"
#   kubectl apply -f deploy/k8s/postgres.yaml -f deploy/k8s/aerotether.yaml
# An external database instead: put its URL in the aerotether-db secret's "url" and skip
# postgres.yaml. Any replica answers any request (runs, events, results and trajectories are
# in PostgreSQL); a pod keeps only a cache in its emptyDir. The replica id is the pod name.
# A pod that is killed loses its runs to the others when their lease (--lease, 15 s) runs
# out; a pod that is stopped (SIGTERM: drain, rolling update) hands them back at once.
# The pods listen on all their interfaces, so the service requires the token (mounted at
# /run/secrets/aerotether_token; it refuses to start without one). Set the names clients
# use in --allowed-hosts (the Service name below; add your Ingress host).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: aerotether
  labels: {app: aerotether}
spec:
  replicas: 3
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 1, maxSurge: 1}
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
          args: ["--workers", "2", "--queue", "256", "--retention-days", "30",
                 "--allowed-hosts", "aerotether,aerotether.default.svc.cluster.local"]
          env:
            - name: AEROTETHER_STORE
              valueFrom:
                secretKeyRef: {name: aerotether-db, key: url}
          ports:
            - {name: http, containerPort: 8080}
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {memory: 4Gi}
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            failureThreshold: 3
          volumeMounts:
            - {name: cache, mountPath: /var/lib/aerotether}
            - {name: token, mountPath: /run/secrets, readOnly: true}
      volumes:
        - name: cache
          emptyDir: {sizeLimit: 4Gi}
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
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: aerotether
spec:
  minAvailable: 2
  selector:
    matchLabels: {app: aerotether}
