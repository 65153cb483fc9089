# docker compose -f deploy/docker-compose.yml up --build
services:
  crirl:
    build:
      context: ..
      dockerfile: Dockerfile
    ports:
      - "50051:50051"
    volumes:
      - crirl-data:/var/lib/crirl
    stop_signal: SIGTERM
    stop_grace_period: 30s
    healthcheck:
      # grpc.health.v1 is served; this checks the port with the bundled CLI.
      test: ["CMD", "crirl", "list", "--server", "localhost:50051", "--timeout", "5"]
      interval: 30s
      timeout: 10s
      retries: 3
volumes:
  crirl-data:
