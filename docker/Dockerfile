# The simulated station in a container: the same scripts/setup as everywhere else, plus a
# virtual display (Xvfb) and noVNC to watch rviz from a browser.
# Untested: no Docker engine runs on the machines this project is developed on.
#   docker compose -f docker/compose.yaml up --build     then open http://localhost:6080/vnc.html
FROM debian:bookworm

ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8
# torch's CPU build (requirements.txt pins torch==2.13.0; plain PyPI would fetch a CUDA build)
ENV PIP_EXTRA_INDEX_URL=https://download.pytorch.org/whl/cpu

RUN apt-get update && apt-get install -y --no-install-recommends \
      ca-certificates make python3 x11vnc novnc websockify && rm -rf /var/lib/apt/lists/*

WORKDIR /station
COPY . /station
RUN scripts/setup && rm -rf /var/lib/apt/lists/*

COPY docker/entrypoint.sh /entrypoint.sh
EXPOSE 6080
ENTRYPOINT ["/entrypoint.sh"]
CMD ["roslaunch", "ur5e_pybullet", "station.launch", "gui:=true"]
