# camtrack behind nginx: one PostgreSQL, two service instances, nginx in front (docs/deployment.md).
#   docker compose -f deploy/compose.yaml up -d --build      then   http://127.0.0.1:8000/
# Both instances share the database and, through it (LISTEN / NOTIFY), their live events.
name: camtrack

x-camtrack: &camtrack
  build:
    context: ..
    args:
      BASE_IMAGE: ${CAMTRACK_BASE_IMAGE:-python:3.11-slim}
  image: camtrack:latest
  restart: unless-stopped
  depends_on:
    postgres:
      condition: service_healthy
  environment: &camtrack-env
    CAMTRACK_DATABASE_URL: postgresql+psycopg://camtrack:${POSTGRES_PASSWORD:-camtrack}@postgres:5432/camtrack
    CAMTRACK_HOST: 0.0.0.0
    CAMTRACK_PORT: "8000"
    # one viser viewer per instance would be two different 3D scenes behind one address
    CAMTRACK_VIEWER_ENABLED: "false"
    CAMTRACK_API_KEY: ${CAMTRACK_API_KEY:-}
    CAMTRACK_DRAFT_TTL_S: "600"
    CAMTRACK_LOG_FORMAT: json
  expose: ["8000"]

services:
  postgres:
    image: postgres:15
    restart: unless-stopped
    environment:
      POSTGRES_USER: camtrack
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-camtrack}
      POSTGRES_DB: camtrack
    volumes: ["pgdata:/var/lib/postgresql/data"]
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U camtrack -d camtrack"]
      interval: 2s
      timeout: 3s
      retries: 30

  camtrack-a:
    <<: *camtrack
    volumes: ["data-a:/data"]

  camtrack-b:
    <<: *camtrack
    volumes: ["data-b:/data"]

  nginx:
    image: nginx:1.22
    restart: unless-stopped
    depends_on: [camtrack-a, camtrack-b]
    volumes: ["./nginx.conf:/etc/nginx/nginx.conf:ro"]
    ports: ["127.0.0.1:8000:80"]   # loopback only; put TLS in front for anything else

volumes:
  pgdata:
  data-a:
  data-b:
