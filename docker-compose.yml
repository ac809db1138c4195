# TowFleet on PostgreSQL: the dispatcher, three simulated robots and the dashboard.
#
#   1. docker/make-env.sh   (once: writes .env with a bootstrap admin token and one
#                            agent token per robot, created in the compose database)
#   2. docker compose up --build
#   3. create the people's accounts, e.g.
#        docker compose run --rm dispatcher users create alice --role admin --password-stdin
#   4. open http://localhost:8080 (dashboard: sign in there), http://localhost:8000/docs
#      (API); the bootstrap admin token in .env is the API's bearer token
#
# Every service's command is a `towfleet` subcommand (the image's entrypoint) and is
# configured only through environment variables and flags; tests/web/test_compose.py
# checks both against the real commands.

x-towfleet: &towfleet
  build: .
  image: towfleet:latest
  restart: unless-stopped

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: towfleet
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-towfleet}
      POSTGRES_DB: towfleet
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "towfleet", "-d", "towfleet"]
      interval: 2s
      timeout: 3s
      retries: 30

  dispatcher:
    <<: *towfleet
    command: ["serve"]
    environment:
      TOWFLEET_HOST: 0.0.0.0
      TOWFLEET_PORT: "8000"
      TOWFLEET_DATABASE_URL: postgresql://towfleet:${POSTGRES_PASSWORD:-towfleet}@postgres:5432/towfleet
      TOWFLEET_BOOTSTRAP_ADMIN_TOKEN: ${TOWFLEET_BOOTSTRAP_ADMIN_TOKEN:-}
      TOWFLEET_LOG_LEVEL: info
    ports:
      - "8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz')"]
      interval: 2s
      timeout: 3s
      retries: 30

  agent-1:
    <<: *towfleet
    command: ["agent", "--dispatcher", "http://dispatcher:8000", "--robot-id", "tow-01", "--start", "depot", "--seed", "1"]
    environment:
      TOWFLEET_AGENT_TOKEN: ${TOWFLEET_AGENT_TOKEN_TOW_01:-}
    depends_on:
      dispatcher:
        condition: service_healthy

  agent-2:
    <<: *towfleet
    command: ["agent", "--dispatcher", "http://dispatcher:8000", "--robot-id", "tow-02", "--start", "charger-1", "--seed", "2"]
    environment:
      TOWFLEET_AGENT_TOKEN: ${TOWFLEET_AGENT_TOKEN_TOW_02:-}
    depends_on:
      dispatcher:
        condition: service_healthy

  agent-3:
    <<: *towfleet
    command: ["agent", "--dispatcher", "http://dispatcher:8000", "--robot-id", "tow-03", "--start", "charger-2", "--seed", "3"]
    environment:
      TOWFLEET_AGENT_TOKEN: ${TOWFLEET_AGENT_TOKEN_TOW_03:-}
    depends_on:
      dispatcher:
        condition: service_healthy

  dashboard:
    <<: *towfleet
    command: ["dashboard"]
    environment:
      TOWFLEET_API_URL: http://dispatcher:8000
      TOWFLEET_DASHBOARD_HOST: 0.0.0.0
      TOWFLEET_DASHBOARD_PORT: "8080"
      # read-only, for the shared floor; every person signs in on the page
      TOWFLEET_VIEWER_TOKEN: ${TOWFLEET_VIEWER_TOKEN:-}
    ports:
      - "8080:8080"
    depends_on:
      dispatcher:
        condition: service_healthy

volumes:
  postgres-data:
