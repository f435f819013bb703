# The rig's lab machine: `docker compose -f docker/compose.yaml up --build`, then open :8000.
# First copy docker/.env.example to docker/.env and set GYRE_TOKEN there (compose refuses
# without it). The devices must exist on the host; remove the ones a simulated-only machine lacks.
services:
  gyre:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:  # the version and commit the image records (make image sets them from git)
        GYRE_VERSION: ${GYRE_VERSION:-}
        GYRE_COMMIT: ${GYRE_COMMIT:-}
    ports:
      - "8000:8000"  # every interface of the host; "127.0.0.1:8000:8000" keeps it to this machine
    volumes:
      - ../data:/srv/gyre/data
    # The control loop's thread runs on SCHED_FIFO (GYRE_LOOP_FIFO_PRIORITY), which needs this;
    # without it the loop runs at normal priority and says so in GET /api/rig's stats.
    cap_add:
      - SYS_NICE
    devices:
      - /dev/ttyUSB0:/dev/ttyUSB0
      - /dev/video0:/dev/video0
    environment:
      # "sim", or a rig file such as /srv/gyre/examples/rig-minissc.toml (or one mounted in)
      GYRE_RIG: ${GYRE_RIG:-sim}
      GYRE_TOKEN: ${GYRE_TOKEN:?set GYRE_TOKEN in docker/.env}
      GYRE_VIEWER_TOKEN: ${GYRE_VIEWER_TOKEN:-}
      # The names the browsers use for this machine (the Host header), comma-separated.
      GYRE_ALLOWED_HOSTS: ${GYRE_ALLOWED_HOSTS:-}
    restart: unless-stopped
