# One node (SQLite in a volume), http://127.0.0.1:8080:
#   docker compose -f docker/compose.yaml up --build
# Scaled out (README "Scaling out"): PostgreSQL, node1 (API and jobs, http://127.0.0.1:8081) and
# node2 (jobs only); more workers: copy node2 with another --node-id.
#   docker compose -f docker/compose.yaml --profile scaled up --build postgres node1 node2
services:
  polymorphd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: polymorph:local
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - polymorph-data:/data
    restart: unless-stopped

  postgres:
    profiles: [scaled]
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: polymorph
      POSTGRES_PASSWORD: polymorph   # change it for anything but a trial
      POSTGRES_DB: polymorph
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U polymorph -d polymorph"]
      interval: 2s
      timeout: 3s
      retries: 30
    restart: unless-stopped

  node1:
    profiles: [scaled]
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: polymorph:local
    depends_on:
      postgres:
        condition: service_healthy
    environment:
      POLYMORPH_DATABASE_URL: postgresql://polymorph:polymorph@postgres:5432/polymorph
    command: ["--node-id", "node1"]   # --role all: the API, the page and jobs
    ports:
      - "127.0.0.1:8081:8080"
    volumes:
      - node1-cache:/data               # this node's blob cache
    restart: unless-stopped

  node2:
    profiles: [scaled]
    image: polymorph:local
    depends_on:
      postgres:
        condition: service_healthy
      node1:
        condition: service_started      # built by node1
    environment:
      POLYMORPH_DATABASE_URL: postgresql://polymorph:polymorph@postgres:5432/polymorph
    command: ["--node-id", "node2", "--role", "worker"]   # jobs only; /healthz for the health check
    volumes:
      - node2-cache:/data
    restart: unless-stopped

volumes:
  polymorph-data:
  postgres-data:
  node1-cache:
  node2-cache:
