#!/bin/sh
# Writes .env for docker-compose.yml: a random bootstrap admin token, a viewer token
# for the dashboard, then one agent token per robot, created by `towfleet tokens
# create` in the compose database.
# Run from the repository root, once (it refuses to overwrite an existing .env).
set -eu
[ -e .env ] && { echo "docker/make-env.sh: .env exists; remove it to start over" >&2; exit 1; }
admin=$(python3 -c 'import secrets; print(secrets.token_urlsafe(32))')
umask 077
printf 'TOWFLEET_BOOTSTRAP_ADMIN_TOKEN=%s\n' "$admin" > .env
docker compose build dispatcher
docker compose up -d postgres
# the dashboard's read-only credential for the shared floor (people sign in on the page)
viewer=$(docker compose run --rm dispatcher tokens create --role viewer --label dashboard | tail -n 1 | awk '{print $NF}')
printf 'TOWFLEET_VIEWER_TOKEN=%s\n' "$viewer" >> .env
for robot in tow-01 tow-02 tow-03; do
    # the image's entrypoint is `towfleet`; the token is the last word of the output
    token=$(docker compose run --rm dispatcher tokens create --role agent --robot "$robot" --label compose | tail -n 1 | awk '{print $NF}')
    name=$(echo "$robot" | tr 'a-z-' 'A-Z_')
    printf 'TOWFLEET_AGENT_TOKEN_%s=%s\n' "$name" "$token" >> .env
done
echo "docker/make-env.sh: wrote .env; now run: docker compose up --build" >&2
