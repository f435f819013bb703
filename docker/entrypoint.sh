#!/bin/sh
# The image's entrypoint: it serves the rig to the network (--host 0.0.0.0), so it refuses to
# start without an operator token. (`gyre serve` alone would generate one and print it in a log
# that nobody may read; here the token must be chosen and known: GYRE_TOKEN in docker/.env.)
set -eu
token="$(printf '%s' "${GYRE_TOKEN:-}" | tr -d '[:space:]')"
if [ -z "$token" ]; then
    echo "gyre: GYRE_TOKEN is not set; refusing to start. Put GYRE_TOKEN=<a long random" \
        "secret> in docker/.env (e.g. from: python3 -c 'import secrets; print(secrets.token_urlsafe(32))')." >&2
    exit 64
fi
# compose passes optional settings as empty strings; an empty token is refused, so drop them
[ -n "${GYRE_VIEWER_TOKEN:-}" ] || unset GYRE_VIEWER_TOKEN
exec "$@"
