# Three replicas of the service on one PostgreSQL, behind nginx.
#   head -c 32 /dev/urandom | base64 > deploy/aerotether-token   # the bearer token (one line)
#   echo "AEROTETHER_DB_PASSWORD=$(head -c 24 /dev/urandom | base64 | tr -d /+=)" > deploy/.env
#   docker compose -f deploy/compose.yaml up --build
# Clients talk to nginx on 127.0.0.1:8080 (published on loopback only: put a TLS proxy in
# front for other machines and add its name with --allowed-hosts). Any replica answers any
# request: runs, events, results and trajectories live in PostgreSQL; each replica keeps
# only a cache (trajectory copies, rendered PNGs) in its own throwaway volume. A replica
# that dies loses its runs to the others when their lease (--lease, 15 s) runs out.
# The containers listen on all their interfaces, so the service requires the token for
# writes (it refuses to start without one). docs/operations.md: backups, what is durable.
name: aerotether
services:
  postgres:
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: aerotether
      POSTGRES_DB: aerotether
      POSTGRES_PASSWORD: ${AEROTETHER_DB_PASSWORD:?set AEROTETHER_DB_PASSWORD in deploy/.env}
    volumes:
      - pg-data:/var/lib/postgresql/data
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "aerotether", "-d", "aerotether"]
      interval: 5s
      timeout: 3s
      retries: 10
  aerotether:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: aerotether:latest
    deploy:
      replicas: 3
    environment:
      # the replica id defaults to the container's host name (unique per replica)
      AEROTETHER_STORE: postgresql://aerotether:${AEROTETHER_DB_PASSWORD}@postgres:5432/aerotether
    depends_on:
      postgres:
        condition: service_healthy
    secrets:
      - aerotether_token
    tmpfs:
      - /var/lib/aerotether:size=2g,uid=999,gid=999
    command: ["--workers", "2", "--queue", "256", "--retention-days", "30",
              "--allowed-hosts", "aerotether,localhost"]
    restart: unless-stopped
    stop_grace_period: 30s
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/readyz"]
      interval: 10s
      timeout: 3s
      retries: 3
  nginx:
    image: nginx:1.22
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    depends_on:
      - aerotether
    restart: unless-stopped
volumes:
  pg-data: {}
secrets:
  aerotether_token:
    file: ./aerotether-token
