# camtrack REST API.  Build: docker build -t camtrack .   Run: docker run -p 8000:8000 -v camtrack-data:/data camtrack
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    CAMTRACK_HOST=0.0.0.0 \
    CAMTRACK_PORT=8000 \
    CAMTRACK_DATA_DIR=/data

RUN groupadd --system --gid 10001 camtrack \
 && useradd --system --uid 10001 --gid camtrack --home-dir /app --shell /usr/sbin/nologin camtrack

WORKDIR /app
# Dependencies are pinned in pyproject.toml; copy it first so the layer caches.
COPY pyproject.toml README.md* ./
COPY camtrack ./camtrack
COPY app ./app
COPY scenes ./scenes
COPY static ./static
RUN pip install . \
 && mkdir -p /data && chown camtrack:camtrack /data

USER camtrack
VOLUME ["/data"]
EXPOSE 8000

HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
  CMD python -c "import os, urllib.request, sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:%s/api/health' % os.environ.get('CAMTRACK_PORT', '8000'), timeout=4).status == 200 else 1)"

CMD ["python", "-m", "app"]
