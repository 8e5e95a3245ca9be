# The whole station (simulator, controller side, rviz and the operator panel) on a virtual
# display, viewable from a browser on this machine only:
#   docker compose -f docker/compose.yaml up --build   ->  http://localhost:6080/vnc.html
# Untested: no Docker engine runs on the machines this project is developed on.
services:
  station:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:6080:6080"   # noVNC, bound to localhost
    shm_size: "1gb"
    environment:
      - MODE=${MODE:-manual}    # MODE=auto docker compose ... picks bottles continuously
    command: ["bash", "-c", "roslaunch ur5e_pybullet station.launch gui:=true picking:=true panel:=true mode:=$${MODE}"]
