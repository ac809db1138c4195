# TowFleet on PostgreSQL: the dispatcher, three simulated robots and the dashboard.
#
#   docker compose up --build        (nothing to run before it)
#
# The one-shot `init` service (`towfleet setup`) migrates the database, writes each
# agent's token and the dashboard's read-only (viewer) token into the `credentials`
# volume, and creates the first admin account, `admin`: its password is
# TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD when set (12+ characters), else generated and
# printed once in init's log (`docker compose logs init`). Every later start keeps
# what exists. Then sign in at http://localhost:8080 (dashboard) or with
# POST http://localhost:8000/api/v1/auth/login (API, /docs).
#
# Every service's command is a `towfleet` subcommand (the image's entrypoint) and is
# configured only through environment variables and flags; tests/web/test_compose.py
# checks both against the real commands, and validates the file with docker-compose.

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

  init:
    <<: *towfleet
    restart: "no"
    command: ["setup", "--credentials-dir", "/credentials", "--agents", "tow-01,tow-02,tow-03", "--admin", "admin"]
    environment:
      TOWFLEET_DATABASE_URL: postgresql://towfleet:${POSTGRES_PASSWORD:-towfleet}@postgres:5432/towfleet
      TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD: ${TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD:-}
    volumes:
      - credentials:/credentials
    depends_on:
      postgres:
        condition: service_healthy

  dispatcher:
    <<: *towfleet
    command: ["serve"]
    environment:
      TOWFLEET_HOST: 0.0.0.0
      TOWFLEET_PORT: "8000"
      TOWFLEET_DATABASE_URL: postgresql://towfleet:${POSTGRES_PASSWORD:-towfleet}@postgres:5432/towfleet
      TOWFLEET_LOG_LEVEL: info
      # the dashboard's viewer token may forward each browser's address on sign-in,
      # so failed sign-ins are limited per browser, not for the whole dashboard
      TOWFLEET_TRUSTED_PROXY_TOKENS_FILE: /credentials/dashboard.token
    volumes:
      - credentials:/credentials:ro
    ports:
      - "8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
      init:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz')"]
      interval: 2s
      timeout: 3s
      retries: 30

  agent-1:
    <<: *towfleet
    command: ["agent", "--dispatcher", "http://dispatcher:8000", "--robot-id", "tow-01", "--start", "depot", "--seed", "1"]
    environment:
      TOWFLEET_AGENT_TOKEN_FILE: /credentials/tow-01.token
    volumes:
      - credentials:/credentials:ro
    depends_on:
      dispatcher:
        condition: service_healthy

  agent-2:
    <<: *towfleet
    command: ["agent", "--dispatcher", "http://dispatcher:8000", "--robot-id", "tow-02", "--start", "charger-1", "--seed", "2"]
    environment:
      TOWFLEET_AGENT_TOKEN_FILE: /credentials/tow-02.token
    volumes:
      - credentials:/credentials:ro
    depends_on:
      dispatcher:
        condition: service_healthy

  agent-3:
    <<: *towfleet
    command: ["agent", "--dispatcher", "http://dispatcher:8000", "--robot-id", "tow-03", "--start", "charger-2", "--seed", "3"]
    environment:
      TOWFLEET_AGENT_TOKEN_FILE: /credentials/tow-03.token
    volumes:
      - credentials:/credentials:ro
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
      TOWFLEET_VIEWER_TOKEN_FILE: /credentials/dashboard.token
    volumes:
      - credentials:/credentials:ro
    ports:
      - "8080:8080"
    depends_on:
      dispatcher:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8080/')"]
      interval: 5s
      timeout: 3s
      retries: 30

volumes:
  postgres-data:
  # the agents' and the dashboard's tokens, written by init, read-only elsewhere
  credentials:
