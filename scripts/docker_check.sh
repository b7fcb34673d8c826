#!/usr/bin/env bash
# Prove the container: build the image, run it, check health, a plan, a restart that keeps the
# data volume, and that it runs as a non-root user. `make docker` runs this (not `make test`:
# the first run takes several minutes).
#
# Base image: $CAMTRACK_BASE_IMAGE if set; else python:3.11-slim when a registry answers; else a
# Debian bookworm base made here with debootstrap (Debian's mirror, as apt uses it) and imported
# as camtrack-base:bookworm (kept for the next run). Installs Debian's docker.io and debootstrap
# when missing and starts dockerd when none runs (and stops it again afterwards). Everything it
# starts listens on 127.0.0.1 only. Exit code 0 only when every check passed.
set -euo pipefail
cd "$(dirname "$0")/.."
T0=$(date +%s)
WORK="${CAMTRACK_DOCKER_WORK:-/tmp/camtrack-docker}"
IMAGE="${CAMTRACK_IMAGE:-camtrack:check}"
NAME="camtrack-check-$$"
VOLUME="camtrack-check-data-$$"
PORT="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
# pins the image needs that pyproject.toml may not list yet (empty once it does)
EXTRA_PIP="${CAMTRACK_EXTRA_PIP-}"
if [ -z "${CAMTRACK_EXTRA_PIP+x}" ]; then
    for pin in fastapi-offline==1.7.7 prometheus-client==0.26.0; do
        grep -q "\"${pin}\"" pyproject.toml || EXTRA_PIP="$EXTRA_PIP $pin"
    done
fi
log() { echo "docker_check [$(( $(date +%s) - T0 )) s]: $*" >&2; }
fail() { log "FAILED: $*"; exit 1; }
export DEBIAN_FRONTEND=noninteractive DOCKER_BUILDKIT=0

need() { command -v "$1" >/dev/null 2>&1 || { log "installing $2"; apt-get install -y -q "$2" >/dev/null 2>&1 \
    || { apt-get update -q >/dev/null && apt-get install -y -q "$2" >/dev/null; }; }; }
need dockerd docker.io
need docker docker.io

STARTED_DOCKERD=""
if ! docker info >/dev/null 2>&1; then
    log "starting dockerd"
    mkdir -p "$WORK"
    dockerd >"$WORK/dockerd.log" 2>&1 &
    STARTED_DOCKERD=$!
    for _ in $(seq 1 60); do docker info >/dev/null 2>&1 && break; sleep 0.5; done
    docker info >/dev/null 2>&1 || fail "dockerd did not start: $(tail -5 "$WORK/dockerd.log")"
fi

cleanup() {
    docker rm -f "$NAME" >/dev/null 2>&1 || true
    docker volume rm -f "$VOLUME" >/dev/null 2>&1 || true
    if [ -n "$STARTED_DOCKERD" ]; then kill "$STARTED_DOCKERD" 2>/dev/null || true; wait "$STARTED_DOCKERD" 2>/dev/null || true; fi
}
trap cleanup EXIT

