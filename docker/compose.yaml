# The whole station (simulator, controller side, rviz and the operator panel) on a virtual
# display, viewable from a browser on this machine only (docs/container.md):
#   docker compose -f docker/compose.yaml up --build   ->  http://localhost:6080/vnc.html
#   MODE=auto docker compose -f docker/compose.yaml up  picks bottles on its own
# podman-compose reads it too. The image itself is tested by scripts/container_test (podman).
services:
  station:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: ur5e-station
    init: true                  # reaps the roslaunch children the entrypoint's exec leaves
    ports:
      # noVNC, published on the host's loopback only: noVNC has no password, and the VNC
      # server behind it (x11vnc -localhost -nopw) is reachable only through it.
      # websockify listens on 0.0.0.0 *inside* the container so this forward can reach it.
      - "127.0.0.1:6080:6080"
    shm_size: "1gb"
    environment:
      - MODE=${MODE:-manual}
    command: ["bash", "-c", "roslaunch ur5e_pybullet station.launch gui:=true picking:=true panel:=true mode:=$${MODE}"]
