# gpso-gcs: the ground-control service and its web client in a slim image.
#   docker build -t gpso-gcs .
#   docker run -p 8000:8000 -e GPSO_API_TOKEN=<secret> -v gpso-data:/data gpso-gcs
# Inside the container the service binds 0.0.0.0, so it refuses to start without a token.

# The web client, built once with the locked npm packages.
FROM node:20-slim AS frontend
WORKDIR /frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY frontend ./
RUN npm run build

FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    GPSO_HOST=0.0.0.0 \
    GPSO_PORT=8000 \
    GPSO_DATA_DIR=/data \
    GPSO_FRONTEND_DIR=/app/frontend/dist \
    NUMBA_CACHE_DIR=/tmp/numba-cache

# PROJ's EGM96 geoid grid (Debian proj-data): DEMs in ellipsoidal heights are turned into AMSL.
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends proj-data \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY backend ./backend
COPY --from=frontend /frontend/dist ./frontend/dist
RUN pip install . && useradd --create-home --uid 1000 gpso && mkdir -p /data \
    && chown gpso /data
USER gpso
VOLUME ["/data"]
EXPOSE 8000
# DEMs outside the image (e.g. the Christmas Island DEM): mount them and set GPSO_DEM_DIR.
CMD ["gpso", "serve"]
