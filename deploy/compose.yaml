# head -c 32 /dev/urandom | base64 > deploy/aerotether-token   # the bearer token (one line)
# docker compose -f deploy/compose.yaml up --build
# The container listens on all its interfaces, so the service requires the token for
# writes (it refuses to start without one); the port is published on loopback only:
# put a TLS proxy in front for other machines, and add its name with --allowed-hosts.
# One replica: the embedded SQLite store is per volume. Several replicas sharing one
# queue need the PostgreSQL store (planned behind server/store.h); until then scale
# by running independent instances, each with its own volume.
name: aerotether
services:
  aerotether:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: aerotether:latest
    ports:
      - "127.0.0.1:8080:8080"
    secrets:
      - aerotether_token
    volumes:
      - aerotether-data:/var/lib/aerotether
    command: ["--workers", "2", "--queue", "64", "--retention-days", "30"]
    restart: unless-stopped
    stop_grace_period: 30s
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/readyz"]
      interval: 10s
      timeout: 3s
      retries: 3
volumes:
  aerotether-data: {}
secrets:
  aerotether_token:
    file: ./aerotether-token
