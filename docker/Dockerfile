# polymorphd in a container, built the same way scripts/serve builds it.
#   docker build -f docker/Dockerfile -t polymorph .
#   docker run -p 127.0.0.1:8080:8080 -v polymorph-data:/data polymorph
#   (several nodes on PostgreSQL: docker/compose.yaml, profile scaled)
# Stage 1 installs the same Debian packages as scripts/test (scripts/deps) and builds Release;
# stage 2 builds the web client with Node 20; stage 3 keeps only polymorphd, the CLI, the client
# and runtime libraries.

FROM debian:bookworm AS build
WORKDIR /src
COPY scripts/deps scripts/deps
RUN POLYMORPH_DEPS_BUILD_ONLY=1 scripts/deps && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake --preset release -DPOLYMORPH_BUILD_TESTS=OFF \
 && cmake --build --preset release -j"$(nproc)" --target polymorphd polymorph

# The client needs Node.js >= 20.19 (Vite 8); bookworm's own nodejs is 18, so the client is
# built in the Node 20 image on the same Debian release (the build machines run Node 20 too).
FROM node:20-bookworm-slim AS client
WORKDIR /src/web_client
COPY web_client/package.json web_client/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY web_client/ ./
RUN npm run build

FROM debian:bookworm-slim AS runtime
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libdraco7 libsqlite3-0 libpq5 libgmp10 libmpfr6 libstdc++6 curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin polymorph \
 && mkdir -p /data /srv/polymorph && chown polymorph /data
COPY --from=build /src/build/release/server/polymorphd /usr/local/bin/polymorphd
COPY --from=build /src/build/release/cli/polymorph /usr/local/bin/polymorph
COPY --from=client /src/web_client/dist /srv/polymorph/web
COPY --from=build /src/examples /srv/polymorph/examples
USER polymorph
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s --start-period=10s \
  CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
# Inside the container the service listens on all interfaces so the published port reaches it;
# compose publishes it on the host's loopback only.
ENTRYPOINT ["polymorphd", "--bind", "0.0.0.0", "--port", "8080", "--data-dir", "/data", \
            "--static-dir", "/srv/polymorph/web"]
