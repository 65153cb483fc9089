# Two crirl_server replicas on one PostgreSQL 15 (docs/operations.md):
#   docker compose -f deploy/docker-compose.yml up --build
# gRPC on localhost:50051 and :50052 (either replica serves any call),
# Prometheus metrics inside each container on 127.0.0.1:9464 (to scrape from
# the host, bind 0.0.0.0:9464 and add --metrics-token-file). Scale further with more services
# of the same shape; the database is the only state.
x-crirl: &crirl
  build:
    context: ..
    dockerfile: Dockerfile
  depends_on:
    postgres: {condition: service_healthy}
  command: ["--listen=0.0.0.0:50051",
            "--store=postgresql://crirl:crirl@postgres:5432/crirl",
            "--workers=2", "--lease-seconds=10", "--shutdown-grace-seconds=20",
            "--metrics-listen=127.0.0.1:9464"]
  stop_signal: SIGTERM
  stop_grace_period: 30s
  healthcheck:
    test: ["CMD", "crirl", "list", "--server", "localhost:50051", "--timeout", "5"]
    interval: 30s
    timeout: 10s
    retries: 3
services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: crirl
      POSTGRES_PASSWORD: crirl
      POSTGRES_DB: crirl
    volumes:
      - crirl-pg:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "crirl", "-d", "crirl"]
      interval: 5s
      timeout: 5s
      retries: 10
  crirl-1:
    <<: *crirl
    ports: ["50051:50051", "9464:9464"]
  crirl-2:
    <<: *crirl
    ports: ["50052:50051", "9465:9464"]
volumes:
  crirl-pg:
