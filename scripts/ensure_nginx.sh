#!/usr/bin/env bash
# Make sure Debian's nginx is installed for the tests that put two instances behind it
# (tests/test_serving_cluster.py starts its own nginx, on loopback, with a config of its own;
# nothing here starts or configures a server). Prints the nginx binary's path.
#
# Idempotent: a second call only prints the path. Installing needs root (apt-get). The
# package's own start-up (the Debian service on port 80) is suppressed during the install by
# a temporary policy-rc.d, so nothing listens on a public port.
set -euo pipefail
log() { echo "ensure_nginx: $*" >&2; }

find_nginx() { command -v nginx 2>/dev/null || { [ -x /usr/sbin/nginx ] && echo /usr/sbin/nginx; } || true; }

if [ -z "$(find_nginx)" ]; then
    if [ "$(id -u)" != 0 ]; then log "nginx is not installed and we are not root: apt-get install nginx"; exit 1; fi
    log "installing nginx (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    policy=/usr/sbin/policy-rc.d
    made_policy=""
    if [ ! -e "$policy" ]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod +x "$policy" && made_policy=1
    fi
    trap '[ -n "$made_policy" ] && rm -f "$policy"' EXIT
    apt-get install -y -q nginx-light >/dev/null 2>&1 || apt-get install -y -q nginx >/dev/null 2>&1 \
        || { apt-get update -q >/dev/null && apt-get install -y -q nginx >/dev/null; }
    # a Debian service started anyway (no policy-rc.d honoured): stop it, it is not ours to run
    if [ -f /run/nginx.pid ] && kill -0 "$(cat /run/nginx.pid)" 2>/dev/null; then
        nginx -s quit >/dev/null 2>&1 || true
    fi
fi
NGINX="$(find_nginx)"
[ -n "$NGINX" ] || { log "no nginx binary after the install"; exit 1; }
echo "$NGINX"
