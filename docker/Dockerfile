# Gyre for a lab machine: the UI built with node, the wheel built and installed, `gyre serve` on
# :8000. It starts only with an operator token: GYRE_TOKEN (docker/entrypoint.sh refuses otherwise).
# Build from the repository root: `make image` (or docker compose, below). The build context has
# no .git, so the version and commit come as build arguments (make image passes them from git):
#   docker build -f docker/Dockerfile --build-arg GYRE_VERSION=… --build-arg GYRE_COMMIT=… .
# Without them the image's version is 0.0 and its runs' provenance names no commit.

FROM node:22-slim AS frontend
WORKDIR /frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci
COPY frontend/ ./
RUN npm run build

FROM python:3.11-slim
ARG GYRE_VERSION=
ARG GYRE_COMMIT=
WORKDIR /build
COPY pyproject.toml setup.py MANIFEST.in README.md ./
COPY app ./app
COPY hardware ./hardware
COPY migrations ./migrations
COPY examples ./examples
COPY --from=frontend /frontend/dist ./frontend/dist
# setuptools-scm records the version and commit in the package (app/_version.py).
RUN if [ -n "$GYRE_VERSION" ]; then \
        export SETUPTOOLS_SCM_PRETEND_VERSION_FOR_GYRE="$GYRE_VERSION"; \
        [ -z "$GYRE_COMMIT" ] || \
            export SETUPTOOLS_SCM_PRETEND_METADATA_FOR_GYRE="{node=\"g$GYRE_COMMIT\"}"; \
    fi \
    && pip install --no-cache-dir . \
    && rm -rf /build
WORKDIR /srv/gyre
# The rig files, for GYRE_RIG=/srv/gyre/examples/rig-minissc.toml (the package has them too).
COPY examples ./examples
COPY docker/entrypoint.sh /usr/local/bin/gyre-entrypoint
ENV GYRE_DATA_DIR=/srv/gyre/data
VOLUME /srv/gyre/data
EXPOSE 8000
ENTRYPOINT ["gyre-entrypoint"]
CMD ["gyre", "serve", "--host", "0.0.0.0"]
