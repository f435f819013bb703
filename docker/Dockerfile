# Gyre for a lab machine: the UI built with node, the package installed, `gyre serve` on :8000.
# It starts only with an operator token: GYRE_TOKEN (docker/entrypoint.sh refuses otherwise).
# Build from the repository root: docker build -f docker/Dockerfile .  (or docker compose, below)

FROM node:22-slim AS frontend
WORKDIR /frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci
COPY frontend/ ./
RUN npm run build

FROM python:3.11-slim
WORKDIR /srv/gyre
COPY pyproject.toml README.md ./
COPY app ./app
COPY hardware ./hardware
COPY migrations ./migrations
COPY examples ./examples
RUN pip install --no-cache-dir .
COPY --from=frontend /frontend/dist ./frontend/dist
COPY docker/entrypoint.sh /usr/local/bin/gyre-entrypoint
ENV GYRE_DB_URL=sqlite:////srv/gyre/data/gyre.db \
    GYRE_FRONTEND_DIR=/srv/gyre/frontend/dist
VOLUME /srv/gyre/data
EXPOSE 8000
ENTRYPOINT ["gyre-entrypoint"]
CMD ["gyre", "serve", "--host", "0.0.0.0"]
