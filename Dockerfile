# camtrack REST API.
#   Build: docker build -t camtrack .          (any Debian-like base with Python 3.11: --build-arg BASE_IMAGE=...)
#   Run:   docker run -p 8000:8000 -v camtrack-data:/data camtrack
#   Proof: make docker (scripts/docker_check.sh: build on a local Debian base, health, a plan, restart, non-root)
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}

# Packages to install beside the project's pinned dependencies (empty by default; the check script
# uses it only while a pin it needs is not in pyproject.toml yet).
ARG EXTRA_PIP=""

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/venv/bin:$PATH \
    CAMTRACK_HOST=0.0.0.0 \
    CAMTRACK_PORT=8000 \
    CAMTRACK_VIEWER_PORT=8080 \
    CAMTRACK_DATA_DIR=/data \
    NUMBA_CACHE_DIR=/app/.numba-cache

RUN groupadd --system --gid 10001 camtrack \
 && useradd --system --uid 10001 --gid camtrack --home-dir /app --shell /usr/sbin/nologin camtrack \
 && python3 -m venv /opt/venv

WORKDIR /app
# Dependencies are pinned in pyproject.toml; copy it first so the layer caches.
COPY pyproject.toml README.md* ./
COPY camtrack ./camtrack
COPY app ./app
COPY scenes ./scenes
COPY static ./static
# Install, then compile the planning kernels ahead of time if the base has a C compiler
# (python:3.11-slim has none: they run under numba's JIT), and load them once so the image
# carries numba's cache (the service would otherwise compile them, for seconds, on its first start).
RUN pip install . ${EXTRA_PIP} \
 && (python -m camtrack.build_kernels || true) \
 && python -c "import camtrack; print('kernels ready in %.0f ms' % camtrack.warm_up())" \
 && mkdir -p /data /app/.numba-cache && chown -R camtrack:camtrack /data /app/.numba-cache

USER camtrack
VOLUME ["/data"]
# the API and page, and the viser 3D viewer
EXPOSE 8000 8080

HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD python -c "import os, urllib.request, sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:%s/api/health' % os.environ.get('CAMTRACK_PORT', '8000'), timeout=4).status == 200 else 1)"

CMD ["python", "-m", "app"]
