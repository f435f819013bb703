# The rig's lab machine: `docker compose -f docker/compose.yaml up --build`, then open :8000.
# The devices must exist on the host; remove the ones a simulated-only machine lacks.
services:
  gyre:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "8000:8000"
    volumes:
      - ../data:/srv/gyre/data
    devices:
      - /dev/ttyUSB0:/dev/ttyUSB0
      - /dev/video0:/dev/video0
    environment:
      # "sim", or a rig file such as /srv/gyre/examples/rig-minissc.toml (or one mounted in)
      GYRE_RIG: ${GYRE_RIG:-sim}
    restart: unless-stopped
