# Drape with Docker Compose, from the repository root:
#   docker compose -f docker/compose.yaml up --build -d
# then open http://localhost:8080/. The health check is the image's own (drape health).
name: drape

services:
  drape:
    build:
      context: ..                 # the repository root
      dockerfile: docker/Dockerfile
      args:
        PRESET: portable          # release: tuned for the building CPU only
    image: drape:latest
    ports:
      - "8080:8080"               # host:container; change the left side to move the viewer
    restart: unless-stopped
    stop_signal: SIGTERM
    stop_grace_period: 10s
    # Other serve options go after serve, e.g. ["serve", "--scene", "/usr/share/drape/scenes/flag.json"].
    command: ["serve"]
