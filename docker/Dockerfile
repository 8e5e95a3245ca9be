# The simulated station in a container, from a bare debian:bookworm: the same scripts/setup as
# on any machine (it installs scripts/apt-packages.txt, makes the venv, builds the workspace),
# plus a virtual display (Xvfb) and noVNC to watch rviz from a browser. See docs/container.md.
#   podman build --isolation chroot --network host -f docker/Dockerfile -t ur5e-station .
#   docker compose -f docker/compose.yaml up --build      then open http://localhost:6080/vnc.html
# scripts/container_test builds it with podman (and this machine's pip settings) and runs the
# station in it headless.
FROM debian:bookworm

ENV LANG=C.UTF-8
# apt without questions while building (an ARG: not left in the running container's environment)
ARG DEBIAN_FRONTEND=noninteractive

# pip's settings, for the build only: build arguments are set while RUN steps run but are not
# kept in the image's environment (they do show in `podman history`; nothing here is a secret).
# The defaults reach PyPI plus PyTorch's CPU index (the requirements pin torch==2.13.0, whose
# build on plain PyPI is the multi-GB CUDA one). scripts/container_test passes the build
# machine's own settings instead (wheel directory, local indexes, constraints, certificate
# bundle), with the paths they name mounted into the build (podman build -v), never copied in.
ARG PIP_INDEX_URL=https://pypi.org/simple
ARG PIP_EXTRA_INDEX_URL=https://download.pytorch.org/whl/cpu
ARG PIP_FIND_LINKS=
ARG PIP_CONSTRAINT=
ARG PIP_CERT=
ARG PIP_TRUSTED_HOST=
ARG PIP_DEFAULT_TIMEOUT=60

# Nothing has to come before scripts/setup: bash, dpkg and apt are in the base, and setup installs
# the rest from scripts/apt-packages*.txt (python3, the compilers, ROS; ca-certificates with
# python3-venv's pip). The container's own additions, which no setup list names: the browser
# viewer the entrypoint starts (x11vnc, and noVNC with its websockify); installed first, so that
# a change to the sources does not redo it.
RUN apt-get update \
 && apt-get install -y --no-install-recommends x11vnc novnc websockify \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /station
COPY . /station
RUN scripts/setup \
 && rm -rf /var/lib/apt/lists/* /root/.cache/pip

# noVNC (websockify); the VNC server itself listens on the container's loopback only.
EXPOSE 6080
ENTRYPOINT ["/station/docker/entrypoint.sh"]
CMD ["roslaunch", "ur5e_pybullet", "station.launch", "gui:=true"]
