# One image for every TowFleet process: `towfleet serve`, `towfleet agent`,
# `towfleet dashboard` (docker-compose.yml picks the subcommand per service).
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app
COPY pyproject.toml README.md ./
COPY protocol/ protocol/
COPY routing/ routing/
COPY sim/ sim/
COPY robot_agent/ robot_agent/
COPY server/ server/
COPY web/ web/
COPY harness/ harness/
COPY cli/ cli/
COPY maps/ maps/
# Editable, so the commands' default map (maps/demo_hospital.yaml) resolves in /app.
RUN pip install -e . && python -c "import cli.main, server.app, web.app, robot_agent.agent, harness.fleet.sim_floor"

# /credentials belongs to the service user, so a new volume mounted there does too
# (docker-compose.yml's init service writes the token files into it).
RUN useradd --create-home --uid 10001 towfleet \
    && mkdir /credentials && chown towfleet:towfleet /credentials && chmod 700 /credentials
USER towfleet

# The container runs `towfleet <command>`; `docker run IMAGE --help` lists them.
ENTRYPOINT ["towfleet"]
CMD ["--help"]