base_image() {
    if [ -n "${CAMTRACK_BASE_IMAGE:-}" ]; then echo "$CAMTRACK_BASE_IMAGE"; return; fi
    if docker image inspect python:3.11-slim >/dev/null 2>&1 || timeout 60 docker pull -q python:3.11-slim >/dev/null 2>&1; then
        echo python:3.11-slim; return
    fi
    if ! docker image inspect camtrack-base:bookworm >/dev/null 2>&1; then
        need debootstrap debootstrap
        local mirror root
        mirror="$(grep -h -m1 -oE '^URIs: *[^ ]+' /etc/apt/sources.list.d/debian.sources 2>/dev/null | awk '{print $2}')"
        mirror="${mirror:-http://deb.debian.org/debian}"
        root="$WORK/rootfs"
        log "no registry: making a Debian bookworm base with debootstrap from $mirror"
        rm -rf "$root" && mkdir -p "$root"
        debootstrap --variant=minbase --include=python3,python3-venv,passwd,ca-certificates bookworm "$root" "$mirror" \
            >"$WORK/debootstrap.log" 2>&1 || fail "debootstrap: $(tail -5 "$WORK/debootstrap.log")"
        # trust what this machine trusts (a TLS-inspecting proxy's CA, if any) for pip in the build
        cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/ca-certificates.crt"
        printf '[global]\ncert = /etc/ssl/certs/ca-certificates.crt\n' >"$root/etc/pip.conf"
        rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/*
        tar -C "$root" -c . | docker import - camtrack-base:bookworm >/dev/null
        rm -rf "$root"
    fi
    echo camtrack-base:bookworm
}

BASE="$(base_image)"
log "building $IMAGE on $BASE${EXTRA_PIP:+ (with$EXTRA_PIP)}"
docker build --network host --build-arg BASE_IMAGE="$BASE" --build-arg EXTRA_PIP="$EXTRA_PIP" -t "$IMAGE" . \
    >"${WORK}/build.log" 2>&1 || fail "docker build: $(tail -20 "$WORK/build.log")"
log "built"

docker volume create "$VOLUME" >/dev/null
docker run -d --name "$NAME" -p "127.0.0.1:$PORT:8000" -v "$VOLUME:/data" \
    -e CAMTRACK_VIEWER_ENABLED=false "$IMAGE" >/dev/null
BASE_URL="http://127.0.0.1:$PORT"

wait_health() {
    for _ in $(seq 1 120); do
        curl -fsS "$BASE_URL/api/health" >/dev/null 2>&1 && return 0
        sleep 0.5
    done
    docker logs "$NAME" 2>&1 | tail -20 >&2
    fail "no health answer on $BASE_URL"
}
wait_health
log "healthy: $(curl -fsS "$BASE_URL/api/health")"

PLAN_ID="$(curl -fsS -X POST "$BASE_URL/api/plans" -H 'content-type: application/json' -d '{"scene_id": "paper-fig4"}' \
    | python3 -c 'import json, sys; d = json.load(sys.stdin); assert d["status"] == "ok" and len(d["samples"]) == 515, d["status"]; print(d["id"])')" \
    || fail "planning paper-fig4 in the container"
log "planned $PLAN_ID"

USER_ID="$(docker exec "$NAME" id -u)"
[ "$USER_ID" != 0 ] || fail "the container runs as root"
docker exec "$NAME" sh -c 'touch /app/x 2>/dev/null' && fail "the user can write to /app" || true
log "runs as uid $USER_ID ($(docker exec "$NAME" id -un)), /app read-only to it"

for _ in $(seq 1 90); do
    [ "$(docker inspect -f '{{.State.Health.Status}}' "$NAME")" = healthy ] && break
    sleep 1
done
[ "$(docker inspect -f '{{.State.Health.Status}}' "$NAME")" = healthy ] || fail "the HEALTHCHECK never passed"
log "HEALTHCHECK: healthy"

docker restart "$NAME" >/dev/null
wait_health
curl -fsS "$BASE_URL/api/plans/$PLAN_ID" >/dev/null || fail "plan $PLAN_ID lost in a restart"
log "restarted: plan $PLAN_ID still there"

docker rm -f "$NAME" >/dev/null
docker run -d --name "$NAME" -p "127.0.0.1:$PORT:8000" -v "$VOLUME:/data" -e CAMTRACK_VIEWER_ENABLED=false "$IMAGE" >/dev/null
wait_health
curl -fsS "$BASE_URL/api/plans/$PLAN_ID" >/dev/null || fail "plan $PLAN_ID lost with a new container on the same volume"
log "a new container on the same volume: plan $PLAN_ID still there"
log "image size $(docker image inspect -f '{{.Size}}' "$IMAGE" | awk '{printf "%.0f MB", $1 / 1e6}')"
log "all checks passed in $(( $(date +%s) - T0 )) s"
