# docker compose -f docker/compose.yaml up --build
services:
  polymorphd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - polymorph-data:/data
    restart: unless-stopped
volumes:
  polymorph-data:
