# aerotether: build and run the service in a Debian 12 image.
#   docker build -f deploy/Dockerfile -t aerotether .
#   head -c 32 /dev/urandom | base64 > aerotether-token    # the bearer token, one line
#   docker run -p 127.0.0.1:8080:8080 -v aerotether-data:/var/lib/aerotether \
#     -v "$PWD/aerotether-token:/run/secrets/aerotether_token:ro" aerotether
# The service listens on all interfaces of the container, so it requires the token
# (--token-file; it refuses to start without one): clients send
# "Authorization: Bearer <token>" for writes (docs/operations.md, security model).
# The embedded SQLite store lives in the volume: one replica per volume.
FROM debian:12-slim AS build
RUN apt-get update && apt-get install -y --no-install-recommends \
      build-essential pkg-config libcjson-dev libcmocka-dev libmicrohttpd-dev \
      libsqlite3-dev libcurl4-openssl-dev libosmesa6-dev libpng-dev libfreetype-dev \
      liblapacke-dev nettle-dev zlib1g-dev libpq-dev fonts-dejavu-core \
    && rm -rf /var/lib/apt/lists/*
# the version shown by --version, /healthz and the images (no git in this stage):
#   docker build --build-arg VERSION="$(git describe --always --dirty)" ...
ARG VERSION=unknown
WORKDIR /src
COPY . .
RUN make clean && make -j"$(nproc)" all VERSION="$VERSION"

FROM debian:12-slim
# libosmesa6 is not linked but dlopened by the first render (render/gl_osmesa.c)
RUN apt-get update && apt-get install -y --no-install-recommends \
      libcjson1 libmicrohttpd12 libsqlite3-0 libosmesa6 libpng16-16 libfreetype6 \
      liblapacke libnettle8 zlib1g libpq5 fonts-dejavu-core curl ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --home-dir /var/lib/aerotether --create-home aerotether
COPY --from=build /src/build/aerotether /usr/local/bin/aerotether
COPY --from=build /src/api /usr/share/aerotether/api
COPY --from=build /src/static /usr/share/aerotether/static
USER aerotether
WORKDIR /var/lib/aerotether
# Mesa's shader cache (first render per worker otherwise recompiles: about 0.7 s)
ENV MESA_SHADER_CACHE_DIR=/var/lib/aerotether/mesa-cache
EXPOSE 8080
VOLUME ["/var/lib/aerotether"]
HEALTHCHECK --interval=10s --timeout=3s --retries=3 CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/aerotether", "serve", "--bind", "0.0.0.0", "--port", "8080", \
            "--token-file", "/run/secrets/aerotether_token", \
            "--data", "/var/lib/aerotether", "--api-dir", "/usr/share/aerotether/api", \
            "--static-dir", "/usr/share/aerotether/static"]
CMD ["--workers", "2", "--queue", "64"]
